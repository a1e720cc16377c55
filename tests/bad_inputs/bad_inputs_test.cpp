// The bad-input catalogue (issue 13, item 2), part one: malformed configs, option values, files
// and output paths. Each case expects a non-zero exit and a message naming the file, key or
// record and the problem, and no output left that looks complete. Damaged HDF5 files and
// rasters are made with /usr/bin/python3 (h5py, GDAL) from a good one.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/file.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "tests/bad_inputs/bad_input_support.h"
#include "tests/support/cli_support.h"

namespace {

namespace fs = std::filesystem;
using photongate::test::CliResult;
using photongate::test::slurp;
using namespace photongate::test::bad;

// ---- configs ----

TEST(BadInputs, DeeplyNestedJsonIsRefusedNotACrash) {
    const fs::path p = write(
        "deep.json", "{\"scene\": " + std::string(100000, '[') + std::string(100000, ']') + "}");
    expect_error(run("validate " + p.string()), 1, {p.string(), "nested deeper than 64"});
}

TEST(BadInputs, KeyGivenTwiceIsNamed) {
    std::string s = slurp(kExample);
    s.insert(s.find('{') + 1, "\"tasks\": [], ");
    const fs::path p = write("twice.json", s);
    expect_error(run("validate " + p.string()), 1, {p.string(), "tasks", "key given twice"});
}

TEST(BadInputs, NullValueIsNamedAndSetNullRestoresTheDefault) {
    std::string s = slurp(kExample);
    const fs::path p =
        write("null.json", s.insert(s.find("\"simulation\": {") + 15, "\"view_margin_m\": null, "));
    expect_error(run("validate " + p.string()), 1,
                 {p.string(), "simulation.view_margin_m", "is null"});
    EXPECT_EQ(run("validate " + p.string() + " --set simulation.view_margin_m=null").exit_code, 0);
}

// ---- option values ----

TEST(BadInputs, NanAndInfOptionValuesAreRefused) {
    // The points flags are the points section's keys, read by its reader: NaN and inf are not
    // numbers there, and the message names the key and its range.
    expect_error(run("points x.h5 -o y.las --denoise-radius nan"), 1,
                 {"denoise.radius_m", "\"nan\"", "must be a number in (0, 10000]"});
    expect_error(run("points x.h5 -o y.las --thin-voxel-m inf"), 1,
                 {"thin_voxel_m", "must be a number in [0, 10000]"});
    expect_error(run("points x.h5 -o y.las --denoise-radius-m -nan"), 1,
                 {"denoise.radius_m", "must be a number"});
    // So are the dem flags (the dem section's keys); the other commands' numeric flags are
    // checked as they are parsed.
    expect_error(run("dem x.las -o y.tif --resolution-m nan"), 1,
                 {"resolution_m", "must be a number in (0, 100000]"});
    for (const char* cmd : {"compare a.tif --truth b.tif -o out --density-pts-m2 nan",
                            "compare a.tif --truth b.tif -o out --density-pts-m2 inf"})
        expect_error(run(cmd), 1, {"finite"});
}

// ---- outputs ----

TEST(BadInputs, OutputThatIsAnInputIsRefusedEvenWithOverwrite) {
    const fs::path cube = temp_dir() / "in_place.h5";
    fs::copy_file(good_cube(), cube, fs::copy_options::overwrite_existing);
    const std::string before = slurp(cube);
    expect_error(run("detect " + cube.string() + " --detector " + kGeiger + " -o " + cube.string() +
                     " --overwrite -q"),
                 1, {cube.string(), "the output is also an input"});
    EXPECT_TRUE(slurp(cube) == before) << "the input was changed";
}

// A file the scene reads (here its DEM) is an input too: simulate used to overwrite it with the
// cube, exit 0, and the scene no longer loaded.
TEST(BadInputs, OutputThatIsAFileTheSceneReadsIsRefused) {
    const fs::path dir = temp_dir() / "hills_copy";
    fs::create_directories(dir);
    for (const char* f : {"scene.json", "hills_dem.tif"})
        fs::copy_file(kSource + "/examples/hills/" + f, dir / f,
                      fs::copy_options::overwrite_existing);
    const std::string before = slurp(dir / "hills_dem.tif");
    expect_error(run("simulate " + (dir / "scene.json").string() + " -o " +
                     (dir / "hills_dem.tif").string() + " --overwrite --photons 100 -q"),
                 1, {(dir / "hills_dem.tif").string(), "the output is also an input"});
    EXPECT_TRUE(slurp(dir / "hills_dem.tif") == before) << "the DEM was changed";
    EXPECT_FALSE(fs::exists(dir / "hills_dem.tif.resume"));
}

TEST(BadInputs, LazOutputNameIsRefusedBeforeAnyWork) {
    const fs::path det = temp_dir() / "det_for_laz.h5";
    ASSERT_EQ(run("detect " + good_cube().string() + " --detector " + kGeiger + " -o " +
                  det.string() + " --overwrite -q")
                  .exit_code,
              0);
    const fs::path laz = temp_dir() / "points.LAZ";
    expect_error(run("points " + det.string() + " -o " + laz.string() + " -q"), 2,
                 {laz.string(), "writes LAS, not LAZ"});
    EXPECT_FALSE(fs::exists(laz));
    const fs::path laz2 = temp_dir() / "survey.laz";
    expect_error(
        run("survey " + kExample + " --detector " + kGeiger + " -o " + laz2.string() + " -q"), 2,
        {laz2.string(), "writes LAS, not LAZ"});
    EXPECT_FALSE(fs::exists(laz2));
}

// ---- damaged cubes ----

TEST(BadInputs, CubeWithNanCountsIsAnInputError) {
    const fs::path cube = damaged_h5(good_cube(), "nan_cube.h5", "f['cube/values'][3] = np.nan");
    const fs::path out = temp_dir() / "nan_det.h5";
    expect_error(
        run("detect " + cube.string() + " --detector " + kGeiger + " -o " + out.string() + " -q"),
        2, {cube.string(), "pulse 0", "finite"});
    EXPECT_FALSE(fs::exists(out));
}

// Found by fuzz_cube (tests/fuzz): a span offset or length past the values dataset sized the
// reader's value buffer (10.6 GB) before anything checked it; a span count past the spans
// stored could overflow the bounds check.
TEST(BadInputs, CubeWithSpansBeyondItsValuesIsAnInputErrorNotAnAllocation) {
    struct Case {
        const char* name;
        const char* edit;
        std::vector<std::string> expect;
    };
    for (const Case& c :
         {Case{"huge_length", "f['cube/span_length'][0] = 2**31", {"span 0", "reaches beyond"}},
          Case{"huge_offset", "f['cube/span_offset'][0] = 2**62", {"span 0", "reaches beyond"}},
          Case{"wrapping_count",
               "f['pulses/span_count'][0] = 2**64 - 1",
               {"pulse 0", "beyond the"}}}) {
        const fs::path cube = damaged_h5(good_cube(), std::string(c.name) + ".h5", c.edit);
        const fs::path out = temp_dir() / (std::string(c.name) + "_det.h5");
        expect_error(run("detect " + cube.string() + " --detector " + kGeiger + " -o " +
                         out.string() + " -q"),
                     2, {cube.string(), c.expect[0], c.expect[1]});
        EXPECT_FALSE(fs::exists(out)) << c.name;
    }
}

TEST(BadInputs, CubeWithZeroBinWidthIsAnInputError) {
    const fs::path cube = damaged_h5(good_cube(), "zero_delta.h5", "f.attrs['gate_delta_s'] = 0.0");
    expect_error(run("info " + cube.string()), 2, {cube.string(), "gate_delta_s = 0"});
    const fs::path out = temp_dir() / "zero_det.h5";
    expect_error(
        run("detect " + cube.string() + " --detector " + kGeiger + " -o " + out.string() + " -q"),
        2, {"gate_delta_s = 0"});
    EXPECT_FALSE(fs::exists(out));
}

// A cube whose mounting rotation, background rates or gate starts are impossible: detect used
// to accept them with exit 0 (a NaN rate silently emptied the pulse, a zero quaternion went on
// to put points kilometres off).
TEST(BadInputs, CubeWithImpossibleMountingRatesOrGateStartsIsAnInputError) {
    const EditCase cases[] = {
        {"zero_boresight",
         "f.attrs['q_body_from_boresight'] = [0.0, 0.0, 0.0, 0.0]",
         {"attribute q_body_from_boresight", "norm 0"}},
        {"scaled_rx",
         "f.attrs['q_instr_from_rx'] = [5.0, 0.0, 0.0, 0.0]",
         {"q_instr_from_rx", "norm 5"}},
        {"nan_lever_arm",
         "f.attrs['lever_arm_body_m'] = [float('nan'), 0.0, 0.0]",
         {"lever_arm_body_m", "not finite"}},
        {"nan_background",
         "f['pulses/background_rate_hz'][0, 0, 0] = float('nan')",
         {"pulse 0", "background_rate_hz of pixel 0", "nan"}},
        {"negative_background",
         "f['pulses/background_rate_hz'][0, 0, 3] = -5.0",
         {"pulse 0", "background_rate_hz of pixel 3", "-5"}},
        {"nan_gate_start",
         "f['pulses/gate_start_s'][0] = float('nan')",
         {"pulse 0", "gate_start_s"}},
    };
    for (const EditCase& c : cases) {
        const fs::path cube = damaged_h5(good_cube(), std::string(c.name) + "_cube.h5", c.edit);
        const fs::path out = temp_dir() / (std::string(c.name) + "_det.h5");
        const CliResult r = run("detect " + cube.string() + " --detector " + kGeiger + " -o " +
                                out.string() + " -q");
        expect_error(r, 2, c.names);
        EXPECT_NE(r.err.find(cube.string()), std::string::npos) << c.name << ": " << r.err;
        EXPECT_FALSE(fs::exists(out)) << c.name;
        // Refused at pulse 0: no finished pulse, so no journal either.
        EXPECT_FALSE(fs::exists(out.string() + ".resume")) << c.name;
    }
}

// ---- damaged detections files ----

TEST(BadInputs, DetectionsWithImpossibleGeometryAreInputErrors) {
    const fs::path good = temp_dir() / "good_det.h5";
    ASSERT_EQ(run("detect " + good_cube().string() + " --detector " + kGeiger + " -o " +
                  good.string() + " --overwrite -q")
                  .exit_code,
              0);
    const EditCase cases[] = {
        {"zero_q",
         "f['pulses/reported_platform_q_enu_from_body'][0] = [0, 0, 0, 0]",
         {"pulse 0", "reported_platform_q_enu_from_body", "norm 0"}},
        {"zero_los", "f['focal_plane/los_rx'][0, 0] = [0, 0, 0]", {"los_rx of pixel 0", "norm 0"}},
        {"negative_time", "f['detections/time_s'][0] = -1e-6", {"detection 0", "time_s = -1e-06"}},
        {"nan_position",
         "f['pulses/reported_platform_position_enu_m'][1] = [float('nan'), 0, 0]",
         {"pulse 1", "reported_platform_position_enu_m", "not finite"}},
        // The file-level mounting rotations, read for georeferencing (points went ~2 km off).
        {"zero_boresight",
         "f.attrs['q_body_from_boresight'] = [0.0, 0.0, 0.0, 0.0]",
         {"q_body_from_boresight", "norm 0"}},
    };
    for (const EditCase& c : cases) {
        const fs::path det = damaged_h5(good, std::string(c.name) + ".h5", c.edit);
        const fs::path las = temp_dir() / (std::string(c.name) + ".las");
        expect_error(run("points " + det.string() + " -o " + las.string() + " -q"), 2, c.names);
        EXPECT_FALSE(fs::exists(las)) << c.name;
    }
}

// A linear file's time over threshold feeds the walk table's width term: a negative or infinite
// one (NaN is "unknown"), or a column of another length, is refused before any point is written.
TEST(BadInputs, DetectionsWithADamagedTimeOverThresholdAreInputErrors) {
    const EditCase cases[] = {
        {"negative_width",
         "f['detections/width_s'][0] = -1e-9",
         {"detection 0", "width_s = -1e-09"}},
        {"infinite_width",
         "f['detections/width_s'][0] = float('inf')",
         {"detection 0", "width_s = inf"}},
        {"short_width",
         "w = f['detections/width_s'][1:]; del f['detections/width_s']; "
         "f['detections/width_s'] = w",
         {"detection datasets have different lengths"}},
    };
    for (const EditCase& c : cases) {
        const fs::path det = damaged_h5(good_detections(), std::string(c.name) + ".h5", c.edit);
        const fs::path las = temp_dir() / (std::string(c.name) + ".las");
        expect_error(run("points " + det.string() + " -o " + las.string() + " -q"), 2, c.names);
        EXPECT_FALSE(fs::exists(las)) << c.name;
    }
}

// ---- output CRSs ----

TEST(BadInputs, GeocentricOutputCrsIsRefusedAndGeographicWorksFarFromZero) {
    const fs::path det = temp_dir() / "crs_det.h5";
    ASSERT_EQ(run("detect " + good_cube().string() + " --detector " + kGeiger + " -o " +
                  det.string() + " --overwrite -q")
                  .exit_code,
              0);
    const fs::path ecef = temp_dir() / "ecef.las";
    expect_error(run("points " + det.string() + " -o " + ecef.string() + " --crs EPSG:4978 -q"), 2,
                 {"--crs EPSG:4978", "geocentric"});
    EXPECT_FALSE(fs::exists(ecef));
    // The example scene is at 77.6 deg W: beyond the +-21.47 deg an offset of 0 allows at 1e-8 deg.
    const fs::path geo = temp_dir() / "geo.las", utm = temp_dir() / "utm.las";
    ASSERT_EQ(
        run("points " + det.string() + " -o " + geo.string() + " --crs EPSG:4326 --overwrite -q")
            .exit_code,
        0);
    ASSERT_EQ(run("points " + det.string() + " -o " + utm.string() + " --overwrite -q").exit_code,
              0);
    // Header bounds of both, the UTM ones taken to lon/lat: within 1e-6 deg (0.1 m; the
    // footprint is 1.6 m across, so bounds of the rotated box differ by millimetres).
    python(
        "import struct\nfrom osgeo import osr\n"
        "def bounds(p):\n    h = open(p, 'rb').read(227)\n    return struct.unpack('<6d', "
        "h[179:227])\n"
        "g = bounds('" +
        geo.string() + "'); u = bounds('" + utm.string() +
        "')\n"
        "a = osr.SpatialReference(); a.ImportFromEPSG(32618); b = osr.SpatialReference(); "
        "b.ImportFromEPSG(4326)\n"
        "b.SetAxisMappingStrategy(osr.OAMS_TRADITIONAL_GIS_ORDER)\nt = "
        "osr.CoordinateTransformation(a, b)\n"
        "lo = t.TransformPoint(u[1], u[3]); hi = t.TransformPoint(u[0], u[2])\n"
        "err = max(abs(lo[0] - g[1]), abs(lo[1] - g[3]), abs(hi[0] - g[0]), abs(hi[1] - g[2]))\n"
        "assert -78 < g[1] < -77 and err < 1e-6, (g, lo, hi, err)\n");
}

// ---- rasters ----

TEST(BadInputs, TextFileNamedAsADemFailsValidate) {
    const fs::path fake = write("fake_dem.tif", "this is not a raster\n");
    const fs::path scene = write("fake_dem_scene.json", R"({
  "scene": {"origin": {"lat_deg": 43.0, "lon_deg": -81.0, "h_m": 300.0},
            "geometry": [{"type": "dem", "path": ")" + fake.string() +
                                                            R"(", "material": "grass"}],
            "materials": {"grass": {"reflectance": 0.45}}},
  "instrument": {"source": {"pulse_energy_uj": 4, "pulse_fwhm_ns": 1.5, "divergence_mrad": 0.5, "prf_hz": 100},
                 "receiver": {"aperture_diameter_m": 0.08, "focal_plane": {"rows": 1, "cols": 1, "ifov_urad": 150}},
                 "gate": {"mode": "range_tracking", "window_ns": 100, "delta_ns": 0.5}},
  "platform": {"static": {"position_enu_m": [0, 0, 300]}},
  "tasks": [{"start_s": 0, "pulses": 1}]
})");
    expect_error(run("validate " + scene.string()), 2, {fake.string(), "cannot open as a raster"});
}

