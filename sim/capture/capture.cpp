#include "sim/capture/capture.h"

#include <chrono>
#include <cmath>
#include <glm/geometric.hpp>

#include "sim/core/rng.h"

namespace photongate::sim {

void SpanBuffer::clear() {
    row.clear(), col.clear(), first_bin.clear(), length.clear(), values.clear();
    total_counts = 0.0, weighted_time_s = 0.0;
}

void SpanBuffer::append(const SpanBuffer& o) {
    auto cat = [](auto& a, const auto& b) { a.insert(a.end(), b.begin(), b.end()); };
    cat(row, o.row), cat(col, o.col), cat(first_bin, o.first_bin), cat(length, o.length);
    cat(values, o.values);
    total_counts += o.total_counts;
    weighted_time_s += o.weighted_time_s;
}

void capture_pixels(const CaptureParams& p, uint32_t first, uint32_t count, CaptureWorkspace& ws,
                    SpanBuffer& out, CaptureStats& stats) {
    using clock = std::chrono::steady_clock;
    const auto t0 = clock::now();
    const FocalPlane& fp = p.receiver->focal_plane;
    const uint32_t n = p.simulation->samples_per_pixel_side;
    const uint32_t per_pixel = n * n;
    const double du = fp.ifov_x_rad / n, dv = fp.ifov_y_rad / n;
    const glm::dvec3 rx_enu = p.enu_from_rx.translation;

    ws.rays.clear();
    ws.solid_angle.clear();
    for (uint32_t pix = first; pix < first + count; ++pix) {
        const uint32_t row = pix / fp.cols, col = pix % fp.cols;
        Rng rng(p.seed, p.pulse, RngStream::kPixelJitter, pix);
        for (uint32_t i = 0; i < n; ++i)
            for (uint32_t j = 0; j < n; ++j) {
                const double ju = p.simulation->jitter_samples ? rng.uniform() : 0.5;
                const double jv = p.simulation->jitter_samples ? rng.uniform() : 0.5;
                const double u = fp.u_of(row + (i + ju) / n), v = fp.v_of(col + (j + jv) / n);
                const double q = 1.0 + u * u + v * v;
                // dΩ = du·dv·cos³θ on a flat focal plane.
                ws.solid_angle.push_back(du * dv / (q * std::sqrt(q)));
                const glm::dvec3 dir_rx = glm::dvec3(u, v, 1.0) / std::sqrt(q);
                ws.rays.push_back({rx_enu, p.enu_from_rx.apply_dir(dir_rx), 1e30});
            }
    }
    ws.hits.resize(ws.rays.size());
    p.tracer->intersect(ws.rays, ws.hits, /*coherent=*/true);
    stats.samples += ws.rays.size();

    SampleContext sc;
    sc.rx_enu = rx_enu;
    sc.aperture_m2 = p.receiver->aperture_area_m2();
    sc.optics_transmission = p.receiver->optics_transmission;
    sc.pixel_ifov_rad = std::sqrt(fp.ifov_x_rad * fp.ifov_y_rad);
    sc.gate_start_s = p.gate_start_s;
    double binning_s = 0.0;
    for (uint32_t k = 0; k < count; ++k) {
        const uint32_t pix = first + k;
        for (uint32_t s = 0; s < per_pixel; ++s) {
            const Hit& h = ws.hits[k * per_pixel + s];
            if (!h.valid) continue;
            ++stats.sample_hits;
            sc.hit = &h;
            sc.solid_angle_sr = ws.solid_angle[k * per_pixel + s];
            for (const RadiometrySolver& solver : *p.solvers) add_sample(solver, sc, ws.histogram, ws.scratch, stats);
        }
        if (ws.histogram.empty()) continue;
        const auto b0 = clock::now();
        uint32_t first_bin = 0;
        if (ws.histogram.bin_and_clear(first_bin, ws.values)) {
            out.row.push_back(pix / fp.cols);
            out.col.push_back(pix % fp.cols);
            out.first_bin.push_back(first_bin);
            out.length.push_back(uint32_t(ws.values.size()));
            for (size_t b = 0; b < ws.values.size(); ++b) {
                out.values.push_back(ws.values[b]);
                out.total_counts += ws.values[b];
                out.weighted_time_s += ws.values[b] * (double(first_bin + b) + 0.5) * p.gate_delta_s;
            }
        }
        binning_s += std::chrono::duration<double>(clock::now() - b0).count();
    }
    stats.binning_s += binning_s;
    stats.gather_s += std::chrono::duration<double>(clock::now() - t0).count() - binning_s;
}

}  // namespace photongate::sim
