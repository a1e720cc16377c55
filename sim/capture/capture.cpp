#include "sim/capture/capture.h"

#include <algorithm>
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

namespace {

// Sample rays of pixels [first, first + count) for one set; their hits, and for a set that
// connects to the source, the emission points and shadow-ray verdicts.
void trace_set(const CaptureParams& p, const SampleSet& set, uint32_t first, uint32_t count,
               SampleSetScratch& ws, CaptureStats& stats) {
    const FocalPlane& fp = p.receiver->focal_plane;
    const PixelSampling& ps = set.sampling;
    const uint32_t n = ps.n;
    const double du = fp.ifov_x_rad / n, dv = fp.ifov_y_rad / n;
    const glm::dvec3 rx_enu = p.enu_from_rx.translation;
    // Stream 0 is the historical jitter stream (pixel index alone), so photon-map cubes do not
    // change when other sets join.
    const uint64_t stream_item_base = uint64_t(set.stream) << 32;
    ws.rays.clear();
    ws.solid_angle.clear();
    for (uint32_t pix = first; pix < first + count; ++pix) {
        const uint32_t row = pix / fp.cols, col = pix % fp.cols;
        Rng rng(p.seed, p.pulse, RngStream::kPixelJitter, stream_item_base | pix);
        for (uint32_t i = 0; i < n; ++i)
            for (uint32_t j = 0; j < n; ++j) {
                const double ju = ps.jitter ? rng.uniform() : 0.5;
                const double jv = ps.jitter ? rng.uniform() : 0.5;
                double u, v, wu, wv;
                if (ps.u) {
                    ps.u->sample(row, (i + ju) / n, u, wu);
                    wu /= n;
                } else {
                    u = fp.u_of(row + (i + ju) / n), wu = du;
                }
                if (ps.v) {
                    ps.v->sample(col, (j + jv) / n, v, wv);
                    wv /= n;
                } else {
                    v = fp.v_of(col + (j + jv) / n), wv = dv;
                }
                const double q = 1.0 + u * u + v * v;
                // dΩ = du·dv·cos³θ on a flat focal plane, divided by the sampling density.
                ws.solid_angle.push_back(wu * wv / (q * std::sqrt(q)));
                const glm::dvec3 dir_rx = glm::dvec3(u, v, 1.0) / std::sqrt(q);
                ws.rays.push_back({rx_enu, p.enu_from_rx.apply_dir(dir_rx), 1e30});
            }
    }
    ws.hits.resize(ws.rays.size());
    p.tracer->intersect(ws.rays, ws.hits, /*coherent=*/true);
    stats.samples += ws.rays.size();
    if (!set.source) return;

    const Emitter& e = *set.source;
    ws.source_enu.assign(ws.rays.size(), e.origin_enu);
    if (e.aperture_radius_m > 0.0) {
        const uint32_t per_pixel = n * n;
        for (uint32_t k = 0; k < count; ++k) {
            Rng rng(p.seed, p.pulse, RngStream::kDirectSource, stream_item_base | (first + k));
            for (uint32_t s = 0; s < per_pixel; ++s) {
                const double r = e.aperture_radius_m * std::sqrt(rng.uniform()), phi = 2.0 * kPi * rng.uniform();
                ws.source_enu[k * per_pixel + s] += e.q_enu_from_src * glm::dvec3(r * std::cos(phi), r * std::sin(phi), 0.0);
            }
        }
    }
    ws.blocked.assign(ws.rays.size(), 0);
    if (!set.shadow_rays) return;
    ws.shadow.clear();
    ws.shadow_of.clear();
    for (uint32_t s = 0; s < ws.hits.size(); ++s) {
        const Hit& h = ws.hits[s];
        if (!h.valid) continue;
        const glm::dvec3 to_src = ws.source_enu[s] - h.p_enu;
        const double d = glm::length(to_src);
        if (!(d > 0.0) || glm::dot(to_src, h.n_enu) <= 0.0) continue;  // the solver ignores these
        const double eps = surface_offset_m(h.p_enu);
        ws.shadow.push_back({h.p_enu + eps * h.n_enu, to_src / d, d * (1.0 - 1e-9) - eps});
        ws.shadow_of.push_back(s);
    }
    ws.shadow_blocked.resize(ws.shadow.size());
    p.tracer->occluded(ws.shadow, ws.shadow_blocked, /*coherent=*/true);
    for (size_t k = 0; k < ws.shadow.size(); ++k) ws.blocked[ws.shadow_of[k]] = ws.shadow_blocked[k];
    stats.shadow_rays += ws.shadow.size();
}

}  // namespace