// A truth raster that cannot be read fails at once, not after the stages before the one that
// reads it (a run's compare.truth, replicate's --truth-dtm): no cube is simulated.
TEST(BadInputs, UnreadableTruthFailsBeforeAnyStage) {
    const fs::path fake = write("fake_truth.tif", "this is not a raster\n");
    const fs::path out = temp_dir() / "truth_run";
    fs::remove_all(out);
    expect_error(run("run " + kSource + "/examples/study/pipeline.json -o " + out.string() +
                     " -q --set compare.truth=" + fake.string()),
                 2, {fake.string(), "cannot open as a raster"});
    EXPECT_FALSE(fs::exists(out / "cube.h5")) << "the run simulated before reading its truth";
    const fs::path rep = temp_dir() / "truth_replicate";
    fs::remove_all(rep);
    expect_error(run("replicate " + kSource + "/tests/data/real/autzen_trim.las -o " +
                     rep.string() + " -q --truth-dtm " + fake.string()),
                 2, {fake.string(), "cannot open as a raster"});
    EXPECT_FALSE(fs::exists(rep / "replicate_report.json"));
    EXPECT_FALSE(fs::exists(rep / "pilot") || fs::exists(rep / "sim"))
        << "replicate simulated before reading its truth";
    // A readable truth without a CRS cannot be aligned with the run's DEM: refused up front too.
    const fs::path no_crs = temp_dir() / "no_crs_truth.tif";
    python("from osgeo import gdal\nd = gdal.Open('" + kSource +
           "/examples/study/flat_dem.tif')\no = gdal.GetDriverByName('GTiff').CreateCopy('" +
           no_crs.string() + "', d)\no.SetProjection('')\no = None\n");
    const fs::path out2 = temp_dir() / "truth_run_no_crs";
    fs::remove_all(out2);
    expect_error(run("run " + kSource + "/examples/study/pipeline.json -o " + out2.string() +
                     " -q --set compare.truth=" + no_crs.string()),
                 1, {"compare.truth", no_crs.string(), "has no CRS"});
    EXPECT_FALSE(fs::exists(out2 / "cube.h5")) << "the run simulated before checking its truth";
}

