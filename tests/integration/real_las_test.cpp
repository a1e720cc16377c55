// The products commands on the shared real LAS files (read in place, never copied): dem in feet
// and in metres, compare against the shipped DTM, and GDAL's own gdalinfo on what we wrote.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "tests/support/test_support.h"

namespace {

namespace fs = std::filesystem;

fs::path dir() {
    static const fs::path d = [] {
        fs::path p =
            fs::temp_directory_path() / ("photongate_real_las_" + std::to_string(::getpid()));
        fs::create_directories(p);
        return p;
    }();
    return d;
}

std::string run(const std::string& cmd, int expect = 0) {
    const fs::path out = dir() / "stdout.txt";
    const int s = std::system((cmd + " >" + out.string() + " 2>&1").c_str());
    std::ifstream in(out);
    std::stringstream ss;
    ss << in.rdbuf();
    EXPECT_EQ(WEXITSTATUS(s), expect) << cmd << "\n" << ss.str();
    return ss.str();
}

TEST(RealLas, DemInFeetAndInMetresOpensInGdalinfoWithCrsAndNodata) {
    PG_REQUIRE_REAL_DATA("autzen_trim.las", "point10.las", "wontcompress3.las");
    const std::string pg = PHOTONGATE_BINARY;
    for (auto [file, res, unit] : {std::tuple{"autzen_trim.las", "6", "foot"},
                                   {"point10.las", "2", "metre"},
                                   {"wontcompress3.las", "2", "metre"}}) {
        const fs::path tif = dir() / (std::string(file) + ".tif");
        run(pg + " dem " + photongate::test::real_data(file).string() + " --resolution-m " + res +
            " -q --overwrite -o " + tif.string());
        const std::string info = run("gdalinfo " + tif.string());
        EXPECT_NE(info.find("NoData Value=-9999"), std::string::npos) << file << "\n" << info;
        EXPECT_NE(info.find("Coordinate System is"), std::string::npos) << file;
        EXPECT_NE(info.find(std::string("LENGTHUNIT[\"") + unit), std::string::npos)
            << file << ": no " << unit << " unit";
        EXPECT_NE(info.find("Pixel Size = (" + std::string(res)), std::string::npos) << file;
    }
}

TEST(RealLas, TopographyDemComparedWithItsDtm) {
    PG_REQUIRE_REAL_DATA("Topography_lidR2016.las", "Topography_lidR2016_dtm.tif");
    const std::string pg = PHOTONGATE_BINARY;
    const fs::path tif = dir() / "topo.tif", report = dir() / "topo_report";
    run(pg + " dem " + photongate::test::real_data("Topography_lidR2016.las").string() +
        " --resolution-m 1 -q --overwrite -o " + tif.string());
    run(pg + " compare " + tif.string() + " --truth " +
        photongate::test::real_data("Topography_lidR2016_dtm.tif").string() + " --overwrite -o " +
        report.string());
    const auto j = nlohmann::json::parse(std::ifstream(report / "report.json"));
    for (const char* k : {"bias_m", "std_m", "rmse_m", "mae_m", "nmad_m", "p90_abs_m", "p95_abs_m",
                          "coverage", "n_cells", "quality_level"})
        EXPECT_TRUE(j.contains(k)) << k;
    // Same grid (both centred on whole metres), ground over most of it: the TIN covers its hull.
    EXPECT_GT(j["coverage"].get<double>(), 0.9);
    EXPECT_LT(std::abs(j["bias_m"].get<double>()), 0.05);  // measured -0.009 m
    // Between the sparse ground points (0.02 /m²) the TIN and the DTM's interpolation differ;
    // the cell-level agreement where points exist is checked in dem_test.cpp.
    EXPECT_LT(j["nmad_m"].get<double>(), 0.3);  // measured 0.18 m
    const std::string info = run("gdalinfo " + (report / "error_map.tif").string());
    EXPECT_NE(info.find("NoData Value=-9999"), std::string::npos) << info;
    EXPECT_TRUE(fs::exists(report / "error_map.png"));
    EXPECT_TRUE(fs::exists(report / "error_histogram.png"));
}

TEST(RealLas, InfoJsonNamesForEveryFile) {
    PG_REQUIRE_REAL_DATA("autzen_trim.las", "autzen_trim_7.las", "point10.las", "wontcompress3.las",
                         "Topography_lidR2016.las");
    for (const char* f : {"autzen_trim.las", "autzen_trim_7.las", "point10.las",
                          "wontcompress3.las", "Topography_lidR2016.las"}) {
        const auto j = nlohmann::json::parse(run(std::string(PHOTONGATE_BINARY) + " info --json " +
                                                 photongate::test::real_data(f).string()));
        for (const char* k : {"point_count", "las_version", "point_format", "crs_epsg", "crs_wkt",
                              "horizontal_unit", "vertical_unit", "bounds", "class_counts"})
            EXPECT_TRUE(j.contains(k)) << f << " " << k;
    }
}

}  // namespace
