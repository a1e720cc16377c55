// A spaceborne altimeter end to end (examples/spaceborne: 500 km, 7 km/s, a 9 m footprint):
// simulate, detect with the calibrated linear receiver and points, then every point put back
// into the scene's ENU frame must lie on the plane it came from (ENU up 0) within the ranging
// noise: |mean| ≤ 1 cm (issue 10's calibrated-receiver bound) + 5 SE.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <vector>

#include "products/las_io.h"
#include "products/raster_io_transform.h"
#include "sim/core/geodesy.h"
#include "sim/core/units.h"
#include "tests/support/cli_support.h"

namespace {

namespace fs = std::filesystem;
const photongate::test::CliSession cli("spaceborne");
using photongate::test::CliResult;

TEST(Spaceborne, PointsFrom500KilometresLieOnThePlane) {
    const std::string scene =
        std::string(PHOTONGATE_SOURCE_DIR) + "/examples/spaceborne/scene.json";
    const std::string det =
        std::string(PHOTONGATE_SOURCE_DIR) + "/examples/detectors/linear_waveform.json";
    const fs::path cube = cli.dir() / "sb.h5", dets = cli.dir() / "sb_det.h5",
                   las = cli.dir() / "sb.las";
    CliResult r =
        cli.run("simulate " + scene + " --set tasks[0].pulses=400 -q -o " + cube.string());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    r = cli.run("detect " + cube.string() + " --detector " + det + " -q -o " + dets.string());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    r = cli.run("points " + dets.string() + " --signal-only -q -o " + las.string());
    ASSERT_EQ(r.exit_code, 0) << r.err;

    using namespace photongate;
    products::LasReader reader(las);
    const products::CrsToGeodetic to_geodetic(reader.header().crs, las.string());
    const LocalFrame frame(Geodetic{45.0 * kDegToRad, -100.0 * kDegToRad, 400.0});
    std::vector<double> up;
    products::LasPoint p;
    while (reader.read(p)) up.push_back(frame.enu_from_geodetic(to_geodetic({p.x, p.y, p.z})).z);
    ASSERT_GT(up.size(), 350u) << "nearly every pulse gives a point";
    double mean = 0, var = 0;
    for (double u : up) mean += u;
    mean /= double(up.size());
    for (double u : up) var += (u - mean) * (u - mean);
    const double sd = std::sqrt(var / double(up.size() - 1)),
                 se = sd / std::sqrt(double(up.size()));
    std::printf("spaceborne: %zu points, mean ENU up %+.4f m, sd %.4f m, SE %.4f m\n", up.size(),
                mean, sd, se);
    // The 1 mm LAS steps add ≤ 0.3 mm rms; the footprint is flat, so sd is the ranging noise.
    EXPECT_LT(std::abs(mean), 0.01 + 5 * se) << "mean ENU up " << mean << " m, sd " << sd;
    EXPECT_LT(sd, 0.05) << "ranging noise of a 1.5 ns pulse, calibrated";
}

}  // namespace
