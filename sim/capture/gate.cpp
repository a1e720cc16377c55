#include "sim/capture/gate.h"

#include <cmath>
#include <fmt/format.h>

namespace photongate::sim {

GateConfig read_gate(ConfigReader r) {
    GateConfig g;
    g.start_s = r.seconds("start_ns", std::nullopt, Range::closed(0, 1e7), "gate opening after emission").value();
    g.stop_s = r.seconds("stop_ns", std::nullopt, Range::closed(0, 1e7), "gate closing after emission").value();
    g.delta_s = r.seconds("delta_ns", std::nullopt, Range::closed(1e-3, 1e6), "bin width").value();
    if (!(g.stop_s > g.start_s))
        r.fail("stop_ns", fmt::format("must be greater than start_ns = {:g} ns", g.start_s * 1e9));
    const double n = (g.stop_s - g.start_s) / g.delta_s;
    // A gate that is a whole number of bins up to rounding keeps that number; otherwise round up.
    g.n_bins = uint32_t(std::abs(n - std::round(n)) < 1e-6 ? std::round(n) : std::ceil(n));
    if (n > 1e7) r.fail("delta_ns", fmt::format("gives {:.0f} bins; at most 1e7 bins per pulse", n));
    g.stop_s = g.start_s + g.n_bins * g.delta_s;
    return g;
}

}  // namespace photongate::sim
