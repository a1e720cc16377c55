#include "products/crs_patch.h"

#include <array>
#include <cmath>
#include <glm/geometric.hpp>
#include <limits>

namespace photongate::products {
namespace {

// The stencil: the anchor, ±h along each axis, the four (±h, ±h) corners of each axis pair, and
// the check point, off every stencil line, near the patch's edge.
constexpr int kAxisPairs[3][2] = {{0, 1}, {0, 2}, {1, 2}};
constexpr double kCorner[4][2] = {{1, 1}, {1, -1}, {-1, 1}, {-1, -1}};
constexpr int kStencil = 1 + 6 + 12 + 1;
const glm::dvec3 kCheckOffsetM =
    glm::dvec3(0.55, -0.45, 0.6) * EnuToCrsPatch::kRadiusM;  // |.| = 0.93 kRadiusM

}  // namespace

glm::dvec3 EnuToCrsPatch::exact(const glm::dvec3& p_enu, const LocalFrame& frame,
                                const GeodeticToCrs& crs) {
    return crs(frame.geodetic_from_enu(p_enu));
}

void EnuToCrsPatch::build(const glm::dvec3& anchor_enu, const LocalFrame& frame,
                          const GeodeticToCrs& crs) {
    const double h = kStepM;
    std::array<glm::dvec3, kStencil> at;
    int n = 0;
    at[n++] = anchor_enu;
    for (int i = 0; i < 3; ++i)
        for (double s : {1.0, -1.0}) {
            glm::dvec3 p = anchor_enu;
            p[i] += s * h;
            at[n++] = p;
        }
    for (const auto& [i, j] : kAxisPairs)
        for (const auto& c : kCorner) {
            glm::dvec3 p = anchor_enu;
            p[i] += c[0] * h, p[j] += c[1] * h;
            at[n++] = p;
        }
    at[n++] = anchor_enu + kCheckOffsetM;
    std::array<Geodetic, kStencil> geodetic;
    for (int k = 0; k < kStencil; ++k) geodetic[k] = frame.geodetic_from_enu(at[k]);
    std::array<glm::dvec3, kStencil> f;
    anchor_ = anchor_enu, built_ = true;
    // A stencil point the CRS cannot take (outside its domain or a datum grid, up to 71 m from
    // the anchor): the patch is invalid and its points go through the exact map, as they did.
    if (!crs.try_transform(geodetic, f)) {
        valid_ = false, check_error_ = glm::dvec3(std::numeric_limits<double>::quiet_NaN());
        return;
    }
    f0_ = f[0];
    for (int i = 0; i < 3; ++i) {
        const glm::dvec3& fp = f[1 + 2 * i];
        const glm::dvec3& fm = f[2 + 2 * i];
        jacobian_[i] = (fp - fm) / (2.0 * h);
        const glm::dvec3 d2 = (fp - 2.0 * f0_ + fm) / (h * h);
        for (int c = 0; c < 3; ++c) hessian_[c][i][i] = d2[c];
    }
    for (int p = 0; p < 3; ++p) {
        const auto [i, j] = kAxisPairs[p];
        const glm::dvec3* q = &f[7 + 4 * p];
        const glm::dvec3 d2 = (q[0] - q[1] - q[2] + q[3]) / (4.0 * h * h);
        for (int c = 0; c < 3; ++c) hessian_[c][i][j] = hessian_[c][j][i] = d2[c];
    }
    valid_ = true;
    check_error_ = (*this)(at[kStencil - 1]) - f[kStencil - 1];
    // The tolerance per output component in its own units: kCheckToleranceM times how many of
    // those units a metre is here (a row of J), so degrees and feet are held to the same metres.
    for (int c = 0; c < 3; ++c) {
        const glm::dvec3 row(jacobian_[0][c], jacobian_[1][c], jacobian_[2][c]);
        const double tol = kCheckToleranceM * glm::length(row);
        if (!(std::abs(check_error_[c]) <= tol)) valid_ = false;  // NaN fails too
    }
}

bool EnuToCrsPatch::near(const glm::dvec3& p_enu) const {
    if (!built_) return false;
    const glm::dvec3 d = p_enu - anchor_;
    return glm::dot(d, d) <= kRadiusM * kRadiusM;
}

glm::dvec3 EnuToCrsPatch::operator()(const glm::dvec3& p_enu) const {
    const glm::dvec3 d = p_enu - anchor_;
    glm::dvec3 second;
    for (int c = 0; c < 3; ++c) second[c] = glm::dot(d, hessian_[c] * d);
    return f0_ + (jacobian_ * d + 0.5 * second);  // the small terms summed first
}

const EnuToCrsPatch* CrsPatchCache::find(const glm::dvec3& p_enu, const LocalFrame& frame,
                                         const GeodeticToCrs& crs) {
    ++points_;
    for (int k = 0; k < kSlots; ++k) {
        const int s = (last_ + k) % kSlots;
        if (slot_[s].near(p_enu)) {
            last_ = s;
            return slot_[s].valid() ? &slot_[s] : nullptr;
        }
    }
    if (built_ * kPointsPerPatch > points_) return nullptr;
    EnuToCrsPatch& p = slot_[next_];
    p.build(p_enu, frame, crs);
    ++built_, last_ = next_, next_ = (next_ + 1) % kSlots;
    return p.valid() ? &p : nullptr;
}

}  // namespace photongate::products
