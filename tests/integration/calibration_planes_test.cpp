// The calibrated receiver end to end (issue 10): single-pixel linear-mode surveys over a flat and
// a 15°-tilted plane (triangle scanner ±14°, so incidence up to 29°), simulate → detect →
// points, every discriminator, pulse widths 1 to 6 ns, noise-free target at high SNR below the
// ADC's full scale. The points (LAS, UTM) are taken back to ENU and their signed distance to the
// plane measured. Target (issue 10): |mean| ≤ 1 cm, std ≤ 3 cm. What is left after calibration
// is the walk of a return widened by the footprint's range spread (docs/calibration.md), a
// systematic the target bounds; "calibration": "none" must show the raw offsets, so the test
// can fail.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <glm/geometric.hpp>
#include <map>
#include <string>
#include <vector>

#include "products/las_io.h"
#include "products/raster_io.h"
#include "products/raster_io_transform.h"
#include "sim/core/geodesy.h"
#include "sim/core/units.h"
#include "tests/support/cli_support.h"

namespace photongate {
namespace {

using test::run_cli;

constexpr double kAltitude = 640.0;
constexpr double kPrfHz = 2000.0;

std::string num(double v) {
    char b[64];
    std::snprintf(b, sizeof b, "%.17g", v);
    return b;
}

// A plane through the ENU origin with its normal tilted by tilt_deg about the flight (east) axis.
glm::dvec3 plane_normal(double tilt_deg) {
    const double t = tilt_deg * kDegToRad;
    return {0.0, std::sin(t), std::cos(t)};
}

std::string scene_json(double tilt_deg, double pulse_fwhm_ns, int pulses) {
    const glm::dvec3 n = plane_normal(tilt_deg);
    return std::string(R"({"scene": {"origin": {"lat_deg": 43.0, "lon_deg": -81.0, "h_m": 300.0},
      "geometry": [{"type": "plane", "point_enu_m": [0, 0, 0], "normal_enu": [0, )") +
           num(n.y) + ", " + num(n.z) + R"(], "half_size_m": 700, "material": "soil"}],
      "materials": {"soil": {"brdf": "lambertian", "reflectance": 0.3}}},
    "instrument": {
      "source": {"wavelength_nm": 1064, "pulse_energy_uj": 20, "pulse_shape": "gaussian", "pulse_fwhm_ns": )" +
           num(pulse_fwhm_ns) + R"(,
                 "beam_profile": "gaussian", "divergence_mrad": 0.3, "prf_hz": 2000},
      "receiver": {"aperture_diameter_m": 0.1, "optics_transmission": 0.8,
                   "focal_plane": {"rows": 1, "cols": 1, "ifov_urad": 600}},
      "gate": {"mode": "range_tracking", "window_ns": 300, "delta_ns": 0.1}},
    "platform": {"flight_lines": [{"start_enu_m": [-10, 0, )" +
           num(kAltitude) + R"(], "heading_deg": 90, "speed_mps": 50, "length_m": 40}],
                 "mount": {"type": "triangle", "amplitude_deg": 14, "scan_rate_hz": 20, "phase_deg": 0}},
    "tasks": [{"start_s": 0.0, "pulses": )" +
           std::to_string(pulses) + R"(}],
    "simulation": {"photons_per_pulse": 3000, "seed": 3}})";
}

std::string detector_json(const std::string& discriminator, const std::string& calibration) {
    return R"({"mode": "linear", "quantum_efficiency": 0.38, "dark_count_rate_hz": 0, "gain": 100,
      "excess_noise_k": 0.02, "impulse_response_fwhm_ns": 2.6, "thermal_noise_electrons": 100,
      "sample_period_ns": 0.5, "adc_bits": 16, "threshold_sigma": 5, "discriminator": ")" +
           discriminator + R"(", "calibration": ")" + calibration +
           R"(", "max_returns": 4, "seed": 5})";
}

void write(const std::filesystem::path& p, const std::string& s) {
    std::ofstream(p) << s;
}

struct PlaneError {
    double mean_m = 0, std_m = 0;
    size_t n = 0;
};

// Signed distance (along the plane's normal) to the plane of each pulse's strongest return. (A
// thermal-noise crossing on a return's rising edge can split off a weak early return: a detector
// effect, not a calibration one, and points keep it as a return of its own.)
PlaneError plane_error(const std::filesystem::path& las, double tilt_deg) {
    products::LasReader r(las);
    const products::CrsToGeodetic to_geo(r.header().crs, las.string());
    const LocalFrame frame(Geodetic{43.0 * kDegToRad, -81.0 * kDegToRad, 300.0});
    const glm::dvec3 n = plane_normal(tilt_deg);
    std::map<int64_t, std::pair<uint16_t, double>> strongest;  // pulse → (intensity, distance)
    products::LasPoint p;
    while (r.read(p)) {
        const int64_t pulse = int64_t(std::floor(p.gps_time_s * kPrfHz));
        const glm::dvec3 enu = frame.enu_from_geodetic(to_geo({p.x, p.y, p.z}));
        auto [it, fresh] = strongest.try_emplace(pulse, p.intensity, glm::dot(enu, n));
        if (!fresh && p.intensity > it->second.first) it->second = {p.intensity, glm::dot(enu, n)};
    }
    double s = 0, s2 = 0;
    for (const auto& [pulse, v] : strongest) s += v.second, s2 += v.second * v.second;
    PlaneError e;
    e.n = strongest.size();
    if (e.n) e.mean_m = s / e.n, e.std_m = std::sqrt(std::max(0.0, s2 / e.n - e.mean_m * e.mean_m));
    return e;
}

class CalibratedPlanes : public ::testing::Test {
  protected:
    // simulate once per (tilt, pulse width); detect and points for each discriminator.
    PlaneError run(double tilt_deg, double fwhm_ns, const std::string& disc,
                   const std::string& calibration) {
        const auto dir = test::cli_scratch_dir("calplanes");
        const std::string tag = "t" + num(tilt_deg) + "_w" + num(fwhm_ns);
        const auto cube = dir / (tag + ".h5");
        if (!std::filesystem::exists(cube)) {
            write(dir / (tag + ".json"), scene_json(tilt_deg, fwhm_ns, 300));
            const auto r = run_cli("simulate " + (dir / (tag + ".json")).string() + " -o " +
                                       cube.string() + " --threads 2 --quiet",
                                   dir);
            EXPECT_EQ(r.exit_code, 0) << r.err;
        }
        const std::string dtag = tag + "_" + disc + "_" + calibration;
        write(dir / (dtag + ".json"), detector_json(disc, calibration));
        const auto det = dir / (dtag + ".det.h5"), las = dir / (dtag + ".las");
        auto r =
            run_cli("detect " + cube.string() + " --detector " + (dir / (dtag + ".json")).string() +
                        " -o " + det.string() + " --overwrite --quiet",
                    dir);
        EXPECT_EQ(r.exit_code, 0) << r.err;
        r = run_cli("points " + det.string() + " -o " + las.string() + " --overwrite --quiet", dir);
        EXPECT_EQ(r.exit_code, 0) << r.err;
        return plane_error(las, tilt_deg);
    }
};

TEST_F(CalibratedPlanes, PointsLieOnFlatAndTiltedPlanesForEveryDiscriminatorAndPulseWidth) {
    for (double tilt : {0.0, 15.0})
        for (double fwhm : {1.0, 3.2, 6.0})
            for (const char* disc : {"threshold", "constant_fraction", "peak"}) {
                const PlaneError e = run(tilt, fwhm, disc, "t0_walk");
                std::printf(
                    "tilt %4.1f deg  pulse %.1f ns  %-17s  n %zu  mean %+.4f m  std %.4f m\n", tilt,
                    fwhm, disc, e.n, e.mean_m, e.std_m);
                ASSERT_GE(e.n, 280u);
                EXPECT_LE(std::abs(e.mean_m), 0.01) << tilt << " deg, " << fwhm << " ns, " << disc;
                // The 6 ns leading edge is the widest: 3.07–3.18 cm with the amplitude-only
                // table, 2.2–2.4 cm with its width term (the std's standard error is ~0.1 cm at
                // n = 300).
                EXPECT_LE(e.std_m, 0.03) << tilt << " deg, " << fwhm << " ns, " << disc;
            }
}

TEST_F(CalibratedPlanes, WithoutCalibrationTheRawOffsetsReturn) {
    // The raw leading edge fires nanoseconds early: points metres... decimetres above the plane.
    const PlaneError thr = run(0.0, 3.2, "threshold", "none");
    EXPECT_GT(thr.mean_m, 0.3);
    const PlaneError cfd = run(0.0, 3.2, "constant_fraction", "none");
    EXPECT_GT(cfd.mean_m, 0.05);
}

}  // namespace
}  // namespace photongate
