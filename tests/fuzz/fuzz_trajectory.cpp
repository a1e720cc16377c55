// libFuzzer: the trajectory CSV reader (sim/platform/trajectory.h), then the trajectory sampled
// at its ends and between them, linear and cubic.
#include "sim/core/geodesy.h"
#include "sim/core/units.h"
#include "sim/platform/trajectory.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    using namespace photongate;
    fuzz::quiet();
    static const LocalFrame frame(Geodetic{45.0 * kDegToRad, 7.0 * kDegToRad, 300.0});
    const auto& path = fuzz::write_input(data, size, ".csv");
    for (bool cubic : {false, true})
        fuzz::expect_refusal_or_success([&] {
            const sim::SampledTrajectory t = sim::load_trajectory_csv(path, frame, cubic);
            for (double u : {0.0, 0.25, 0.5, 0.999, 1.0})
                (void)t.at(t.t_begin() + u * (t.t_end() - t.t_begin()));
        });
    return 0;
}
