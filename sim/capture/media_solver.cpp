#include <algorithm>
#include <cmath>
#include <glm/geometric.hpp>

#include "sim/capture/radiometry_solver.h"
#include "sim/core/units.h"

namespace photongate::sim {

void MediaSolver::add_sample(const SampleContext& s, ImpulseHistogram& h, GatherScratch& scratch,
                             CaptureStats& stats) const {
    const Media& media = scene_->media;
    const Atmosphere& atm = scene_->atmosphere;
    const glm::dvec3 o = s.receiver_enu, w = s.ray_dir_enu;
    media.intervals(o, w, s.free_path_m, scratch.media);
    if (scratch.media.empty()) return;
    const glm::dvec3 src = s.source_sampled ? s.source_enu : emitter_.origin_enu;
    // A co-axial point source: both legs are the same line, so τ(s→x) = τ(x→rx).
    const bool coaxial = o == src;
    const double scale = n0_ * s.aperture_m2 * s.solid_angle_sr * s.optics_transmission;
    double tau_media_before = 0.0;  // the media's depth from the receiver to this interval
    // Total optical depth of both legs for the point at range R of the current interval.
    auto leg_depth = [&](double R, double sigma, double t0) {
        const glm::dvec3 x = o + R * w;
        const double rx_leg = tau_media_before + sigma * (R - t0) +
                              (atm.attenuates() ? atm.optical_depth(x, o, R) : 0.0);
        if (coaxial) return 2.0 * rx_leg;
        const double d = glm::length(x - src);
        return rx_leg + media.optical_depth(src, x) +
               (atm.attenuates() ? atm.optical_depth(src, x, d) : 0.0);
    };
    uint64_t steps = 0;
    for (const MediumInterval& iv : scratch.media) {
        const Medium& m = media[iv.medium];
        const double sigma =
            m.extinction(w) * iv.density;  // the receiver leg runs along −ω_ray: the same σ_t
        const double len = iv.t1 - iv.t0;
        const int n = std::max(1, int(std::ceil(len / step_m_)));
        const double dR = len / n;
        double Ra = iv.t0, tau_a = leg_depth(Ra, sigma, iv.t0);
        for (int j = 0; j < n; ++j) {
            const double Rb = iv.t0 + (j + 1) * dR, Rm = 0.5 * (Ra + Rb);
            const double tau_b = leg_depth(Rb, sigma, iv.t0);
            glm::dvec3 to_x = o + Rm * w - src;
            const double d = glm::length(to_x);
            if (d > 0.0) {
                to_x /= d;
                const double p = beam_pdf_solid_angle_src(emitter_.beam, emitter_.divergence_rad,
                                                          q_src_from_enu_ * to_x);
                if (p > 0.0) {
                    const double dt = tau_b - tau_a;
                    // ∫ e^{−τ} dR over the step, τ linear from tau_a to tau_b.
                    const double transmitted = std::abs(dt) > 1e-9
                                                   ? dR * (std::exp(-tau_a) - std::exp(-tau_b)) / dt
                                                   : dR * std::exp(-0.5 * (tau_a + tau_b));
                    const double count =
                        scale * p * iv.density * m.scattering(to_x, -w) * transmitted / (d * d);
                    if (count > 0.0)
                        h.deposit((d + Rm) / kSpeedOfLight_mps - s.gate_start_s, count);
                }
            }
            Ra = Rb, tau_a = tau_b;
            ++steps;
        }
        tau_media_before += sigma * len;
    }
    stats.media_steps += steps;
}

void VolumePhotonSolver::add_sample(const SampleContext& s, ImpulseHistogram& h,
                                    GatherScratch& scratch, CaptureStats& stats) const {
    const PhotonStore& ps = map_->store();
    if (ps.size() == 0) return;
    const Media& media = scene_->media;
    const Atmosphere& atm = scene_->atmosphere;
    const glm::dvec3 o = s.receiver_enu, w = s.ray_dir_enu;
    media.intervals(o, w, s.free_path_m, scratch.media);
    if (scratch.media.empty()) return;
    const double base = s.aperture_m2 * s.solid_angle_sr * s.optics_transmission;
    uint64_t used = 0;
    // March over the stretches where the ray is in some medium: neighbouring intervals (voxel
    // runs of different density, touching media) are one stretch, so a gather sphere is not
    // spent per voxel; the photons themselves carry where the interactions were.
    for (size_t a = 0; a < scratch.media.size();) {
        const double t0 = scratch.media[a].t0;
        double t1 = scratch.media[a].t1;
        size_t b = a + 1;
        while (b < scratch.media.size() && scratch.media[b].t0 <= t1 + 1e-9)
            t1 = std::max(t1, scratch.media[b++].t1);
        a = b;
        const double r = radius_m_;
        const int n = std::max(1, int(std::ceil((t1 - t0) / r)));
        const double ds = (t1 - t0) / n;
        for (int step = 0; step < n; ++step) {
            const double Rm = t0 + (step + 0.5) * ds;
            map_->within(o + Rm * w, r, scratch.idx);
            ++stats.volume_gathers;
            const double norm = base * ds / (4.0 / 3.0 * kPi * r * r * r);
            for (const uint32_t i : scratch.idx) {
                if (ps.bounce[i] < min_bounce_) continue;
                const glm::dvec3 xp(ps.x[i], ps.y[i], ps.z[i]);
                const glm::dvec3 wi(ps.dx[i], ps.dy[i], ps.dz[i]);
                const glm::dvec3 to_rx = o - xp;
                const double dist = glm::length(to_rx);
                const Medium& pm = media[ps.material[i]];
                // σ(ω'→ω)/σ_t(ω'): the density cancels (the photons were stored in proportion to
                // σ_t).
                double count =
                    norm * pm.scattering(wi, to_rx / dist) / pm.extinction(wi) * ps.weight[i];
                if (atm.attenuates()) count *= atm.transmission(xp, o, dist);
                count *= media.transmission(xp, o);
                if (!(count > 0.0)) continue;
                h.deposit(ps.time_s[i] + dist / kSpeedOfLight_mps - s.gate_start_s, count);
                ++used;
            }
        }
    }
    stats.photon_contributions += used;
}

}  // namespace photongate::sim
