#include <glm/geometric.hpp>

#include "sim/capture/radiometry_solver.h"

namespace photongate::sim {

void PhotonMapSolver::add_sample(const SampleContext& s, ImpulseHistogram& h,
                                 GatherScratch& scratch, CaptureStats& stats) const {
    if (!s.hit) return;  // a ray that left the scene (seen only by sets with an atmosphere)
    const Hit& hit = *s.hit;
    const PhotonStore& ps = map_->store();
    ++stats.gathers;
    double r2 = 0.0;
    size_t n = 0;
    switch (cfg_.mode) {
        case GatherConfig::Mode::kRadiusPixels:
        case GatherConfig::Mode::kRadius: {
            const double r = cfg_.mode == GatherConfig::Mode::kRadius
                                 ? cfg_.radius_m
                                 : cfg_.radius_pixels * s.pixel_ifov_rad * hit.t_m;
            r2 = r * r;
            map_->within(hit.p_enu, r, scratch.idx);
            n = scratch.idx.size();
            break;
        }
        case GatherConfig::Mode::kNearest: {
            scratch.idx.resize(cfg_.k_nearest);
            scratch.d2.resize(cfg_.k_nearest);
            n = map_->nearest(hit.p_enu, cfg_.k_nearest, cfg_.max_radius_m, scratch.idx.data(),
                              scratch.d2.data());
            r2 = n == cfg_.k_nearest ? scratch.d2[n - 1] : cfg_.max_radius_m * cfg_.max_radius_m;
            break;
        }
    }
    if (n == 0 || r2 <= 0.0) return;
    const Atmosphere& atm = scene_->atmosphere;
    const double scale = s.aperture_m2 * s.solid_angle_sr * s.optics_transmission / (kPi * r2);
    const glm::dvec3 nx = hit.n_enu;
    uint64_t used = 0;
    for (size_t q = 0; q < n; ++q) {
        const uint32_t i = scratch.idx[q];
        if (ps.bounce[i] < min_bounce_) continue;
        const double cos_n = ps.nx[i] * nx.x + ps.ny[i] * nx.y + ps.nz[i] * nx.z;
        if (cos_n < cfg_.normal_cos_min) continue;
        const glm::dvec3 xp(ps.x[i], ps.y[i], ps.z[i]);
        const glm::dvec3 to_rx = s.rx_enu - xp;
        const double d = glm::length(to_rx);
        const glm::dvec3 wi(-ps.dx[i], -ps.dy[i], -ps.dz[i]);
        const glm::dvec3 np(ps.nx[i], ps.ny[i], ps.nz[i]);
        const double f = brdf(scene_->materials[ps.material[i]], wi, to_rx / d, np);
        double count = scale * f * ps.weight[i];
        if (atm.attenuates()) count *= receiver_transmission(atm, s, xp, d);
        if (!scene_->media.empty()) count *= media_receiver_transmission(scene_->media, s, xp);
        h.deposit(ps.time_s[i] + d / kSpeedOfLight_mps - s.gate_start_s, count);
        ++used;
    }
    stats.photon_contributions += used;
}

}  // namespace photongate::sim
