#include "tests/physics/support.h"

#include <fmt/format.h>
#include <oneapi/tbb/global_control.h>

#include <cmath>
#include <glm/geometric.hpp>
#include <memory>
#include <utility>

#include "sim/core/config.h"
#include "sim/core/units.h"
#include "sim/scanner/beam.h"
#include "sim/sim_stage.h"

namespace photongate::test {

namespace {

// Gate: ±(60 ns + 8 pulse widths) around the nadir round trip, generous for tilt and offset,
// or ±gate_half_ns.
std::pair<double, double> gate_ns(const PlaneScenario& s) {
    const double t0_ns = 2.0 * s.range_m / kSpeedOfLight_mps * 1e9;
    const double half_ns = s.gate_half_ns > 0 ? s.gate_half_ns : 60.0 + 8.0 * s.pulse_fwhm_ns;
    return {std::max(0.0, std::floor(t0_ns - half_ns)), std::ceil(t0_ns + half_ns)};
}

}  // namespace

double plane_gate_start_s(const PlaneScenario& s) {
    return gate_ns(s).first * 1e-9;
}

std::string plane_scene_json(const PlaneScenario& s) {
    const double t = s.tilt_deg * kDegToRad;
    const auto [start_ns, stop_ns] = gate_ns(s);
    const glm::dvec3 c = s.center_enu_m;
    return fmt::format(
        R"({{
  "scene": {{
    "origin": {{"lat_deg": 43.0, "lon_deg": -77.6, "h_m": 150.0}},
    "geometry": [{{"type": "plane", "point_enu_m": [{}, {}, {}], "normal_enu": [{}, 0, {}],
                   "half_size_m": {}, "material": "m"}}],
    "materials": {{"m": {}}},
    "atmosphere": {{"extinction_per_m": {}, "backscatter_per_m_sr": 0.0}}
  }},
  "instrument": {{
    "source": {{"wavelength_nm": 1064, "pulse_energy_uj": {}, "pulse_shape": "{}",
               "pulse_fwhm_ns": {}, "beam_profile": "{}", "divergence_mrad": {},
               "prf_hz": 20000, "position_instr_m": [{}, {}, {}]}},
    "receiver": {{"aperture_diameter_m": {}, "optics_transmission": {},
                 "position_instr_m": [0, 0, 0],
                 "focal_plane": {{"rows": {}, "cols": {}, "ifov_urad": {}}}}},
    "gate": {{"start_ns": {}, "stop_ns": {}, "delta_ns": {}}}
  }},
  "platform": {{"static": {{"position_enu_m": [{}, {}, {}], "roll_deg": 0, "pitch_deg": 0, "heading_deg": 0}}}},
  "tasks": [{{"start_s": 0.0, "pulses": {}}}],
  "simulation": {{"photons_per_pulse": {}, "seed": {}, "estimator": "{}"}}
}})",
        c.x, c.y, c.z, std::sin(t), std::cos(t), std::max(50.0, 0.05 * s.range_m),
        s.material_json.empty()
            ? fmt::format(R"({{"brdf": "lambertian", "reflectance": {}}})", s.reflectance)
            : s.material_json,
        s.extinction_per_m, s.energy_uj, s.pulse_shape, s.pulse_fwhm_ns, s.beam, s.divergence_mrad,
        s.source_offset_instr_m.x, s.source_offset_instr_m.y, s.source_offset_instr_m.z,
        s.aperture_m, s.optics, s.rows, s.cols, s.ifov_urad, start_ns, stop_ns, s.delta_ns, c.x,
        c.y, c.z + s.range_m, s.pulses, s.photons, s.seed, s.estimator);
}

void PrintTo(const PlaneScenario& s, std::ostream* os) {
    *os << fmt::format("rho {} R {} m alpha {}/m div {} mrad {} tilt {} deg {}", s.reflectance,
                       s.range_m, s.extinction_per_m, s.divergence_mrad, s.beam, s.tilt_deg,
                       s.estimator);
}

