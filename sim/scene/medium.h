// Participating media (DESIGN §3 and §4, "media"): axis-aligned boxes in ENU filled either with
// homogeneous matter (scattering and absorption coefficients and a phase function: fog, smoke,
// water) or with leaves (vegetation as a turbid medium, the approach of DART and of voxel-based
// lidar simulators: a leaf area density, a leaf angle distribution and bi-Lambertian leaves).
//
// Notation: ω' the direction of travel before an interaction, ω after it (unit, ENU).
//   Matter: σ_t = σ_s + σ_a for every direction, σ(ω'→ω) = σ_s · p(ω'·ω) [1/(m·sr)].
//   Leaves: u_L the leaf area density (m²/m³), n a leaf normal with inclination θ_L of density
//   f(θ_L) on [0, π/2] and uniform azimuth, ρ_L, τ_L the leaf reflectance and transmittance:
//     σ_t(ω)      = u_L · G(ω),        G(ω) = E_n |n·ω|     (Ross's projection function)
//     σ(ω'→ω)     = u_L · Γ(ω'→ω)/π,   Γ/π  = E_n[ |n·ω'| |n·ω| (ρ_L/π if ω leaves on the side
//                                               ω' came from, τ_L/π if it goes through) ]
//   so ∫ σ(ω'→ω) dω = (ρ_L + τ_L) σ_t(ω'): every interaction scatters with albedo ρ_L + τ_L.
//   For spherical leaves (G = ½) Γ depends on the scattering angle β alone (cos β = ω'·ω):
//     Γ/π = [ρ_L (sin β − β cos β) + τ_L (sin β + (π − β) cos β)] / (3π²)
//   (backscatter β = π: ρ_L/(3π)); for the others Γ/π is tabulated at load by quadrature over
//   the leaf normals on a (θ', θ, Δφ) grid of zenith angles and interpolated.
// A medium is a box of one density or a voxel grid of densities (sim/scene/voxel_grid.h): the
// coefficients above times the cell's value (for leaves the value is the leaf area density).
// Media may not overlap (their bounding boxes), so along a ray they form disjoint intervals,
// each of one medium and one density.
// Read-only after construction: thread-safe to share.
#pragma once

#include <cstdint>
#include <glm/vec3.hpp>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "sim/core/config.h"
#include "sim/core/geodesy.h"
#include "sim/core/rng.h"
#include "sim/scene/voxel_grid.h"

namespace photongate::sim {

enum class PhaseKind : uint8_t { kIsotropic, kHenyeyGreenstein, kRayleigh };

// A phase function of the scattering angle θ (cos θ = ω'·ω), normalised over the sphere.
struct PhaseFunction {
    PhaseKind kind = PhaseKind::kIsotropic;
    double g = 0.0;  // Henyey–Greenstein asymmetry, (−1, 1)
    double eval(double cos_theta) const;
    // A direction after scattering for travel `dir` before it, with density eval().
    glm::dvec3 sample(const glm::dvec3& dir, double u1, double u2) const;
    // E[cos θ]: g for Henyey–Greenstein, 0 for the others.
    double mean_cosine() const;
};

enum class LeafAngleDistribution : uint8_t { kSpherical, kUniform, kPlanophile, kErectophile };

// The leaves of a turbid canopy: inclination law (de Wit 1965) and optical properties.
class LeafOptics {
  public:
    LeafOptics(LeafAngleDistribution law, double reflectance, double transmittance);
    LeafAngleDistribution law() const { return law_; }
    double reflectance() const { return rho_; }
    double transmittance() const { return tau_; }
    double albedo() const { return rho_ + tau_; }
    // f(θ_L), a density on [0, π/2].
    double inclination_density(double theta_l) const;
    // G for a direction whose cosine with the vertical is mu (G depends on |μ| only).
    double projection(double mu) const;
    // Γ(ω'→ω)/π [1/sr]: the scattering per unit leaf area density (header comment).
    double scattering(const glm::dvec3& w_in, const glm::dvec3& w_out) const;
    // The same by direct quadrature over the leaf normals (n_theta × n_phi midpoint nodes): the
    // reference the tables are built from and tested against.
    double scattering_quadrature(const glm::dvec3& w_in, const glm::dvec3& w_out, int n_theta,
                                 int n_phi) const;
    // A direction after an interaction for travel w_in: a leaf normal with density ∝ f·|n·ω'|
    // (rejection), then a cosine-distributed direction back off the leaf (probability
    // ρ/(ρ+τ)) or through it; exact for the density σ(ω'→ω)/(albedo · σ_t(ω')).
    glm::dvec3 sample(const glm::dvec3& w_in, Rng& rng) const;

