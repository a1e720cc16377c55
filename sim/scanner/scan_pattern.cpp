#include "sim/scanner/scan_pattern.h"

#include <cmath>

#include "sim/core/units.h"

namespace photongate::sim {

glm::dvec3 mount_angles_rad(const ScanPattern& pattern, double t) {
    return std::visit(
        [&](const auto& p) -> glm::dvec3 {
            using T = std::decay_t<decltype(p)>;
            if constexpr (std::is_same_v<T, StaticMount>) {
                return {p.angle_rad, 0, 0};
            } else if constexpr (std::is_same_v<T, SinusoidalMount>) {
                return {p.amplitude_rad * std::sin(2 * kPi * p.rate_hz * t + p.phase_rad), 0, 0};
            } else if constexpr (std::is_same_v<T, TriangleMount>) {
                // Same phase convention as the sine: 0 at phase 0, rising, peak at a quarter
                // period.
                double x = p.rate_hz * t + p.phase_rad / (2 * kPi);
                x -= std::floor(x);  // [0, 1)
                const double tri = x < 0.25 ? 4 * x : (x < 0.75 ? 2 - 4 * x : 4 * x - 4);
                return {p.amplitude_rad * tri, 0, 0};
            } else {
                return {0, p.off_nadir_rad, 2 * kPi * p.rate_hz * t + p.phase_rad};
            }
        },
        pattern);
}

ScanPattern read_scan_pattern(std::optional<ConfigReader> r) {
    if (!r) return StaticMount{};
    const std::string type =
        r->choice("type", "static", {"static", "sinusoidal", "triangle", "conical"},
                  "scan pattern of the mount");
    if (type == "static")
        return StaticMount{
            r->radians("angle_deg", 0.0, Range::closed(-90, 90), "fixed across-track angle")
                .value()};
    if (type == "conical") {
        ConicalMount m;
        m.off_nadir_rad =
            r->radians("off_nadir_deg", std::nullopt, Range::closed(0, 89), "cone half-angle")
                .value();
        m.rate_hz =
            r->si("rotation_rate_hz", std::nullopt, Range::closed(0, 1e4), "rotations per second");
        m.phase_rad =
            r->radians("phase_deg", 0.0, Range::closed(-360, 360), "azimuth at t = 0").value();
        return m;
    }
    const double a =
        r->radians("amplitude_deg", std::nullopt, Range::closed(0, 89), "half the scan width")
            .value();
    const double f =
        r->si("scan_rate_hz", std::nullopt, Range::closed(0, 1e4), "scan lines per second");
    const double ph =
        r->radians("phase_deg", 0.0, Range::closed(-360, 360), "phase at t = 0").value();
    if (type == "sinusoidal") return SinusoidalMount{a, f, ph};
    return TriangleMount{a, f, ph};
}

}  // namespace photongate::sim
