#include "sim/photon/atmosphere.h"

namespace photongate::sim {

Atmosphere read_atmosphere(std::optional<ConfigReader> r) {
    Atmosphere a;
    if (!r) return a;
    a.extinction_per_m = r->number("extinction_per_m", 0.0, Range::closed(0.0, 1.0),
                                   "extinction coefficient α of the homogeneous atmosphere");
    a.backscatter_per_m_sr = r->number("backscatter_per_m_sr", 0.0, Range::closed(0.0, 1.0),
                                       "volume backscatter coefficient β_π");
    if (a.backscatter_per_m_sr > 0.0)
        r->fail("backscatter_per_m_sr",
                "atmospheric backscatter returns (the analytic Measures-equation solver) are not "
                "implemented yet; expected 0");
    return a;
}

}  // namespace photongate::sim