void for_each_pulse(const std::string& json,
                    const std::function<void(const sim::SimConfig&, const sim::PulseOutput&)>& each,
                    int threads) {
    ConfigDocument doc = ConfigDocument::from_text(json, "test-scene.json", ".");
    const sim::SimConfig cfg = sim::read_sim_config(doc.root());
    doc.finish();
    std::unique_ptr<tbb::global_control> limit;
    if (threads > 0)
        limit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                      threads);
    sim::Simulator simulator(cfg);
    auto ws = simulator.make_workspace();
    sim::PulseOutput out;
    for (uint64_t p = 0; p < cfg.total_pulses(); ++p) {
        simulator.simulate_pulse(p, 0, p / cfg.instrument.source.prf_hz, *ws, out);
        each(cfg, out);
    }
}

std::vector<PulseTally> run_pulses(const std::string& json, int threads) {
    std::vector<PulseTally> tallies;
    for_each_pulse(
        json,
        [&](const sim::SimConfig& cfg, const sim::PulseOutput& out) {
            const auto& fp = cfg.instrument.receiver.focal_plane;
            const double delta = cfg.instrument.gate.delta_s;
            PulseTally t;
            t.pixel.assign(fp.pixels(), 0.0);
            double sw = 0, swt = 0, swtt = 0;
            size_t v = 0;
            const double t_ref = cfg.instrument.gate.start_s;
            for (size_t i = 0; i < out.spans.row.size(); ++i)
                for (uint32_t b = 0; b < out.spans.length[i]; ++b, ++v) {
                    const double c = out.spans.values[v];
                    const double tb =
                        (out.spans.first_bin[i] + b + 0.5) * delta;  // after the gate start
                    sw += c, swt += c * tb, swtt += c * tb * tb;
                    t.pixel[out.spans.row[i] * fp.cols + out.spans.col[i]] += c;
                }
            t.total = sw;
            if (sw > 0) {
                const double m = swt / sw;
                t.mean_s = t_ref + m;
                t.var_s = swtt / sw - m * m;
            }
            tallies.push_back(std::move(t));
        },
        threads);
    return tallies;
}

double n0_of(const PlaneScenario& s) {
    return s.energy_uj * 1e-6 * 1064e-9 / (kPlanck_js * kSpeedOfLight_mps);
}

double range_equation(const PlaneScenario& s) {
    const double ifov = s.ifov_urad * 1e-6;
    const auto profile =
        s.beam == "gaussian" ? sim::BeamProfile::kGaussian : sim::BeamProfile::kTopHat;
    const double frac =
        sim::beam_fraction_in_rect(profile, s.divergence_mrad * 1e-3, -0.5 * s.rows * ifov,
                                   0.5 * s.rows * ifov, -0.5 * s.cols * ifov, 0.5 * s.cols * ifov);
    const double area = 0.25 * kPi * s.aperture_m * s.aperture_m;
    return n0_of(s) * s.optics * std::exp(-2 * s.extinction_per_m * s.range_m) *
           (s.reflectance / kPi) * area / (s.range_m * s.range_m) * frac;
}

double binning_variance(const PlaneScenario& s, double) {
    const double d = s.delta_ns * 1e-9;
    return d * d / 12.0;
}

double pulse_sigma(const PlaneScenario& s) {
    const double fwhm = s.pulse_fwhm_ns * 1e-9;
    return s.pulse_shape == "gaussian" ? fwhm / 2.3548200450309493
                                       : fwhm / 1.7627471740390861 * kPi / std::sqrt(12.0);
}

