#include <algorithm>
#include <cmath>
#include <glm/geometric.hpp>

#include "sim/capture/radiometry_solver.h"
#include "sim/core/units.h"

namespace photongate::sim {

AtmosphereSolver::AtmosphereSolver(const Scene& scene, const Emitter& emitter, double photons_per_pulse,
                                   double optics_transmission, double near_range_m, const BinKernel& kernel,
                                   double gate_delta_s, double pulse_stddev_s)
    : atm_(&scene.atmosphere), emitter_(emitter), n0_(photons_per_pulse), optics_(optics_transmission),
      near_range_m_(near_range_m), q_src_from_enu_(glm::conjugate(emitter.q_enu_from_src)) {
    const double per_bin = std::clamp(std::ceil(gate_delta_s / std::max(pulse_stddev_s, 1e-15)), 1.0, 64.0);
    step_s_ = gate_delta_s / per_bin;
    tau_lo_s_ = double(kernel.j_min()) * kernel.node_spacing_s();
    tau_hi_s_ = double(kernel.j_max()) * kernel.node_spacing_s();
    k_first_ = int64_t(std::floor(tau_lo_s_ / step_s_));
    n_steps_ = size_t(int64_t(std::ceil(tau_hi_s_ / step_s_)) - k_first_);
    // The beam's angular scale: how far the direction to x may move between exact evaluations
    // of p_beam (linear in between; 1 % of it bounds the interpolation error near 1e-5).
    beam_scale_rad_ = emitter.beam == BeamProfile::kGaussian ? 0.5 * emitter.divergence_rad : emitter.divergence_rad;
}

void AtmosphereSolver::add_sample(const SampleContext& s, ImpulseHistogram&, GatherScratch& scratch, CaptureStats& stats) const {
    constexpr double c = kSpeedOfLight_mps;
    const glm::dvec3 o = s.receiver_enu, w = s.ray_dir_enu;
    const glm::dvec3 src = s.source_sampled ? s.source_enu : emitter_.origin_enu;
    const glm::dvec3 a = o - src;
    const double aa = glm::dot(a, a), aw = glm::dot(a, w);
    const double a_perp = std::sqrt(std::max(0.0, aa - aw * aw));
    // Range along the ray at total path length L (L ≥ |a|, the source to the receiver).
    auto range_at = [&](double L) { return (L * L - aa) / (2.0 * (L + aw)); };
    auto beam_at = [&](double R, double d) {
        return beam_pdf_solid_angle_src(emitter_.beam, emitter_.divergence_rad, q_src_from_enu_ * ((o + R * w - src) / d));
    };
    double L_end = c * (s.gate_start_s + tau_hi_s_);
    if (std::isfinite(s.free_path_m)) L_end = std::min(L_end, s.free_path_m + glm::length(a + s.free_path_m * w));
    // From the near range on (the point-receiver overlap does not hold within a few aperture
    // diameters), i.e. L ≥ R_near + |a + R_near·ω|.
    const double L_near = near_range_m_ + glm::length(a + near_range_m_ * w);
    const double L_begin = std::max({c * (s.gate_start_s + tau_lo_s_), std::sqrt(aa), L_near});
    if (!(L_end > L_begin)) return;
    const double tau_b = L_begin / c - s.gate_start_s, tau_e = L_end / c - s.gate_start_s;
    const int64_t k0 = std::max(int64_t(std::floor(tau_b / step_s_)), k_first_);
    const int64_t k1 = std::min(int64_t(std::ceil(tau_e / step_s_)), k_first_ + int64_t(n_steps_));
    if (k1 <= k0) return;
    std::vector<double>& acc = scratch.atmosphere;
    if (acc.size() != n_steps_) acc.assign(n_steps_, 0.0);
    scratch.atmosphere_lo = std::min(scratch.atmosphere_lo, size_t(k0 - k_first_));
    scratch.atmosphere_hi = std::max(scratch.atmosphere_hi, size_t(k1 - k_first_));

    const double scale = n0_ * s.aperture_m2 * s.solid_angle_sr * optics_;
    const bool layered = atm_->layered();
    const double alpha = atm_->extinction_per_m(), beta0 = atm_->backscatter_at(0.0);
    // p_beam along the ray: exact at knots, linear in between. Its argument moves by
    // a_perp·dR/R² a step (parallax; zero for a co-axial point source). A top-hat's edge is a
    // step, not interpolated: it is evaluated at every step (a cheap test).
    const bool top_hat = emitter_.beam != BeamProfile::kGaussian;
    const glm::dvec3 axis = emitter_.q_enu_from_src * glm::dvec3(0.0, 0.0, 1.0);
    const double cos_div = std::cos(emitter_.divergence_rad), p_top = 1.0 / (2.0 * kPi * (1.0 - cos_div));
    // Layered: the column at both ends of the two legs, looked up once.
    Atmosphere::Column col_src, col_rx;
    if (layered) col_src = atm_->column(src.z), col_rx = atm_->column(o.z);
    double knot_R = -1.0, knot_p = 0.0, next_R = -1.0, next_p = 0.0;
    double La = c * (s.gate_start_s + std::max(double(k0) * step_s_, tau_b)), Ra = range_at(La);
    uint64_t steps = 0;
    for (int64_t k = k0; k < k1; ++k) {
        const double tb = std::min(double(k + 1) * step_s_, tau_e);
        const double Lb = c * (s.gate_start_s + tb), Rb = range_at(Lb);
        const double Lm = 0.5 * (La + Lb), Rm = range_at(Lm), dR = Rb - Ra, d = Lm - Rm;
        La = Lb, Ra = Rb;
        if (!(d > 0.0) || !(dR > 0.0)) continue;
        if (top_hat) {
            knot_R = next_R = Rm;
            knot_p = glm::dot(o + Rm * w - src, axis) >= cos_div * d ? p_top : 0.0;
        } else if (!(Rm <= next_R)) {  // a new knot interval [knot_R, next_R] holding Rm
            knot_R = Rm;
            knot_p = beam_at(Rm, d);
            // Parallax of 1 % of the beam's scale, and at most a kilometre.
            const double span = a_perp > 0.0 ? std::min(1e3, 0.01 * beam_scale_rad_ * Rm * Rm / a_perp) : 1e300;
            next_R = Rm + span;
            if (a_perp > 0.0) {
                const double Ln = next_R + std::sqrt(aa + 2.0 * next_R * aw + next_R * next_R);
                next_p = beam_at(next_R, Ln - next_R);
            } else {
                next_p = knot_p;
            }
        }
        const double p = knot_R == next_R ? knot_p : knot_p + (next_p - knot_p) * (Rm - knot_R) / (next_R - knot_R);
        if (!(p > 0.0)) continue;
        double n = scale * p * dR / (d * d);
        if (layered) {
            const Atmosphere::Column col_x = atm_->column(o.z + Rm * w.z);
            n *= col_x.backscatter_per_m_sr * std::exp(-Atmosphere::depth(col_src, col_x, d) - Atmosphere::depth(col_x, col_rx, Rm));
        } else {
            n *= beta0;
            if (alpha > 0.0) n *= std::exp(-alpha * Lm);
        }
        acc[size_t(k - k_first_)] += n;
        ++steps;
    }
    stats.atmosphere_steps += steps;
}

void AtmosphereSolver::finish_pixel(ImpulseHistogram& h, GatherScratch& scratch) const {
    std::vector<double>& acc = scratch.atmosphere;
    for (size_t i = scratch.atmosphere_lo; i < scratch.atmosphere_hi; ++i) {
        if (acc[i] > 0.0) h.deposit((double(k_first_ + int64_t(i)) + 0.5) * step_s_, acc[i]);
        acc[i] = 0.0;
    }
    scratch.atmosphere_lo = SIZE_MAX;
    scratch.atmosphere_hi = 0;
}

}  // namespace photongate::sim
