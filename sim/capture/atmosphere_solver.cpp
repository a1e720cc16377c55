#include <algorithm>
#include <cmath>
#include <glm/geometric.hpp>

#include "sim/capture/radiometry_solver.h"
#include "sim/core/units.h"

namespace photongate::sim {

AtmosphereGrid::AtmosphereGrid(const BinKernel& kernel, double gate_delta_s,
                               const PulseProfile& pulse) {
    const double per_bin =
        std::clamp(std::ceil(gate_delta_s / std::max(pulse.stddev_s(), 1e-15)), 1.0, 64.0);
    steps_per_bin = int(per_bin);
    step_s = gate_delta_s / per_bin;
    n_bins = kernel.n_bins();
    tau_lo_s = double(kernel.j_min()) * kernel.node_spacing_s();
    tau_hi_s = double(kernel.j_max()) * kernel.node_spacing_s();
    k_first = int64_t(std::floor(tau_lo_s / step_s));
    n_steps = size_t(int64_t(std::ceil(tau_hi_s / step_s)) - k_first);
    // The pulse integrated over the bins around a step at each of its phases in its bin:
    // weight of bin base + j for a step at (phase + ½)·h into bin `base`.
    bin_j_lo = int(std::floor(pulse.support_lo_s() / gate_delta_s)) - 1;
    bin_width = int(std::ceil(pulse.support_hi_s() / gate_delta_s)) + 2 - bin_j_lo;
    bin_weights.assign(size_t(steps_per_bin * bin_width), 0.0);
    for (int ph = 0; ph < steps_per_bin; ++ph) {
        const double tau = (ph + 0.5) * step_s;
        for (int j = 0; j < bin_width; ++j) {
            const double b0 = double(bin_j_lo + j) * gate_delta_s - tau;
            bin_weights[size_t(ph * bin_width + j)] = pulse.cdf(b0 + gate_delta_s) - pulse.cdf(b0);
        }
    }
}

AtmosphereSolver::AtmosphereSolver(const Scene& scene, const Emitter& emitter,
                                   double photons_per_pulse, double optics_transmission,
                                   double near_range_m, const AtmosphereGrid& grid)
    : atm_(&scene.atmosphere),
      media_(&scene.media),
      grid_(&grid),
      emitter_(emitter),
      n0_(photons_per_pulse),
      optics_(optics_transmission),
      near_range_m_(near_range_m),
      q_src_from_enu_(glm::conjugate(emitter.q_enu_from_src)),
      // The beam's angular scale: how far the direction to x may move between exact
      // evaluations of p_beam (linear in between; 1 % of it bounds the interpolation error near
      // 1e-5).
      beam_scale_rad_(emitter.beam == BeamProfile::kGaussian ? 0.5 * emitter.divergence_rad
                                                             : emitter.divergence_rad) {}

void AtmosphereSolver::add_sample(const SampleContext& s, ImpulseHistogram&, GatherScratch& scratch,
                                  CaptureStats& stats) const {
    constexpr double c = kSpeedOfLight_mps;
    const AtmosphereGrid& g = *grid_;
    const glm::dvec3 o = s.receiver_enu, w = s.ray_dir_enu;
    const glm::dvec3 src = s.source_sampled ? s.source_enu : emitter_.origin_enu;
    const glm::dvec3 a = o - src;
    const double aa = glm::dot(a, a), aw = glm::dot(a, w);
    const double a_perp = std::sqrt(std::max(0.0, aa - aw * aw));
    // Range along the ray at total path length L (L ≥ |a|, the source to the receiver).
    auto range_at = [&](double L) { return (L * L - aa) / (2.0 * (L + aw)); };
    auto beam_at = [&](double R, double d) {
        return beam_pdf_solid_angle_src(emitter_.beam, emitter_.divergence_rad,
                                        q_src_from_enu_ * ((o + R * w - src) / d));
    };
    double L_end = c * (s.gate_start_s + g.tau_hi_s);
    if (std::isfinite(s.free_path_m))
        L_end = std::min(L_end, s.free_path_m + glm::length(a + s.free_path_m * w));
    // From the near range on (the point-receiver overlap does not hold within a few aperture
    // diameters), i.e. L ≥ R_near + |a + R_near·ω|.
    const double L_near = near_range_m_ + glm::length(a + near_range_m_ * w);
    const double L_begin = std::max({c * (s.gate_start_s + g.tau_lo_s), std::sqrt(aa), L_near});
    if (!(L_end > L_begin)) return;
    const double tau_b = L_begin / c - s.gate_start_s, tau_e = L_end / c - s.gate_start_s;
    const int64_t k0 = std::max(int64_t(std::floor(tau_b / g.step_s)), g.k_first);
    const int64_t k1 =
        std::min(int64_t(std::ceil(tau_e / g.step_s)), g.k_first + int64_t(g.n_steps));
    if (k1 <= k0) return;
    ZeroPagedArray& acc = scratch.atmosphere;
    if (acc.size() != g.n_steps) acc = ZeroPagedArray(g.n_steps);
    scratch.atmosphere_lo = std::min(scratch.atmosphere_lo, size_t(k0 - g.k_first));
    scratch.atmosphere_hi = std::max(scratch.atmosphere_hi, size_t(k1 - g.k_first));

    const double scale = n0_ * s.aperture_m2 * s.solid_angle_sr * optics_;
    const bool layered = atm_->layered();
    const double alpha = atm_->extinction_per_m(), beta0 = atm_->backscatter_at(0.0);
    // p_beam along the ray: exact at knots, linear in between. Its argument moves by
    // a_perp·dR/R² a step (parallax; zero for a co-axial point source). A top-hat's edge is a
    // step, not interpolated: it is evaluated at every step (a cheap test).
    const bool top_hat = emitter_.beam != BeamProfile::kGaussian;
    const glm::dvec3 axis = emitter_.q_enu_from_src * glm::dvec3(0.0, 0.0, 1.0);
    const double cos_div = std::cos(emitter_.divergence_rad),
                 p_top = 1.0 / (2.0 * kPi * (1.0 - cos_div));
    // Layered: the column at both ends of the two legs, looked up once.
    Atmosphere::Column col_src, col_rx;
    if (layered) col_src = atm_->column(src.z), col_rx = atm_->column(o.z);
    double La = c * (s.gate_start_s + std::max(double(k0) * g.step_s, tau_b)), Ra = range_at(La);
    uint64_t steps = 0;
    // Media on the way: the receiver leg's depth τ_m(R) along the ray, walked forward with the
    // steps (R grows), and the source leg's (the same co-axially, else the segment's own).
    const bool media = !media_->empty() && !s.mirrored;
    if (media)
        media_->intervals(o, w, std::isfinite(s.free_path_m) ? s.free_path_m : 1e30, scratch.media);
    size_t media_i = 0;
    double media_tau_done = 0.0;  // depth of the intervals wholly before media_i
    auto media_depth_rx = [&](double R) {
        while (media_i < scratch.media.size() && scratch.media[media_i].t1 <= R) {
            const MediumInterval& iv = scratch.media[media_i++];
            media_tau_done += (iv.t1 - iv.t0) * (*media_)[iv.medium].extinction(w) * iv.density;
        }
        double tau = media_tau_done;
        if (media_i < scratch.media.size() && scratch.media[media_i].t0 < R) {
            const MediumInterval& iv = scratch.media[media_i];
            tau += (R - iv.t0) * (*media_)[iv.medium].extinction(w) * iv.density;
        }
        return tau;
    };
    auto media_transmission = [&](double R) {  // only when `media`
        const double rx_leg = media_depth_rx(R);
        return std::exp(
            -(aa == 0.0 ? 2.0 * rx_leg : rx_leg + media_->optical_depth(src, o + R * w)));
    };
    if (aa == 0.0 && !layered && !top_hat) {
        // A co-axial point source in a homogeneous atmosphere: R = d = L/2 and p_beam is the same
        // all along the ray (one evaluation); a full step's transmission is the last one's times
        // e^{−α c h}.
        const double p = beam_at(1.0, 1.0);
        if (!(p > 0.0)) return;
        const double f = scale * p * beta0;
        const double step_t = alpha > 0.0 ? std::exp(-alpha * c * g.step_s) : 1.0;
        double t_full = -1.0;  // e^{−α L_m} of the last full step, −1 until one is computed
        for (int64_t k = k0; k < k1; ++k) {
            const double ta = std::max(double(k) * g.step_s, tau_b),
                         tb = std::min(double(k + 1) * g.step_s, tau_e);
            const double Lb = c * (s.gate_start_s + tb), Lm = 0.5 * (La + Lb), dL = Lb - La;
            La = Lb;
            const bool full = ta == double(k) * g.step_s && tb == double(k + 1) * g.step_s;
            double t = 1.0;
            if (alpha > 0.0) {
                if (full && t_full > 0.0) {
                    t = t_full *= step_t;
                } else {
                    t = std::exp(-alpha * Lm);
                    if (full) t_full = t;
                }
            }
            const double R = 0.5 * Lm;
            double n = f * 0.5 * dL * t / (R * R);
            if (media) n *= media_transmission(R);
            acc[size_t(k - g.k_first)] += n;
        }
        stats.atmosphere_steps += uint64_t(k1 - k0);
        return;
    }
    double knot_R = -1.0, knot_p = 0.0, next_R = -1.0, slope = 0.0;
    for (int64_t k = k0; k < k1; ++k) {
        const double tb = std::min(double(k + 1) * g.step_s, tau_e);
        const double Lb = c * (s.gate_start_s + tb), Rb = range_at(Lb);
        // R(L) is smooth on the scale of a step: the middle of R stands for R at the middle of L.
        const double Lm = 0.5 * (La + Lb), Rm = 0.5 * (Ra + Rb), dR = Rb - Ra, d = Lm - Rm;
        La = Lb, Ra = Rb;
        if (!(d > 0.0) || !(dR > 0.0)) continue;
        if (top_hat) {
            knot_R = next_R = Rm;
            knot_p = glm::dot(o + Rm * w - src, axis) >= cos_div * d ? p_top : 0.0;
        } else if (!(Rm <= next_R)) {  // a new knot interval [knot_R, next_R] holding Rm
            knot_R = Rm;
            knot_p = beam_at(Rm, d);
            // Parallax of 1 % of the beam's scale, and at most a kilometre.
            const double span =
                a_perp > 0.0 ? std::min(1e3, 0.01 * beam_scale_rad_ * Rm * Rm / a_perp) : 1e300;
            next_R = Rm + span;
            slope = 0.0;
            if (a_perp > 0.0) {
                const double Ln = next_R + std::sqrt(aa + 2.0 * next_R * aw + next_R * next_R);
                slope = (beam_at(next_R, Ln - next_R) - knot_p) / span;
            }
        }
        const double p = top_hat ? knot_p : knot_p + slope * (Rm - knot_R);
        if (!(p > 0.0)) continue;
        double n = scale * p * dR / (d * d);
        if (layered) {
            const Atmosphere::Column col_x = atm_->column(o.z + Rm * w.z);
            n *= col_x.backscatter_per_m_sr * std::exp(-Atmosphere::depth(col_src, col_x, d) -
                                                       Atmosphere::depth(col_x, col_rx, Rm));
        } else {
            n *= beta0;
            if (alpha > 0.0) n *= std::exp(-alpha * Lm);
        }
        if (media) n *= media_transmission(Rm);
        acc[size_t(k - g.k_first)] += n;
        ++steps;
    }
    stats.atmosphere_steps += steps;
}

void AtmosphereSolver::finish_pixel(ImpulseHistogram& h, GatherScratch& scratch) const {
    const AtmosphereGrid& g = *grid_;
    // Straight into the bins through the tabulated pulse (the grid is regular and aligned with
    // the bins, so the node grid's split and kernel are not needed): exact for a step's count
    // at its middle.
    ZeroPagedArray& acc = scratch.atmosphere;
    if (scratch.atmosphere_lo >= scratch.atmosphere_hi) return;
    const int64_t m = g.steps_per_bin;
    auto base_of = [&](int64_t k) { return k >= 0 ? k / m : -((-k + m - 1) / m); };
    // The bins the touched steps reach, marked once.
    const int64_t lo =
        std::max<int64_t>(0, base_of(g.k_first + int64_t(scratch.atmosphere_lo)) + g.bin_j_lo);
    const int64_t hi =
        std::min<int64_t>(g.n_bins, base_of(g.k_first + int64_t(scratch.atmosphere_hi) - 1) +
                                        g.bin_j_lo + g.bin_width);
    if (lo >= hi) {
        std::fill(acc.data() + scratch.atmosphere_lo, acc.data() + scratch.atmosphere_hi, 0.0);
    } else {
        double* bins = h.bins_to_add(size_t(lo), size_t(hi));
        for (size_t i = scratch.atmosphere_lo; i < scratch.atmosphere_hi; ++i) {
            const double n = acc[i];
            acc[i] = 0.0;
            if (!(n > 0.0)) continue;
            const int64_t k = g.k_first + int64_t(i);
            const int64_t base = base_of(k);
            const double* w = &g.bin_weights[size_t((k - base * m) * g.bin_width)];
            const int64_t b0 = base + g.bin_j_lo;
            const int j0 = int(std::max<int64_t>(0, -b0)),
                      j1 = int(std::min<int64_t>(g.bin_width, int64_t(g.n_bins) - b0));
            double* out = bins + b0;
            for (int j = j0; j < j1; ++j) out[j] += n * w[j];
        }
    }
    acc.cleared(scratch.atmosphere_lo, scratch.atmosphere_hi - 1);
    scratch.atmosphere_lo = SIZE_MAX;
    scratch.atmosphere_hi = 0;
}

}  // namespace photongate::sim