TEST(BadInputs, CompareWithoutOverlapIsAnError) {
    // Two 10 m rasters 100 km apart.
    const fs::path a = temp_dir() / "dem_a.tif", b = temp_dir() / "dem_b.tif";
    python(
        "from osgeo import gdal, osr\nimport numpy as np\nsrs = osr.SpatialReference(); "
        "srs.ImportFromEPSG(32617)\n"
        "for path, x0 in (('" +
        a.string() + "', 500000.0), ('" + b.string() +
        "', 600000.0)):\n"
        "    ds = gdal.GetDriverByName('GTiff').Create(path, 20, 20, 1, gdal.GDT_Float32)\n"
        "    ds.SetGeoTransform((x0, 10, 0, 4760000, 0, -10)); "
        "ds.SetProjection(srs.ExportToWkt())\n"
        "    ds.GetRasterBand(1).WriteArray(np.full((20, 20), 300, np.float32)); ds = None\n");
    const fs::path out = temp_dir() / "no_overlap_report";
    expect_error(
        run("compare " + a.string() + " --truth " + b.string() + " -o " + out.string() + " -q"), 2,
        {a.string(), "no cell has a value in both"});
    EXPECT_FALSE(fs::exists(out / "report.json"));
}

// ---- faults ----

// Two writers of one output: while another process holds OUTPUT.lock (here the test itself),
// simulate is refused at once; once it is released, simulate runs and leaves no lock file.
TEST(BadInputs, SecondWriterOfAnOutputIsRefused) {
    const fs::path out = temp_dir() / "contended.h5";
    const std::string lock_path = out.string() + ".lock";
    const std::string sim =
        "simulate " + kExample + " --photons 2000 --set tasks[0].pulses=2 -q -o " + out.string();
    {
        const int fd = ::open(lock_path.c_str(), O_RDWR | O_CREAT, 0644);
        ASSERT_GE(fd, 0);
        ASSERT_EQ(::flock(fd, LOCK_EX | LOCK_NB), 0);
        expect_error(run(sim), 2, {out.string(), "another photongate process is writing it"});
        EXPECT_FALSE(fs::exists(out));
        ::flock(fd, LOCK_UN);
        ::close(fd);
    }
    ASSERT_EQ(run(sim).exit_code, 0);
    EXPECT_EQ(run("info " + out.string()).exit_code, 0);
    EXPECT_FALSE(fs::exists(lock_path));
}

