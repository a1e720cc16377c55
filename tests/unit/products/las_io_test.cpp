#include "products/las_io.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <glm/common.hpp>
#include <iterator>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "products/raster_io.h"
#include "sim/core/error.h"
#include "sim/core/units.h"
#include "tests/support/test_support.h"

namespace photongate::products {
namespace {

namespace fs = std::filesystem;

using test::TempDir;

std::vector<uint8_t> read_bytes(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    return std::vector<uint8_t>(std::istreambuf_iterator<char>(in), {});
}
void write_bytes(const fs::path& p, const std::vector<uint8_t>& b) {
    std::ofstream out(p, std::ios::binary);
    out.write(reinterpret_cast<const char*>(b.data()), std::streamsize(b.size()));
}
template <class T>
void poke(std::vector<uint8_t>& b, size_t at, T v) {
    std::memcpy(b.data() + at, &v, sizeof v);
}
template <class T>
T peek(const std::vector<uint8_t>& b, size_t at) {
    T v;
    std::memcpy(&v, b.data() + at, sizeof v);
    return v;
}

// Expects `fn` to throw an InputError whose message names the file and contains every part.
void expect_input_error(const std::function<void()>& fn, const fs::path& file,
                        std::vector<std::string> parts) {
    try {
        fn();
        ADD_FAILURE() << "no InputError for " << file;
    } catch (const InputError& e) {
        parts.push_back(file.string());
        test::expect_names_all(e.what(), parts);
    }
}

// Deterministic synthetic points exercising every field a format can hold.
std::vector<LasPoint> make_points(int format, size_t n) {
    std::mt19937_64 rng(42 + format);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    const bool legacy = format <= 5;
    const int max_return = legacy ? 5 : 15;
    std::vector<LasPoint> pts(n);
    for (size_t i = 0; i < n; ++i) {
        LasPoint& p = pts[i];
        p.x = 494000.0 + 1000.0 * u(rng);
        p.y = 4877000.0 + 1000.0 * u(rng);
        p.z = -20.0 + 300.0 * u(rng);
        p.intensity = uint16_t(rng() % 65536);
        p.number_of_returns = uint8_t(1 + rng() % max_return);
        p.return_number = uint8_t(1 + rng() % p.number_of_returns);
        p.classification = uint8_t(legacy ? rng() % 32 : rng() % 256);
        p.user_data = uint8_t(rng() % 256);
        p.point_source_id = uint16_t(rng() % 65536);
        p.scan_direction = rng() % 2;
        p.edge_of_flight_line = rng() % 2;
        p.synthetic = rng() % 2;
        p.key_point = rng() % 2;
        p.withheld = rng() % 2;
        p.scan_angle_rad = (-30.0 + 60.0 * u(rng)) * kDegToRad;
        if (las_format_has_gps_time(format)) p.gps_time_s = 1.4e8 + 1000.0 * u(rng);
        if (!legacy) {
            p.overlap = rng() % 2;
            p.scanner_channel = uint8_t(rng() % 4);
        }
        if (las_format_has_rgb(format)) {
            p.red = uint16_t(rng() % 65536);
            p.green = uint16_t(rng() % 65536);
            p.blue = uint16_t(rng() % 65536);
        }
        if (las_format_has_nir(format)) p.nir = uint16_t(rng() % 65536);
    }
    if (!legacy) pts[0].return_number = pts[0].number_of_returns = 15;
    return pts;
}

std::vector<ExtraBytesField> test_extra_fields() {
    ExtraBytesField label;
    label.name = "truth_label";
    label.description = "photongate detection label";
    label.type = ExtraBytesType::kUint8;
    ExtraBytesField residual;
    residual.name = "range_residual";
    residual.description = "range error, m";
    residual.type = ExtraBytesType::kInt16;
    residual.scale = 0.001;
    residual.offset = 0.0;
    return {label, residual};
}

double quantised(double v, double scale, double offset) {
    return std::round((v - offset) / scale) * scale + offset;
}

// Writes `pts` with truth labels and residuals, reads them back and checks every field.
void round_trip(uint8_t version_minor, uint8_t format, const TempDir& dir) {
    SCOPED_TRACE("LAS 1." + std::to_string(version_minor) + " format " + std::to_string(format));
    const fs::path path = dir / ("rt_" + std::to_string(format) + ".las");
    LasWriteOptions o;
    o.version_minor = version_minor;
    o.point_format = format;
    o.scale = {0.001, 0.001, 0.0001};
    o.offset = {494000.0, 4877000.0, 0.0};
    o.crs = "EPSG:26910";
    o.gps_time_type = GpsTimeType::kAdjustedStandard;
    o.extra_fields = test_extra_fields();
    const std::vector<LasPoint> pts = make_points(format, 500);
    {
        LasWriter w(path, o);
        ASSERT_EQ(w.header().extra_bytes_size, 3);
        std::vector<uint8_t> extra(3);
        for (size_t i = 0; i < pts.size(); ++i) {
            ASSERT_TRUE(set_extra_bytes_value(w.header().extra_fields[0], double(i % 6), extra));
            ASSERT_TRUE(set_extra_bytes_value(w.header().extra_fields[1],
                                              0.001 * double(int(i) - 250), extra));
            w.write(pts[i], extra);
        }
        w.finish();
    }
    LasReader r(path);
    const LasHeader& h = r.header();
    EXPECT_EQ(h.version_minor, version_minor);
    EXPECT_EQ(h.point_format, format);
    EXPECT_EQ(h.point_record_length, las_point_format_size(format) + 3);
    EXPECT_EQ(h.point_count, pts.size());
    EXPECT_EQ(h.gps_time_type(), GpsTimeType::kAdjustedStandard);
    EXPECT_EQ(h.crs.epsg, 26910);
    EXPECT_EQ(h.crs.horizontal_unit, CrsUnit::kMetre);
    EXPECT_EQ(h.crs.vertical_unit, CrsUnit::kMetre);
    EXPECT_NE(h.crs.wkt.find("UTM zone 10N"), std::string::npos);
    ASSERT_EQ(h.extra_fields.size(), 2u);
    EXPECT_EQ(h.extra_fields[0].name, "truth_label");
    EXPECT_EQ(h.extra_fields[1].name, "range_residual");
    EXPECT_EQ(h.extra_fields[1].byte_offset, 1);
    EXPECT_EQ(h.extra_fields[1].scale, 0.001);

    std::vector<uint8_t> extra;
    const std::vector<LasPoint> got = r.read_all(&extra);
    ASSERT_EQ(got.size(), pts.size());
    for (size_t i = 0; i < pts.size(); ++i) {
        SCOPED_TRACE("point " + std::to_string(i));
        const LasPoint &a = pts[i], &b = got[i];
        EXPECT_EQ(b.x, quantised(a.x, o.scale.x, o.offset.x));
        EXPECT_EQ(b.y, quantised(a.y, o.scale.y, o.offset.y));
        EXPECT_EQ(b.z, quantised(a.z, o.scale.z, o.offset.z));
        EXPECT_EQ(b.gps_time_s, a.gps_time_s);
        EXPECT_EQ(b.intensity, a.intensity);
        EXPECT_EQ(b.return_number, a.return_number);
        EXPECT_EQ(b.number_of_returns, a.number_of_returns);
        EXPECT_EQ(b.classification, a.classification);
        EXPECT_EQ(b.user_data, a.user_data);
        EXPECT_EQ(b.point_source_id, a.point_source_id);
        EXPECT_EQ(b.scan_direction, a.scan_direction);
        EXPECT_EQ(b.edge_of_flight_line, a.edge_of_flight_line);
        EXPECT_EQ(b.synthetic, a.synthetic);
        EXPECT_EQ(b.key_point, a.key_point);
        EXPECT_EQ(b.withheld, a.withheld);
        EXPECT_EQ(b.overlap, a.overlap);
        EXPECT_EQ(b.scanner_channel, a.scanner_channel);
        EXPECT_EQ(b.red, a.red);
        EXPECT_EQ(b.green, a.green);
        EXPECT_EQ(b.blue, a.blue);
        EXPECT_EQ(b.nir, a.nir);
        const double step_deg = format <= 5 ? 1.0 : 0.006;
        EXPECT_LE(std::abs(b.scan_angle_rad - a.scan_angle_rad),
                  0.5 * step_deg * kDegToRad + 1e-12);
        const double steps = b.scan_angle_rad / kDegToRad / step_deg;
        EXPECT_NEAR(steps, std::round(steps), 1e-9);
        const std::span<const uint8_t> e(extra.data() + 3 * i, 3);
        EXPECT_EQ(extra_bytes_value(h.extra_fields[0], e), double(i % 6));
        EXPECT_NEAR(extra_bytes_value(h.extra_fields[1], e), 0.001 * (double(i) - 250.0), 1e-12);
    }
}

TEST(LasFormatLimits, FollowTheFieldWidthsOfEachFormat) {
    for (int f = 0; f <= 5; ++f) {
        const LasFormatLimits l = las_format_limits(f);
        EXPECT_EQ(l.max_return_number, 7) << f;    // 3-bit return fields
        EXPECT_EQ(l.max_classification, 31) << f;  // 5-bit class
        EXPECT_EQ(l.max_scan_angle_deg, 90) << f;  // int8 whole degrees, ±90 by the standard
    }
    for (int f = 6; f <= kLasMaxPointFormat; ++f) {
        const LasFormatLimits l = las_format_limits(f);
        EXPECT_EQ(l.max_return_number, 15) << f;
        EXPECT_EQ(l.max_classification, 255) << f;
        EXPECT_EQ(l.max_scan_angle_deg, 180) << f;  // int16 steps of 0.006 deg, ±30000
    }
}

TEST(LasWriter, Las14Formats678RoundTripExactlyAtTheScale) {
    TempDir dir;
    for (uint8_t format : {6, 7, 8}) round_trip(4, format, dir);
}

TEST(LasWriter, Las12Formats0To3RoundTripExactlyAtTheScale) {
    TempDir dir;
    for (uint8_t format : {0, 1, 2, 3}) round_trip(2, format, dir);
}

TEST(LasWriter, HeaderCountsReturnsAndBoundsMatchThePoints) {
    TempDir dir;
    const fs::path path = dir / "counts.las";
    LasWriteOptions o;
    o.point_format = 7;
    o.offset = {494000.0, 4877000.0, 0.0};
    const std::vector<LasPoint> pts = make_points(7, 300);
    {
        LasWriter w(path, o);
        for (const auto& p : pts) w.write(p);
        w.finish();
    }
    LasReader r(path);
    const LasHeader& h = r.header();
    EXPECT_EQ(h.header_size, 375);
    EXPECT_EQ(h.global_encoding & 16u, 16u);  // WKT bit
    // Point formats 6-10 keep the legacy counts at zero (LAS 1.4 R15); the 64-bit count holds them.
    EXPECT_EQ(h.legacy_point_count, 0u);
    EXPECT_EQ(h.point_count, 300u);
    std::array<uint64_t, 15> by_return{};
    glm::dvec3 lo(1e300), hi(-1e300);
    for (const LasPoint& p : r.read_all()) {
        ++by_return[p.return_number - 1];
        lo = glm::min(lo, glm::dvec3(p.x, p.y, p.z));
        hi = glm::max(hi, glm::dvec3(p.x, p.y, p.z));
    }
    EXPECT_EQ(h.points_by_return, by_return);
    for (int a = 0; a < 3; ++a) {
        EXPECT_EQ(h.min[a], lo[a]);
        EXPECT_EQ(h.max[a], hi[a]);
    }
    EXPECT_TRUE(h.crs.empty());
}

TEST(LasWriter, Las12GetsGeoTiffKeysThatNameTheProjectedEpsgCode) {
    TempDir dir;
    const fs::path path = dir / "keys.las";
    LasWriteOptions o;
    o.version_minor = 2;
    o.point_format = 3;
    o.crs = "EPSG:2994";  // NAD83(HARN) / Oregon Lambert (ft), as in autzen_trim.las
    LasWriter w(path, o);
    w.finish();
    LasReader r(path);
    const LasVlr* keys = r.header().find_vlr("LASF_Projection", 34735);
    ASSERT_NE(keys, nullptr);
    std::vector<uint16_t> dir_keys(keys->data.size() / 2);
    std::memcpy(dir_keys.data(), keys->data.data(), keys->data.size());
    const CrsInfo from_keys = crs_from_geotiff_keys(dir_keys, {}, "", path.string());
    EXPECT_EQ(from_keys.epsg, 2994);
    EXPECT_EQ(from_keys.horizontal_unit, CrsUnit::kFoot);
    EXPECT_EQ(r.header().crs.epsg, 2994);
    EXPECT_EQ(r.header().crs.horizontal_unit, CrsUnit::kFoot);
    EXPECT_TRUE(r.header().crs.vertical_unit_assumed);
    EXPECT_EQ(r.header().crs.vertical_unit, CrsUnit::kFoot);
}

TEST(LasWriter, CompoundCrsGivesTheVerticalUnit) {
    TempDir dir;
    const fs::path path = dir / "compound.las";
    LasWriteOptions o;
    o.crs = "EPSG:2994+6360";  // Oregon Lambert (ft) + NAVD88 height (ftUS)
    LasWriter w(path, o);
    w.finish();
    LasReader r(path);
    EXPECT_EQ(r.header().crs.horizontal_epsg, 2994);
    EXPECT_EQ(r.header().crs.vertical_epsg, 6360);
    EXPECT_EQ(r.header().crs.horizontal_unit, CrsUnit::kFoot);
    EXPECT_EQ(r.header().crs.vertical_unit, CrsUnit::kUsSurveyFoot);
    EXPECT_FALSE(r.header().crs.vertical_unit_assumed);
}

TEST(LasWriter, SamePointsGiveIdenticalBytes) {
    TempDir dir;
    LasWriteOptions o;
    o.crs = "EPSG:26919";
    o.offset = {494000.0, 4877000.0, 0.0};
    o.extra_fields = test_extra_fields();
    const std::vector<LasPoint> pts = make_points(6, 200);
    for (const char* name : {"a.las", "b.las"}) {
        LasWriter w(dir / name, o);
        for (const auto& p : pts) w.write(p);
        w.finish();
    }
    EXPECT_EQ(read_bytes(dir / "a.las"), read_bytes(dir / "b.las"));
}

TEST(LasWriter, UnfinishedWriterLeavesNoFile) {
    TempDir dir;
    const fs::path path = dir / "unfinished.las";
    {
        LasWriter w(path, LasWriteOptions{});
        w.write(LasPoint{});
        EXPECT_TRUE(fs::exists(path.string() + ".partial"));
    }
    EXPECT_FALSE(fs::exists(path));
    EXPECT_FALSE(fs::exists(path.string() + ".partial"));
}

TEST(LasWriter, ValuesThatDoNotFitTheFormatAreInputErrors) {
    TempDir dir;
    const fs::path path = dir / "range.las";
    LasWriteOptions o;
    o.scale = glm::dvec3(0.001);
    LasWriter w(path, o);
    LasPoint p;
    p.y = 5.0e6;  // 5e9 steps of 1 mm: outside int32 without an offset
    expect_input_error([&] { w.write(p); }, path, {"point 0", "y = 5000000", "int32"});
    p.y = 0.0;
    p.return_number = 16;
    expect_input_error([&] { w.write(p); }, path, {"point 0", "return_number = 16"});

    LasWriteOptions o12;
    o12.version_minor = 2;
    o12.point_format = 1;
    LasWriter w12(dir / "legacy.las", o12);
    LasPoint q;
    q.return_number = 8;
    expect_input_error([&] { w12.write(q); }, dir / "legacy.las", {"return_number = 8", "0-7"});
    q.return_number = 1;
    q.classification = 40;
    expect_input_error([&] { w12.write(q); }, dir / "legacy.las", {"classification = 40"});
    w12.write(LasPoint{});
    w12.finish();
    EXPECT_EQ(LasReader(dir / "legacy.las").header().point_count, 1u);

    LasWriteOptions bad;
    bad.point_format = 3;  // LAS 1.4 output is 6-8
    expect_input_error([&] { LasWriter(dir / "bad.las", bad); }, dir / "bad.las",
                       {"point_format = 3"});
    LasWriteOptions bad_crs;
    bad_crs.crs = "not a crs";
    expect_input_error([&] { LasWriter(dir / "bad.las", bad_crs); }, dir / "bad.las", {"crs"});
}

TEST(LasReader, StreamingReadMatchesReadAll) {
    TempDir dir;
    const fs::path path = dir / "stream.las";
    LasWriteOptions o;
    o.point_format = 8;
    o.offset = {494000.0, 4877000.0, 0.0};
    {
        LasWriter w(path, o);
        for (const auto& p : make_points(8, 100)) w.write(p);
        w.finish();
    }
    const std::vector<LasPoint> all = LasReader(path).read_all();
    LasReader r(path);
    LasPoint p;
    size_t n = 0;
    while (r.read(p)) {
        ASSERT_LT(n, all.size());
        EXPECT_EQ(p.x, all[n].x);
        EXPECT_EQ(p.gps_time_s, all[n].gps_time_s);
        EXPECT_EQ(p.nir, all[n].nir);
        ++n;
    }
    EXPECT_EQ(n, all.size());
    EXPECT_FALSE(r.read(p));
}

// --- real files (shared/data/real/README.md) ---

struct Histograms {
    std::map<int, uint64_t> cls, ret, nret;
};
Histograms histograms(const std::vector<LasPoint>& pts) {
    Histograms h;
    for (const auto& p : pts)
        ++h.cls[p.classification], ++h.ret[p.return_number], ++h.nret[p.number_of_returns];
    return h;
}

void expect_bounds(const LasHeader& h, glm::dvec3 lo, glm::dvec3 hi, double tol) {
    for (int a = 0; a < 3; ++a) {
        EXPECT_NEAR(h.min[a], lo[a], tol) << "axis " << a;
        EXPECT_NEAR(h.max[a], hi[a], tol) << "axis " << a;
    }
}

TEST(LasReader, AutzenLas12AndLas14HoldTheSamePoints) {
    PG_REQUIRE_REAL_DATA("autzen_trim.las", "autzen_trim_7.las");
    LasReader a(test::real_data("autzen_trim.las")), b(test::real_data("autzen_trim_7.las"));
    EXPECT_EQ(a.header().point_format, 3);
    EXPECT_EQ(b.header().point_format, 7);
    const std::vector<LasPoint> pa = a.read_all(), pb = b.read_all();
    ASSERT_EQ(pa.size(), 110000u);
    ASSERT_EQ(pb.size(), 110000u);
    size_t mismatches = 0;
    for (size_t i = 0; i < pa.size(); ++i) {
        const LasPoint &p = pa[i], &q = pb[i];
        const bool same = p.x == q.x && p.y == q.y && p.z == q.z && p.intensity == q.intensity &&
                          p.return_number == q.return_number &&
                          p.number_of_returns == q.number_of_returns &&
                          p.classification == q.classification && p.gps_time_s == q.gps_time_s;
        if (!same && ++mismatches <= 3) ADD_FAILURE() << "point " << i << " differs";
    }
    EXPECT_EQ(mismatches, 0u);
}

TEST(LasReader, AutzenIsOregonLambertInFeetWithReadmeCounts) {
    PG_REQUIRE_REAL_DATA("autzen_trim.las", "autzen_trim_7.las");
    for (const char* name : {"autzen_trim.las", "autzen_trim_7.las"}) {
        SCOPED_TRACE(name);
        LasReader r(test::real_data(name));
        const LasHeader& h = r.header();
        EXPECT_EQ(h.point_count, 110000u);
        EXPECT_EQ(h.scale, glm::dvec3(0.01));
        expect_bounds(h, {636001.76, 848935.20, 406.26}, {637179.22, 849497.90, 520.51}, 0.005);
        EXPECT_NE(h.crs.wkt.find("Lambert_Conformal_Conic_2SP"), std::string::npos);
        // The 1.2 file also has GeoTIFF keys, which name EPSG:2994; the 1.4 file has only the
        // ESRI-style WKT, which OSR cannot match to a code.
        if (std::string(name) == "autzen_trim.las") {
            EXPECT_EQ(h.crs_source,
                      "LASF_Projection 2112 WKT VLR (EPSG code from the GeoTIFF keys)");
            EXPECT_EQ(h.crs.epsg, 2994);
        } else {
            EXPECT_EQ(h.crs_source, "LASF_Projection 2112 WKT VLR");
            EXPECT_TRUE(!h.crs.epsg || *h.crs.epsg == 2994);
        }
        EXPECT_TRUE(h.crs.projected);
        EXPECT_EQ(h.crs.horizontal_unit, CrsUnit::kFoot);
        EXPECT_STREQ(crs_unit_name(h.crs.horizontal_unit), "foot");
        EXPECT_EQ(h.crs.horizontal_unit_m, 0.3048);
        EXPECT_EQ(h.crs.vertical_unit, CrsUnit::kFoot);  // no vertical key: Z in feet
        EXPECT_TRUE(h.crs.vertical_unit_assumed);
        const Histograms hist = histograms(r.read_all());
        EXPECT_EQ(hist.cls, (std::map<int, uint64_t>{{1, 83893}, {2, 26107}}));
        EXPECT_EQ(hist.ret, (std::map<int, uint64_t>{{1, 99257}, {2, 9021}, {3, 1623}, {4, 99}}));
        EXPECT_EQ(hist.nret,
                  (std::map<int, uint64_t>{{1, 90221}, {2, 14786}, {3, 4591}, {4, 402}}));
    }
    LasReader r7(test::real_data("autzen_trim_7.las"));
    EXPECT_EQ(r7.header().header_size, 375);
    EXPECT_EQ(r7.header().global_encoding, 16);
    EXPECT_EQ(r7.header().legacy_point_count, 110000u);
    EXPECT_EQ(r7.header().number_of_evlrs, 0u);
}

TEST(LasReader, AutzenGeoTiffKeysGiveTheSameCrsAsEpsg2994) {
    PG_REQUIRE_REAL_DATA("autzen_trim.las", "point10.las");
    const fs::path path = test::real_data("autzen_trim.las");
    LasReader r(path);
    const LasHeader& h = r.header();
    const LasVlr* keys = h.find_vlr("LASF_Projection", 34735);
    const LasVlr* doubles = h.find_vlr("LASF_Projection", 34736);
    const LasVlr* ascii = h.find_vlr("LASF_Projection", 34737);
    ASSERT_TRUE(keys && doubles && ascii);
    std::vector<uint16_t> k(keys->data.size() / 2);
    std::memcpy(k.data(), keys->data.data(), k.size() * 2);
    std::vector<double> d(doubles->data.size() / 8);
    std::memcpy(d.data(), doubles->data.data(), d.size() * 8);
    const std::string a(ascii->data.begin(), ascii->data.end());
    const CrsInfo crs = crs_from_geotiff_keys(k, d, a, path.string());
    EXPECT_EQ(crs.epsg, 2994);  // user-defined LCC, identified as equivalent to EPSG:2994
    EXPECT_EQ(crs.horizontal_unit, CrsUnit::kFoot);
    EXPECT_EQ(crs.vertical_unit, CrsUnit::kFoot);
    EXPECT_TRUE(crs.vertical_unit_assumed);
}

TEST(LasReader, Point10IsUtm10nInMetresFromGeoTiffKeys) {
    PG_REQUIRE_REAL_DATA("point10.las", "wontcompress3.las");
    LasReader r(test::real_data("point10.las"));
    const LasHeader& h = r.header();
    EXPECT_EQ(h.version_minor, 2);
    EXPECT_EQ(h.point_format, 0);
    EXPECT_EQ(h.point_record_length, 20);
    EXPECT_EQ(h.point_count, 1065u);
    EXPECT_EQ(h.crs_source, "LASF_Projection GeoTIFF keys");
    EXPECT_EQ(h.crs.epsg, 26910);
    EXPECT_EQ(h.crs.horizontal_unit, CrsUnit::kMetre);
    EXPECT_EQ(h.crs.vertical_unit, CrsUnit::kMetre);
    expect_bounds(h, {493994.87, 4877429.62, 123.93}, {494993.68, 4878817.02, 178.73}, 0.005);
    const Histograms hist = histograms(r.read_all());
    EXPECT_EQ(hist.cls, (std::map<int, uint64_t>{{1, 789}, {2, 276}}));
    EXPECT_EQ(hist.ret, (std::map<int, uint64_t>{{1, 925}, {2, 114}, {3, 21}, {4, 5}}));
    EXPECT_EQ(hist.nret, (std::map<int, uint64_t>{{1, 789}, {2, 195}, {3, 71}, {4, 10}}));
}

TEST(LasReader, Wontcompress3IsUtm19nInMetresWithFineZScale) {
    PG_REQUIRE_REAL_DATA("wontcompress3.las");
    LasReader r(test::real_data("wontcompress3.las"));
    const LasHeader& h = r.header();
    EXPECT_EQ(h.version_minor, 4);
    EXPECT_EQ(h.point_format, 6);
    EXPECT_EQ(h.point_record_length, 30);
    EXPECT_EQ(h.point_count, 1000u);
    EXPECT_EQ(h.global_encoding, 17);
    EXPECT_EQ(h.gps_time_type(), GpsTimeType::kAdjustedStandard);
    EXPECT_EQ(h.system_identifier, "NIIRS10");
    EXPECT_EQ(h.scale, glm::dvec3(0.001, 0.001, 0.00001));
    EXPECT_EQ(h.offset, glm::dvec3(767126.0, 2026581.0, 102.15));
    EXPECT_EQ(h.crs.epsg, 26919);
    EXPECT_EQ(h.crs.horizontal_unit, CrsUnit::kMetre);
    EXPECT_EQ(h.crs.vertical_unit, CrsUnit::kMetre);
    expect_bounds(h, {768321.06, 2028734.53, 104.98}, {768376.94, 2028768.08, 113.03}, 0.006);
    const std::vector<LasPoint> pts = r.read_all();
    const Histograms hist = histograms(pts);
    EXPECT_EQ(hist.cls, (std::map<int, uint64_t>{{1, 914}, {2, 86}}));
    EXPECT_EQ(hist.ret, (std::map<int, uint64_t>{{1, 925}, {2, 74}, {3, 1}}));
    EXPECT_EQ(hist.nret, (std::map<int, uint64_t>{{1, 860}, {2, 138}, {3, 2}}));
    const auto [tmin, tmax] = std::minmax_element(
        pts.begin(), pts.end(),
        [](const LasPoint& a, const LasPoint& b) { return a.gps_time_s < b.gps_time_s; });
    EXPECT_NEAR(tmin->gps_time_s, 142436000.2, 0.05);
    EXPECT_NEAR(tmax->gps_time_s, 142436001.1, 0.05);
    for (const LasPoint& p : pts) {
        ASSERT_GE(p.z, h.min.z);
        ASSERT_LE(p.z, h.max.z);
    }
}

TEST(LasReader, TopographyHasNoCrsAndItsWriterQuirks) {
    PG_REQUIRE_REAL_DATA("Topography_lidR2016.las");
    LasReader r(test::real_data("Topography_lidR2016.las"));
    const LasHeader& h = r.header();
    EXPECT_EQ(h.point_format, 1);
    EXPECT_EQ(h.point_count, 133764u);
    EXPECT_TRUE(h.crs.wkt.empty());
    EXPECT_FALSE(h.crs.epsg.has_value());
    EXPECT_EQ(h.crs.horizontal_unit, CrsUnit::kUnknown);
    EXPECT_EQ(h.crs_source, "");
    expect_bounds(h, {684715.57, 5017848.31, 412.55}, {685296.50, 5018303.17, 510.53}, 0.005);
    const std::vector<LasPoint> pts = r.read_all();
    const Histograms hist = histograms(pts);
    EXPECT_EQ(hist.cls, (std::map<int, uint64_t>{{1, 128512}, {2, 5252}}));
    EXPECT_EQ(hist.ret, (std::map<int, uint64_t>{{1, 129728}, {2, 1937}, {3, 1708}, {4, 391}}));
    EXPECT_EQ(hist.nret, (std::map<int, uint64_t>{{1, 133764}}));
    uint16_t max_intensity = 0;
    for (const LasPoint& p : pts) {
        max_intensity = std::max(max_intensity, p.intensity);
        ASSERT_EQ(p.gps_time_s, 0.0);
    }
    EXPECT_EQ(max_intensity, 65533);
}

// --- malformed files ---

// A small valid LAS 1.4 file (format 6, WKT, one extra-bytes field) to damage.
struct Sample {
    TempDir dir;
    fs::path good = dir / "good.las";
    std::vector<uint8_t> bytes;
    Sample(uint8_t version_minor = 4) {
        LasWriteOptions o;
        o.version_minor = version_minor;
        o.point_format = version_minor == 4 ? 6 : 1;
        o.offset = {494000.0, 4877000.0, 0.0};
        o.crs = "EPSG:26910";
        o.extra_fields = {test_extra_fields()[0]};
        LasWriter w(good, o);
        for (const auto& p : make_points(o.point_format, 20)) w.write(p);
        w.finish();
        bytes = read_bytes(good);
    }
    // Writes `b` as a new file and expects opening (and reading) it to fail naming `parts`.
    void expect_error(const std::vector<uint8_t>& b, const std::vector<std::string>& parts,
                      const std::string& name = "bad.las") {
        const fs::path bad = dir / name;
        write_bytes(bad, b);
        expect_input_error([&] { LasReader(bad).read_all(); }, bad, parts);
    }
};

constexpr size_t kHeaderSizeAt = 94, kOffsetToPointsAt = 96, kVlrCountAt = 100, kFormatAt = 104,
                 kRecordLengthAt = 105, kLegacyCountAt = 107, kEvlrStartAt = 235,
                 kEvlrCountAt = 243, kCount64At = 247;

TEST(LasReader, SampleFileReadsBack) {
    Sample s;
    LasReader r(s.good);
    EXPECT_EQ(r.read_all().size(), 20u);
    EXPECT_EQ(r.header().crs.epsg, 26910);
}

TEST(LasReader, TruncatedHeaderIsAnInputError) {
    Sample s;
    s.expect_error(std::vector<uint8_t>(s.bytes.begin(), s.bytes.begin() + 100),
                   {"header", "100 bytes", "truncated header"});
    s.expect_error(std::vector<uint8_t>(s.bytes.begin(), s.bytes.begin() + 300),
                   {"375-byte LAS 1.4 header", "truncated header"});
    s.expect_error({}, {"truncated header"});
}

TEST(LasReader, WrongHeaderSizeIsAnInputError) {
    Sample s;
    auto b = s.bytes;
    poke<uint16_t>(b, kHeaderSizeAt, 300);
    s.expect_error(b, {"header_size = 300", "at least 375"});
    b = s.bytes;
    poke<uint32_t>(b, kOffsetToPointsAt, 200);
    s.expect_error(b, {"offset_to_point_data = 200", "inside the header"});
}

TEST(LasReader, NotLasOrUnknownVersionIsAnInputError) {
    Sample s;
    auto b = s.bytes;
    b[0] = 'X';
    s.expect_error(b, {"file_signature"});
    b = s.bytes;
    b[25] = 7;
    s.expect_error(b, {"1.7", "LAS 1.0-1.4"});
    expect_input_error([&] { LasReader(s.dir / "missing.las"); }, s.dir / "missing.las",
                       {"no such file"});
}

TEST(LasReader, TruncatedPointsAreAnInputError) {
    Sample s;
    s.expect_error(
        std::vector<uint8_t>(s.bytes.begin(), s.bytes.end() - 10),
        {"number_of_point_records = 20", "point_data_record_length = 31", "truncated points"});
}

TEST(LasReader, WrongPointCountsAreAnInputError) {
    Sample s;
    auto b = s.bytes;
    poke<uint32_t>(b, kLegacyCountAt, 20);  // as writers that fill it for formats 6-10 do
    poke<uint64_t>(b, kCount64At, 4'000'000'000'000ull);  // 4e12 points would be 124 TB
    s.expect_error(
        b, {"legacy_number_of_point_records = 20", "number_of_point_records = 4000000000000"});
    poke<uint32_t>(b, kLegacyCountAt, 0);
    s.expect_error(b, {"number_of_point_records = 4000000000000", "point_data_record_length"});
    Sample s12(2);
    b = s12.bytes;
    poke<uint32_t>(b, kLegacyCountAt, 21);
    s12.expect_error(b, {"number_of_point_records = 21"});
}

TEST(LasReader, OffsetToPointDataPastTheEndIsAnInputError) {
    Sample s;
    auto b = s.bytes;
    poke<uint32_t>(b, kOffsetToPointsAt, uint32_t(b.size() + 100));
    s.expect_error(b, {"offset_to_point_data = " + std::to_string(b.size() + 100),
                       "beyond the end of the file"});
}

TEST(LasReader, BadRecordLengthOrFormatIsAnInputError) {
    Sample s;
    auto b = s.bytes;
    poke<uint16_t>(b, kRecordLengthAt, 65535);
    s.expect_error(b, {"point_data_record_length = 65535"});
    poke<uint16_t>(b, kRecordLengthAt, 20);
    s.expect_error(b, {"point_data_record_length = 20", "30 bytes point format 6"});
    b = s.bytes;
    b[kFormatAt] = 11;
    s.expect_error(b, {"point_data_format = 11", "unknown"});
    b = s.bytes;
    poke<uint16_t>(b, kRecordLengthAt, 30);  // drops the extra byte the descriptor needs
    poke<uint64_t>(b, kCount64At, 20);
    s.expect_error(b, {"extra bytes", "leaves only 0"});
}

TEST(LasReader, BadVlrLengthsAreAnInputError) {
    Sample s;
    auto b = s.bytes;
    const uint16_t header_size = peek<uint16_t>(b, kHeaderSizeAt);
    poke<uint16_t>(b, header_size + 20, 65000);
    s.expect_error(b, {"VLR 0 (LASF_Projection 2112)", "record_length_after_header = 65000",
                       "offset_to_point_data"});
    b = s.bytes;
    poke<uint32_t>(b, kVlrCountAt, 100'000'000);
    s.expect_error(b, {"number_of_variable_length_records = 100000000"});
    b = s.bytes;
    poke<uint32_t>(b, kEvlrCountAt, 3);
    poke<uint64_t>(b, kEvlrStartAt, 0);
    s.expect_error(b, {"start_of_first_extended_variable_length_record = 0"});
    poke<uint64_t>(b, kEvlrStartAt, b.size());
    s.expect_error(b, {"number_of_extended_variable_length_records = 3"});
}

TEST(LasReader, UnparsableWktIsAnInputError) {
    Sample s;
    auto b = s.bytes;
    const uint16_t header_size = peek<uint16_t>(b, kHeaderSizeAt);
    std::memcpy(&b[header_size + 54], "GARBAGE[", 8);
    s.expect_error(b, {"LASF_Projection 2112 WKT VLR", "cannot parse"});
}

// LAZ goes through laz-perf (tests/unit/products/laz_io_test.cpp); a LAZ mark on plain points
// is an error, and a plain LAS named .laz is read as LAS.
TEST(LasReader, LazMarkWithoutLaszipDataIsAnInputError) {
    Sample s;
    auto b = s.bytes;
    b[kFormatAt] = uint8_t(b[kFormatAt] | 0x80);
    s.expect_error(b, {"LAZ", "not a LASzip-compressed file"});
    write_bytes(s.dir / "points.laz", s.bytes);
    EXPECT_EQ(LasReader(s.dir / "points.laz").read_all().size(), 20u);
}

}  // namespace
}  // namespace photongate::products
