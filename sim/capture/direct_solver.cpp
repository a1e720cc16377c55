#include <cmath>
#include <glm/geometric.hpp>

#include "sim/capture/radiometry_solver.h"
#include "sim/core/units.h"

namespace photongate::sim {

void DirectSolver::add_sample(const SampleContext& s, ImpulseHistogram& h, GatherScratch&,
                              CaptureStats& stats) const {
    if (!s.hit || !s.source_visible) return;
    const Hit& hit = *s.hit;
    glm::dvec3 to_src = s.source_enu - hit.p_enu;
    const double d = glm::length(to_src);
    if (!(d > 0.0)) return;
    to_src /= d;
    const double cos_i = glm::dot(hit.n_enu, to_src);
    if (!(cos_i > 0.0)) return;  // lit from behind, as the receiver sees it
    const double p =
        beam_pdf_solid_angle_src(emitter_.beam, emitter_.divergence_rad, q_src_from_enu_ * -to_src);
    if (!(p > 0.0)) return;
    // The hit's normal faces the (last) sample ray, so the direction toward the receiver is on
    // its side: a Lambertian's f is ρ/π without looking at it.
    const Material& mat = scene_->materials[hit.material];
    const auto* lambertian = std::get_if<LambertianMaterial>(&mat);
    const double f = lambertian ? lambertian->reflectance / kPi
                                : brdf(mat, to_src, (s.rx_enu - hit.p_enu) / hit.t_m, hit.n_enu);
    double count =
        n0_ * p * cos_i / (d * d) * f * s.aperture_m2 * s.solid_angle_sr * s.optics_transmission;
    const Atmosphere& atm = scene_->atmosphere;
    if (atm.attenuates()) {
        if (atm.layered())
            count *= atm.transmission(s.source_enu, hit.p_enu, d) *
                     receiver_transmission(atm, s, hit.p_enu, hit.t_m);
        else
            count *= std::exp(-atm.extinction_per_m() * (d + hit.t_m));
    }
    const Media& media = scene_->media;
    if (!media.empty())
        count *= media.transmission(s.source_enu, hit.p_enu) *
                 media_receiver_transmission(media, s, hit.p_enu);
    h.deposit((d + hit.t_m) / kSpeedOfLight_mps - s.gate_start_s, count);
    ++stats.direct_contributions;
}

}  // namespace photongate::sim