void capture_pixels(const CaptureParams& p, uint32_t first, uint32_t count, CaptureWorkspace& ws,
                    SpanBuffer& out, CaptureStats& stats) {
    using clock = std::chrono::steady_clock;
    const auto t0 = clock::now();
    const FocalPlane& fp = p.receiver->focal_plane;
    const std::span<const SampleSet> sets = p.sets;
    ws.sets.resize(sets.size());
    for (uint32_t k = 0; k < sets.size(); ++k) trace_set(p, sets[k], first, count, ws.sets[k], stats);

    SampleContext sc;
    sc.rx_enu = p.enu_from_rx.translation;
    sc.aperture_m2 = p.receiver->aperture_area_m2();
    sc.optics_transmission = p.receiver->optics_transmission;
    sc.pixel_ifov_rad = std::sqrt(fp.ifov_x_rad * fp.ifov_y_rad);
    sc.gate_start_s = p.gate_start_s;
    double binning_s = 0.0;
    for (uint32_t k = 0; k < count; ++k) {
        const uint32_t pix = first + k;
        for (size_t set_index = 0; set_index < sets.size(); ++set_index) {
            const SampleSet& set = sets[set_index];
            const SampleSetScratch& ss = ws.sets[set_index];
            const uint32_t per_pixel = set.sampling.n * set.sampling.n;
            for (uint32_t s = 0; s < per_pixel; ++s) {
                const uint32_t i = k * per_pixel + s;
                const Hit& h = ss.hits[i];
                if (!h.valid) continue;
                ++stats.sample_hits;
                sc.hit = &h;
                sc.solid_angle_sr = ss.solid_angle[i];
                if (set.source) {
                    sc.source_enu = ss.source_enu[i];
                    sc.source_visible = ss.blocked[i] == 0;
                }
                for (const RadiometrySolver& solver : set.solvers) add_sample(solver, sc, ws.histogram, ws.scratch, stats);
            }
        }
        if (ws.histogram.empty()) continue;
        const auto b0 = clock::now();
        uint32_t first_bin = 0;
        if (ws.histogram.bin_and_clear(first_bin, ws.values, p.simulation->span_trim_photons)) {
            out.row.push_back(pix / fp.cols);
            out.col.push_back(pix % fp.cols);
            out.first_bin.push_back(first_bin);
            out.length.push_back(uint32_t(ws.values.size()));
            out.values.insert(out.values.end(), ws.values.begin(), ws.values.end());
            // Sums in locals: accumulating into `out` through the push_back loop kept them in
            // memory (the vector could alias them), a store-load chain per bin.
            double total = 0.0, weighted = 0.0;
            for (size_t b = 0; b < ws.values.size(); ++b) {
                total += ws.values[b];
                weighted += ws.values[b] * ((double(first_bin + b) + 0.5) * p.gate_delta_s);
            }
            out.total_counts += total;
            out.weighted_time_s += weighted;
        }
        binning_s += std::chrono::duration<double>(clock::now() - b0).count();
    }
    stats.binning_s += binning_s;
    stats.gather_s += std::chrono::duration<double>(clock::now() - t0).count() - binning_s;
}

}  // namespace photongate::sim
