#include "sim/scene/sun.h"

namespace photongate::sim {

std::optional<Sun> read_sun(std::optional<ConfigReader> r) {
    if (!r) return std::nullopt;
    Sun s;
    s.zenith_rad = r->radians("zenith_deg", std::nullopt, Range::closed(0, 180),
                              "solar zenith angle (≥ 90: night, no passive light)")
                       .value();
    s.azimuth_rad = r->radians("azimuth_deg", 0.0, Range::closed(-360, 360),
                               "solar azimuth, clockwise from north")
                        .value();
    s.irradiance_w_m3 =
        r->si("irradiance_w_m2_nm", std::nullopt, Range::closed(0, 100),
              "spectral irradiance at the top of the atmosphere at the laser wavelength "
              "(0.64 W/(m² nm) at 1064 nm)");
    s.transmission = r->number("transmission", 1.0, Range::closed(0, 1),
                               "one-way atmospheric transmission along the sun's path");
    return s;
}

}  // namespace photongate::sim
