#include "sim/capture/gate.h"

#include <fmt/format.h>

#include <cmath>

namespace photongate::sim {
namespace {

uint32_t bins_for(ConfigReader& r, const char* key, double span_s, double delta_s) {
    const double n = span_s / delta_s;
    if (n > 1e7)
        r.fail("delta_ns", fmt::format("gives {:.0f} bins; at most 1e7 bins per pulse", n));
    // A span that is a whole number of bins up to rounding keeps that number; otherwise round up.
    (void)key;
    return uint32_t(std::abs(n - std::round(n)) < 1e-6 ? std::round(n) : std::ceil(n));
}

}  // namespace

GateConfig read_gate(ConfigReader r) {
    GateConfig g;
    const std::string mode =
        r.choice("mode", "fixed", {"fixed", "range_tracking"}, "fixed or range-tracking gate");
    g.delta_s = r.seconds("delta_ns", std::nullopt, Range::closed(1e-3, 1e6), "bin width").value();
    if (mode == "fixed") {
        g.start_s = r.seconds("start_ns", std::nullopt, Range::closed(0, 1e7),
                              "gate opening after emission")
                        .value();
        g.stop_s =
            r.seconds("stop_ns", std::nullopt, Range::closed(0, 1e7), "gate closing after emission")
                .value();
        if (!(g.stop_s > g.start_s))
            r.fail("stop_ns",
                   fmt::format("must be greater than start_ns = {:g} ns", g.start_s * 1e9));
        g.n_bins = bins_for(r, "stop_ns", g.stop_s - g.start_s, g.delta_s);
        g.stop_s = g.start_s + g.duration_s();
        for (const char* k : {"window_ns", "offset_ns"})
            if (r.has(k)) r.fail(k, "only for \"mode\": \"range_tracking\"");
        r.declare_consumed("window_ns"), r.declare_consumed("offset_ns");
        return g;
    }
    g.mode = GateConfig::Mode::kRangeTracking;
    g.window_s = r.seconds("window_ns", std::nullopt, Range::open_closed(0, 1e7),
                           "window centred on the expected return")
                     .value();
    g.offset_s =
        r.seconds("offset_ns", 0.0, Range::closed(-1e6, 1e6), "shift of the window centre").value();
    g.n_bins = bins_for(r, "window_ns", g.window_s, g.delta_s);
    if (r.has("start_ns"))
        g.fallback_start_s = r.seconds("start_ns", std::nullopt, Range::closed(0, 1e7),
                                       "window start where the optical axis misses the scene")
                                 .value();
    else
        r.declare_consumed("start_ns");
    if (r.has("stop_ns"))
        r.fail("stop_ns", "a range-tracking gate is set by window_ns, not stop_ns");
    r.declare_consumed("stop_ns");
    g.start_s = g.fallback_start_s.value_or(0.0);
    g.stop_s = g.start_s + g.duration_s();
    return g;
}

}  // namespace photongate::sim
