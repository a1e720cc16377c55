// ENU → output CRS over a small patch, for the points stage's georeferencing. The exact map,
//   f(p) = crs(geodetic(p)),   LocalFrame (GeographicLib) then GeodeticToCrs (OSR/PROJ),
// costs ~0.4 µs a point, most of the points stage on a large survey. A pulse's detections lie
// within metres of each other, where f is smooth to far below the LAS file's 1 mm steps, so a
// patch holds f's second-order Taylor expansion about an anchor point a:
//   f(a + d) ≈ f(a) + J d + ½ dᵀ H d,   |d| ≤ kRadiusM,
// with J and H from central differences of f with step kStepM (19 exact transforms). Error:
//   truncation  |d|³ |f'''| / 6, with |f'''| ~ 1/R² (R the Earth's radius): ~1e-10 m at 50 m;
//   rounding    the exact map's own ε_f ~ 1e-9 m (a few ulps of a 5e6 m northing), amplified
//               by the differences, ~ε_f (1 + 2|d|/h + 6|d|²/h²) ≤ 1e-8 m at |d| ≤ h = 50 m
//               (the CrsPatch test measures 4.7–5.6 nm in UTM, geographic and US-feet CRSs);
// both at least 10⁵ times below the 1 mm coordinate step. A map that is not smooth over the patch
// (a geographic CRS across the antimeridian, a pole) is caught by a twentieth exact transform at
// a point off the stencil: if the expansion misses it by more than kCheckToleranceM (1 µm, in
// CRS units per metre of the map's local scale: a coarse guard against a broken expansion, not
// the accuracy, which the test measures at nanometres), the patch is marked invalid and its
// points are transformed exactly; so are the points of a patch whose stencil the CRS cannot
// transform. Deterministic: the result depends only on the anchor and the point.
#pragma once

#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>

#include "products/raster_io_transform.h"
#include "sim/core/geodesy.h"

namespace photongate::products {

class EnuToCrsPatch {
  public:
    static constexpr double kRadiusM = 50.0;
    static constexpr double kStepM = 50.0;
    static constexpr double kCheckToleranceM = 1e-6;

    // The exact map at one point.
    static glm::dvec3 exact(const glm::dvec3& p_enu, const LocalFrame& frame,
                            const GeodeticToCrs& crs);

    // Expands f about `anchor_enu`; 20 exact transforms in one OSR call.
    void build(const glm::dvec3& anchor_enu, const LocalFrame& frame, const GeodeticToCrs& crs);

    bool built() const { return built_; }
    // False when the check point disagreed: use exact() for points near this anchor.
    bool valid() const { return valid_; }
    // Within kRadiusM of the anchor (whether or not the patch is valid).
    bool near(const glm::dvec3& p_enu) const;
    // The expansion at p_enu; the caller has checked valid() and near().
    glm::dvec3 operator()(const glm::dvec3& p_enu) const;
    // What the check point missed by, in CRS units (for tests and the stats).
    const glm::dvec3& check_error() const { return check_error_; }

  private:
    bool built_ = false, valid_ = false;
    glm::dvec3 anchor_{0.0}, f0_{0.0}, check_error_{0.0};
    glm::dmat3 jacobian_{0.0};  // column i = ∂f/∂p_i
    glm::dmat3 hessian_[3];     // per output component c: ∂²f_c/∂p_i∂p_j
};

// The patches a run of points (one block of the points stage) uses: up to kSlots at a time,
// the one that served the last point tried first, so a scan line that sweeps back and forth
// re-uses its patches. A patch costs 20 exact transforms, so one is built only while the run
// has had at least kPointsPerPatch points per patch built: scattered points (none within
// kRadiusM of another) then cost at most 20/kPointsPerPatch exact transforms more than exact
// transforms alone. Deterministic: what serves a point depends only on the points before it.
class CrsPatchCache {
  public:
    static constexpr int kSlots = 8;
    static constexpr size_t kPointsPerPatch = 64;

    // The valid patch near p_enu, built if need be; nullptr: transform p_enu exactly.
    const EnuToCrsPatch* find(const glm::dvec3& p_enu, const LocalFrame& frame,
                              const GeodeticToCrs& crs);
    size_t built() const { return built_; }

  private:
    EnuToCrsPatch slot_[kSlots];
    int last_ = 0, next_ = 0;
    size_t points_ = 0, built_ = 0;
};

}  // namespace photongate::products