  private:
    double sample_inclination(Rng& rng) const;
    LeafAngleDistribution law_;
    double rho_ = 0.0, tau_ = 0.0;
    std::vector<double> projection_;  // G at |μ| = i / (n − 1)
    std::vector<float> gamma_;        // Γ/π on the (θ', θ, Δφ) grid (non-spherical laws)
};

struct MediumBox {
    glm::dvec3 lo{0.0}, hi{0.0};
    // The parameter interval [t_in, t_out] of o + t·d inside the box, clipped to [t0, t1];
    // false when empty.
    bool clip(const glm::dvec3& o, const glm::dvec3& d, double t0, double t1, double& t_in,
              double& t_out) const;
    bool contains(const glm::dvec3& p) const;
};

struct Medium {
    MediumBox box;      // a voxel grid's: its ENU bounds
    std::string label;  // "scene.media[0] (box)"
    // Matter (coefficients at density 1).
    double scattering_per_m = 0.0, absorption_per_m = 0.0;
    PhaseFunction phase;
    // Leaves (a canopy when set); 1 for a voxel grid, whose values are the leaf area density.
    double leaf_area_density = 0.0;
    std::shared_ptr<const LeafOptics> leaves;
    // The densities, cell by cell (nullptr: the box has density 1 throughout).
    std::shared_ptr<const VoxelGrid> grid;

    bool canopy() const { return leaves != nullptr; }
    // The coefficients below are at density 1; a stretch of density ρ has ρ times them.
    // σ_t(ω) (1/m).
    double extinction(const glm::dvec3& dir) const;
    // Fraction of an interaction that is scattered: σ_s/σ_t, or ρ_L + τ_L.
    double albedo() const;
    // σ(ω'→ω) (1/(m·sr)).
    double scattering(const glm::dvec3& w_in, const glm::dvec3& w_out) const;
    // A direction after scattering (density σ(ω'→ω) / (albedo · σ_t(ω'))).
    glm::dvec3 sample_direction(const glm::dvec3& w_in, Rng& rng) const;
};

// One medium's stretch of a ray at one density: o + t·d for t in [t0, t1].
struct MediumInterval {
    double t0 = 0.0, t1 = 0.0;
    uint32_t medium = 0;
    double density = 1.0;  // multiplies the medium's coefficients
};

class Media {
  public:
    Media() = default;
    // Throws ConfigError-like InputError naming both boxes when two overlap.
    explicit Media(std::vector<Medium> media);
    bool empty() const { return media_.empty(); }
    size_t size() const { return media_.size(); }
    const Medium& operator[](size_t i) const { return media_[i]; }
    const std::vector<Medium>& items() const { return media_; }

    // The media along o + t·d (d unit), t in [0, t_max), in order of t, one interval per run
    // of equal density (empty voxels give none); `out` is cleared first.
    void intervals(const glm::dvec3& o, const glm::dvec3& d, double t_max,
                   std::vector<MediumInterval>& out) const;
    // Optical depth of the segment a → b.
    double optical_depth(const glm::dvec3& a, const glm::dvec3& b) const;
    // Optical depth along o + t·d (d unit), t in [0, t_max) (t_max may be infinite).
    double optical_depth_ray(const glm::dvec3& o, const glm::dvec3& d, double t_max) const;
    double transmission(const glm::dvec3& a, const glm::dvec3& b) const;

    // Free-path sampling along o + t·d, t in [0, t_max): the first interaction at the optical
    // depth −ln(u), u uniform in (0, 1]; nullopt when the ray leaves [0, t_max) first.
    struct Interaction {
        double t = 0.0;
        uint32_t medium = 0;
    };
    std::optional<Interaction> sample_interaction(const glm::dvec3& o, const glm::dvec3& d,
                                                  double t_max, double u) const;

  private:
    std::vector<Medium> media_;
};

// Reads "scene.media" (optional; absent = none). Voxel grids are loaded here (georeferenced
// ones placed in `frame`).
Media read_media(ConfigReader& scene, const LocalFrame& frame);

}  // namespace photongate::sim