// A full disk in the middle of a write: a clear error, exit 2, no file at the output path and no
// crash at exit (HDF5 used to segfault closing the failed file). Each command is run twice where
// it keeps a resume journal: with it (the journal's write fails first) and with --no-journal
// (the HDF5 writer's fails). Needs a 1 MiB tmpfs, so root and mount permission: skipped
// without (CI runs as root).
TEST(BadInputs, FullDiskIsAnErrorWithNoOutputAndNoCrash) {
    const fs::path small = temp_dir() / "small_disk";
    fs::create_directories(small);
    if (std::system(
            ("mount -t tmpfs -o size=1M tmpfs " + small.string() + " 2>/dev/null").c_str()) != 0)
        GTEST_SKIP() << "cannot mount a tmpfs here (not root, or no permission)";
    struct Unmount {
        fs::path dir;
        ~Unmount() { (void)std::system(("umount " + dir.string()).c_str()); }
    } unmount{small};
    // Nothing but the filler and, where the run had finished pulses, its resume journal (a
    // resume point the log names; it holds whole frames only, checked when it is continued).
    auto no_leftovers = [&](const char* case_name, const CliResult& r) {
        for (const auto& e : fs::directory_iterator(small)) {
            const std::string name = e.path().filename().string();
            if (name == "fill") continue;
            if (name.ends_with(".resume") &&
                r.err.find("--resume continues") != std::string::npos) {
                fs::remove(e.path());
                continue;
            }
            ADD_FAILURE() << case_name << " left " << name << ": " << r.err;
        }
    };
    // simulate: 40 pulses of 20 000 photons are ~10 MB of cube, ten times the disk.
    const std::string c = (small / "c.h5").string();
    const std::string simulate =
        "simulate " + kExample + " --photons 20000 --set tasks[0].pulses=40 -q -o " + c;
    // With its journal: the journal or the cube, whichever write meets the full disk first (the
    // cube's chunks are compressed on worker threads, so that depends on timing); the pulses the
    // journal holds stay as a resume point (free space and --resume continues), nothing else.
    const CliResult sim_journal = run(simulate);
    expect_error(sim_journal, 2, {c, "No space left on device"});
    no_leftovers("simulate", sim_journal);
    const CliResult sim_h5 = run(simulate + " --no-journal");
    expect_error(sim_h5, 2, {c, "No space left on device"});
    EXPECT_EQ(sim_h5.err.find(".resume"), std::string::npos) << sim_h5.err;
    no_leftovers("simulate --no-journal", sim_h5);

    // Fill the disk but 8 KiB: a file's first blocks fit, its data does not.
    (void)std::system(
        ("dd if=/dev/zero of=" + (small / "fill").string() + " bs=4k 2>/dev/null").c_str());
    fs::resize_file(small / "fill", fs::file_size(small / "fill") - 8192);

    // detect, through the HDF5 writer (no journal) and through the journal.
    const std::string d = (small / "d.h5").string();
    const std::string detect =
        "detect " + good_cube().string() + " --detector " + kGeiger + " -o " + d + " -q";
    const CliResult det_h5 = run(detect + " --no-journal");
    expect_error(det_h5, 2, {d, "No space left on device"});
    no_leftovers("detect --no-journal", det_h5);
    const CliResult det_journal = run(detect);
    expect_error(det_journal, 2, {d, "No space left on device"});
    no_leftovers("detect", det_journal);

    // dem: a GeoTIFF larger than the space left.
    const fs::path las = temp_dir() / "for_dem.las";
    ASSERT_EQ(run("detect " + good_cube().string() + " --detector " + kGeiger + " -o " +
                  (temp_dir() / "for_dem.h5").string() + " --overwrite -q")
                  .exit_code,
              0);
    ASSERT_EQ(run("points " + (temp_dir() / "for_dem.h5").string() + " -o " + las.string() +
                  " --overwrite -q")
                  .exit_code,
              0);
    const std::string x = (small / "x.tif").string();
    const CliResult dem =
        run("dem " + las.string() + " -o " + x + " --resolution-m 0.002 --all-points -q");
    expect_error(dem, 2, {x});
    no_leftovers("dem", dem);

    // run: the whole pipeline into the full disk fails in its first stage, cleanly: no cube, and
    // the manifest (written before any stage) still says the run is not complete.
    const fs::path pipeline =
        write("full_disk_pipeline.json",
              R"({"scene": ")" + kExample + R"(", "detector": ")" + kGeiger + R"("})");
    const fs::path out = small / "run";
    const CliResult r = run("run " + pipeline.string() + " -o " + out.string() + " -q");
    expect_error(r, 2, {out.string(), "No space left on device"});
    EXPECT_FALSE(fs::exists(out / "cube.h5"));
    EXPECT_FALSE(fs::exists(out / "cube.h5.partial"));
    if (fs::exists(out / "manifest.json")) {
        std::ifstream m(out / "manifest.json");
        const nlohmann::json j = nlohmann::json::parse(m);
        EXPECT_EQ(j.value("complete", true), false);
    }
}

}  // namespace