Expected expected_plane_return(const PlaneScenario& s) {
    const double t = s.tilt_deg * kDegToRad;
    const glm::dvec3 n(std::sin(t), 0.0, std::cos(t));
    const glm::dvec3 rx(0.0, 0.0, s.range_m);
    // Level platform, heading 0: instrument x = north, y = east, z = down.
    auto enu_of_instr = [](const glm::dvec3& v) { return glm::dvec3(v.y, v.x, -v.z); };
    const glm::dvec3 src = rx + enu_of_instr(s.source_offset_instr_m);
    const double ifov = s.ifov_urad * 1e-6;
    const double umax = 0.5 * s.rows * ifov, vmax = 0.5 * s.cols * ifov;
    // Times relative to the nadir round trip: the geometric variance is ~1e-24 s², far below
    // the rounding of squared absolute times.
    const double t_ref = 2.0 * s.range_m / kSpeedOfLight_mps;
    double sw = 0, swt = 0, swtt = 0, swr = 0, swc = 0;
    auto add = [&](const glm::dvec3& d_instr, double p) {
        const glm::dvec3 d = enu_of_instr(d_instr);
        const double denom = glm::dot(n, d);
        if (denom >= 0) return;
        const double dist = -glm::dot(n, src) / denom;
        const glm::dvec3 x = src + dist * d;
        const glm::dvec3 to_rx = rx - x;
        const double l2 = glm::length(to_rx);
        // Field of view in receiver (= instrument) tangent coordinates.
        const glm::dvec3 los(-to_rx.y, -to_rx.x, to_rx.z);  // instr components of x − rx
        const double u = los.x / los.z, v = los.y / los.z;
        if (std::abs(u) > umax || std::abs(v) > vmax) return;
        const double cos_g = std::abs(glm::dot(n, to_rx)) / l2;
        const double f = s.brdf ? s.brdf(-d, to_rx / l2, n) : s.reflectance / kPi;
        const double w = p * std::exp(-s.extinction_per_m * (dist + l2)) * f * cos_g / (l2 * l2);
        const double tt = (dist + l2) / kSpeedOfLight_mps - t_ref;
        sw += w, swt += w * tt, swtt += w * tt * tt;
        swr += w * (u / ifov + 0.5 * s.rows), swc += w * (v / ifov + 0.5 * s.cols);
    };
    const double div = s.divergence_mrad * 1e-3;
    if (s.beam == "gaussian") {
        const int m = 801;
        // Over ±7 σ of the beam, or only over the field of view when it is narrower and the
        // source is co-axial (the directions that reach the receiver's pixels are then the
        // field's own): a 10 mrad beam seen by a 1.6 mrad field keeps the grid's resolution.
        const double sig = 0.5 * div;
        const bool coaxial = s.source_offset_instr_m == glm::dvec3(0.0);
        const double lim =
            coaxial ? std::min(7.0 * sig, 1.05 * std::atan(std::max(umax, vmax))) : 7.0 * sig;
        const double h = 2 * lim / m;
        for (int i = 0; i < m; ++i)
            for (int j = 0; j < m; ++j) {
                const double ax = -lim + (i + 0.5) * h, ay = -lim + (j + 0.5) * h;
                const double p = std::exp(-0.5 * (ax * ax + ay * ay) / (sig * sig)) /
                                 (2 * kPi * sig * sig) * h * h;
                add(glm::normalize(glm::dvec3(std::tan(ax), std::tan(ay), 1.0)), p);
            }
    } else {
        const int nt = 600, np = 720;
        const double omega = 2 * kPi * (1 - std::cos(div));
        for (int i = 0; i < nt; ++i) {
            const double th0 = div * i / nt, th1 = div * (i + 1) / nt, th = 0.5 * (th0 + th1);
            const double ring = 2 * kPi * (std::cos(th0) - std::cos(th1)) / omega / np;
            for (int j = 0; j < np; ++j) {
                const double ph = 2 * kPi * (j + 0.5) / np;
                add({std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th)}, ring);
            }
        }
    }
    const double n0 = s.energy_uj * 1e-6 * 1064e-9 / (kPlanck_js * kSpeedOfLight_mps);
    const double area = 0.25 * kPi * s.aperture_m * s.aperture_m;
    Expected e;
    e.total = n0 * s.optics * area * sw;
    e.mean_s = swt / sw;
    e.var_s = swtt / sw - e.mean_s * e.mean_s;
    e.mean_s += t_ref;
    e.centroid_row = swr / sw;
    e.centroid_col = swc / sw;
    return e;
}

PlaneSummary summarise(const std::vector<PulseTally>& t) {
    std::vector<double> tot, mt, sd;
    for (const auto& p : t)
        tot.push_back(p.total), mt.push_back(p.mean_s), sd.push_back(std::sqrt(p.var_s));
    return {mean_se(tot), mean_se(mt), mean_se(sd)};
}

MeanSe mean_se(const std::vector<double>& x) {
    double m = 0;
    for (double v : x) m += v;
    m /= x.size();
    double s2 = 0;
    for (double v : x) s2 += (v - m) * (v - m);
    s2 /= (x.size() - 1);
    return {m, std::sqrt(s2 / x.size())};
}

}  // namespace photongate::test
