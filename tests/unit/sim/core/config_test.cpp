#include "sim/core/config.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "sim/core/error.h"
#include "tests/support/test_support.h"

namespace photongate {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr const char* kFile = "scene_under_test.json";

ConfigDocument doc_from(const std::string& text) {
    return ConfigDocument::from_text(text, kFile, "/base/dir");
}

using photongate::test::config_error_of;

using photongate::test::expect_names_all;

using photongate::test::TempDir;

// ---- unit_of_key ----

TEST(UnitOfKey, SuffixesGiveTheirSiFactor) {
    EXPECT_DOUBLE_EQ(unit_of_key("delta_ns").to_si, 1e-9);
    EXPECT_DOUBLE_EQ(unit_of_key("divergence_mrad").to_si, 1e-3);
    EXPECT_DOUBLE_EQ(unit_of_key("ifov_urad").to_si, 1e-6);
    EXPECT_DOUBLE_EQ(unit_of_key("roll_deg").to_si, kPi / 180.0);
    EXPECT_DOUBLE_EQ(unit_of_key("pulse_energy_uj").to_si, 1e-6);
    EXPECT_DOUBLE_EQ(unit_of_key("wavelength_nm").to_si, 1e-9);
    EXPECT_DOUBLE_EQ(unit_of_key("range_km").to_si, 1e3);
    EXPECT_DOUBLE_EQ(unit_of_key("height_m").to_si, 1.0);
    EXPECT_DOUBLE_EQ(unit_of_key("prf_khz").to_si, 1e3);
}

TEST(UnitOfKey, LongerSuffixWinsOverItsTail) {
    // "_nm" must not be read as "_m", "_mrad" not as "_rad", "_per_m" not as "_m".
    EXPECT_EQ(unit_of_key("wavelength_nm").name, "nm");
    EXPECT_EQ(unit_of_key("wavelength_nm").dimension, "length");
    EXPECT_EQ(unit_of_key("divergence_mrad").name, "mrad");
    EXPECT_EQ(unit_of_key("extinction_per_m").dimension, "attenuation");
    EXPECT_DOUBLE_EQ(unit_of_key("extinction_per_m").to_si, 1.0);
    EXPECT_EQ(unit_of_key("ifov_urad").dimension, "angle");
    EXPECT_EQ(unit_of_key("pulse_energy_uj").dimension, "energy");
    EXPECT_EQ(unit_of_key("start_ns").dimension, "time");
}

TEST(UnitOfKey, KeyWithoutSuffixIsDimensionless) {
    const UnitSuffix u = unit_of_key("reflectance");
    EXPECT_DOUBLE_EQ(u.to_si, 1.0);
    EXPECT_EQ(u.name, "");
    EXPECT_EQ(u.dimension, "");
}

// ---- Range ----

TEST(Range, DescribesOpenAndClosedEnds) {
    EXPECT_EQ(Range::closed(0, 1).describe(), "[0, 1]");
    EXPECT_EQ(Range::open(0, 1).describe(), "(0, 1)");
    EXPECT_EQ(Range::open_closed(0, 1e9).describe(), "(0, 1e+09]");
    EXPECT_EQ(Range::closed_open(-1, 2.5).describe(), "[-1, 2.5)");
    // Infinite ends are always written open.
    EXPECT_EQ(Range::any().describe(), "(-inf, inf)");
    EXPECT_EQ(Range::at_least(0).describe(), "[0, inf)");
    EXPECT_EQ(Range::positive().describe(), "(0, inf)");
}

TEST(Range, ContainsRespectsEachEnd) {
    EXPECT_TRUE(Range::closed(0, 1).contains(0.0));
    EXPECT_TRUE(Range::closed(0, 1).contains(1.0));
    EXPECT_FALSE(Range::open(0, 1).contains(0.0));
    EXPECT_FALSE(Range::open(0, 1).contains(1.0));
    EXPECT_TRUE(Range::open(0, 1).contains(0.5));
    EXPECT_FALSE(Range::open_closed(0, 1).contains(0.0));
    EXPECT_TRUE(Range::open_closed(0, 1).contains(1.0));
    EXPECT_TRUE(Range::closed_open(0, 1).contains(0.0));
    EXPECT_FALSE(Range::closed_open(0, 1).contains(1.0));
    EXPECT_FALSE(Range::closed(0, 1).contains(-1e-300));
    EXPECT_FALSE(Range::closed(0, 1).contains(std::nextafter(1.0, 2.0)));
    EXPECT_TRUE(Range::positive().contains(1e-300));
    EXPECT_FALSE(Range::positive().contains(0.0));
}

TEST(Range, NeverContainsNan) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    EXPECT_FALSE(Range::any().contains(nan));
    EXPECT_FALSE(Range::closed(0, 1).contains(nan));
    EXPECT_FALSE(Range::open(-1e308, 1e308).contains(nan));
}

// ---- nearest_name ----

TEST(NearestName, SuggestsTheClosestCandidate) {
    EXPECT_EQ(nearest_name("pulse_enrgy_uj", {"wavelength_nm", "pulse_energy_uj", "pulse_shape"}),
              "pulse_energy_uj");
    EXPECT_EQ(nearest_name("gausian", {"gaussian", "sech2", "table"}), "gaussian");
}

TEST(NearestName, ReturnsEmptyWhenNothingIsClose) {
    EXPECT_EQ(nearest_name("completely_unrelated_key", {"rows", "cols"}), "");
    EXPECT_EQ(nearest_name("x", {}), "");
}

// ---- numbers with units ----

TEST(ConfigReader, ConvertsEachUnitSuffixToSi) {
    ConfigDocument doc = doc_from(R"({"delta_ns": 0.1, "divergence_mrad": 0.5, "ifov_urad": 50,
        "roll_deg": 90, "pulse_energy_uj": 10, "wavelength_nm": 1064, "range_km": 2.5,
        "height_m": 3})");
    ConfigReader r = doc.root();
    EXPECT_DOUBLE_EQ(r.seconds("delta_ns", std::nullopt, Range::any(), "").value(), 1e-10);
    EXPECT_DOUBLE_EQ(r.radians("divergence_mrad", std::nullopt, Range::any(), "").value(), 5e-4);
    EXPECT_DOUBLE_EQ(r.radians("ifov_urad", std::nullopt, Range::any(), "").value(), 5e-5);
    EXPECT_DOUBLE_EQ(r.radians("roll_deg", std::nullopt, Range::any(), "").value(), kPi / 2);
    EXPECT_DOUBLE_EQ(r.joules("pulse_energy_uj", std::nullopt, Range::any(), "").value(), 1e-5);
    EXPECT_DOUBLE_EQ(r.meters("wavelength_nm", std::nullopt, Range::any(), "").value(), 1.064e-6);
    EXPECT_DOUBLE_EQ(r.meters("range_km", std::nullopt, Range::any(), "").value(), 2500.0);
    EXPECT_DOUBLE_EQ(r.si("height_m", std::nullopt, Range::any(), ""), 3.0);
    EXPECT_NO_THROW(doc.finish());
}

TEST(ConfigReader, DefaultIsInTheKeysOwnUnit) {
    ConfigDocument doc = doc_from("{}");
    ConfigReader r = doc.root();
    EXPECT_DOUBLE_EQ(r.seconds("start_ns", 6600.0, Range::any(), "").value(), 6.6e-6);
    EXPECT_DOUBLE_EQ(r.meters("wavelength_nm", 1064.0, Range::any(), "").value(), 1.064e-6);
}

TEST(ConfigReader, RangeIsCheckedInTheKeysOwnUnit) {
    // 1e9 uJ is the closed upper end: accepted, even though 1e9 uJ = 1e3 J in SI.
    ConfigDocument doc = doc_from(R"({"pulse_energy_uj": 1e9})");
    EXPECT_DOUBLE_EQ(
        doc.root().joules("pulse_energy_uj", std::nullopt, Range::open_closed(0, 1e9), "").value(),
        1e3);
}

TEST(ConfigReader, ReadingATimeKeyAsLengthIsAnInternalError) {
    ConfigDocument doc = doc_from(R"({"delta_ns": 1})");
    EXPECT_THROW(doc.root().meters("delta_ns", std::nullopt, Range::any(), ""), Error);
}

TEST(ConfigReader, DefaultsAreWrittenBackIntoDump) {
    ConfigDocument doc = doc_from(R"({"s": {}})");
    ConfigReader root = doc.root();
    ConfigReader s = root.child("s", "");
    s.seconds("delta_ns", 0.1, Range::positive(), "");
    s.integer("rows", 32, Range::closed(1, 4096), "");
    s.boolean("jitter", true, "");
    s.string("label", std::string("abc"), "");
    s.choice("pulse_shape", std::string("gaussian"), {"gaussian", "sech2"}, "");
    s.numbers("times_ns", std::vector<double>{1, 2}, Range::any(), 1, "");
    s.vec3("position_m", glm::dvec3(1, 2, 3), Range::any(), "");
    const json resolved = json::parse(doc.dump());
    const json& o = resolved.at("s");
    EXPECT_DOUBLE_EQ(o.at("delta_ns").get<double>(), 0.1);  // in the key's unit, not SI
    EXPECT_EQ(o.at("rows").get<int64_t>(), 32);
    EXPECT_EQ(o.at("jitter").get<bool>(), true);
    EXPECT_EQ(o.at("label").get<std::string>(), "abc");
    EXPECT_EQ(o.at("pulse_shape").get<std::string>(), "gaussian");
    EXPECT_EQ(o.at("times_ns"), json::parse("[1.0, 2.0]"));
    EXPECT_EQ(o.at("position_m"), json::parse("[1.0, 2.0, 3.0]"));
    EXPECT_EQ(json::parse(s.dump()), o);
    EXPECT_NO_THROW(doc.finish());
}

TEST(ConfigReader, GivenValueIsNotOverwrittenByDefault) {
    ConfigDocument doc = doc_from(R"({"delta_ns": 0.25})");
    EXPECT_DOUBLE_EQ(doc.root().seconds("delta_ns", 0.1, Range::positive(), "").value(), 0.25e-9);
    EXPECT_DOUBLE_EQ(json::parse(doc.dump()).at("delta_ns").get<double>(), 0.25);
}

TEST(ConfigReader, NullInAFileIsAnErrorAndSetNullRestoresTheDefault) {
    ConfigDocument doc = doc_from(R"({"delta_ns": null})");
    const std::string msg =
        config_error_of([&] { doc.root().seconds("delta_ns", 0.1, Range::positive(), ""); });
    expect_names_all(msg, {kFile, "delta_ns", "is null"});
    doc.apply_override("delta_ns=null");
    EXPECT_DOUBLE_EQ(doc.root().seconds("delta_ns", 0.1, Range::positive(), "").value(), 1e-10);
}

TEST(ConfigDocument, KeyGivenTwiceIsAnError) {
    const std::string msg = config_error_of([] { doc_from(R"({"a": {"b": 1, "c": 2, "b": 3}})"); });
    expect_names_all(msg, {kFile, "a.b", "key given twice"});
}

TEST(ConfigDocument, DeepNestingIsRefusedNotACrash) {
    const std::string deep = "{\"a\": " + std::string(100000, '[') + std::string(100000, ']') + "}";
    const std::string msg = config_error_of([&] { doc_from(deep); });
    expect_names_all(msg, {kFile, "nested deeper than 64"});
}

TEST(ConfigReader, MissingRequiredNumberNamesKeyAndRange) {
    ConfigDocument doc = doc_from(R"({"instrument": {"source": {}}})");
    ConfigReader src = doc.root().child("instrument", "").child("source", "");
    const std::string msg = config_error_of(
        [&] { src.joules("pulse_energy_uj", std::nullopt, Range::open_closed(0, 1e9), ""); });
    expect_names_all(msg, {kFile, "instrument.source.pulse_energy_uj", "(0, 1e+09]", "uJ",
                           "required key is missing"});
}

TEST(ConfigReader, NumberOfWrongTypeNamesKeyValueAndRange) {
    ConfigDocument doc = doc_from(R"({"instrument": {"source": {"pulse_energy_uj": "ten"}}})");
    ConfigReader src = doc.root().child("instrument", "").child("source", "");
    const std::string msg = config_error_of(
        [&] { src.joules("pulse_energy_uj", std::nullopt, Range::open_closed(0, 1e9), ""); });
    expect_names_all(msg, {kFile, "instrument.source.pulse_energy_uj", "\"ten\"", "(0, 1e+09]",
                           "must be a number"});
}

TEST(ConfigReader, BooleanIsNotANumber) {
    ConfigDocument doc = doc_from(R"({"pulse_energy_uj": true})");
    const std::string msg = config_error_of([&] {
        doc.root().joules("pulse_energy_uj", std::nullopt, Range::open_closed(0, 1e9), "");
    });
    expect_names_all(msg, {kFile, "pulse_energy_uj", "true", "(0, 1e+09]"});
}

TEST(ConfigReader, NumberAtOpenLowerEndIsRejected) {
    ConfigDocument doc = doc_from(R"({"instrument": {"source": {"pulse_energy_uj": 0}}})");
    ConfigReader src = doc.root().child("instrument", "").child("source", "");
    const std::string msg = config_error_of(
        [&] { src.joules("pulse_energy_uj", std::nullopt, Range::open_closed(0, 1e9), ""); });
    expect_names_all(msg,
                     {kFile, "instrument.source.pulse_energy_uj = 0", "(0, 1e+09]", "must be in"});
}

TEST(ConfigReader, NumberAboveClosedUpperEndIsRejected) {
    ConfigDocument doc = doc_from(R"({"instrument": {"source": {"pulse_energy_uj": 1.5e9}}})");
    ConfigReader src = doc.root().child("instrument", "").child("source", "");
    const std::string msg = config_error_of(
        [&] { src.joules("pulse_energy_uj", std::nullopt, Range::open_closed(0, 1e9), ""); });
    expect_names_all(msg, {kFile, "instrument.source.pulse_energy_uj = 1500000000", "(0, 1e+09]"});
}

TEST(ConfigReader, NumberAtOpenUpperEndIsRejected) {
    ConfigDocument doc = doc_from(R"({"gate": {"fraction": 1}})");
    ConfigReader g = doc.root().child("gate", "");
    const std::string msg =
        config_error_of([&] { g.number("fraction", std::nullopt, Range::closed_open(0, 1), ""); });
    expect_names_all(msg, {kFile, "gate.fraction = 1", "[0, 1)"});
}

TEST(ConfigReader, NumberBelowClosedLowerEndIsRejected) {
    ConfigDocument doc = doc_from(R"({"gate": {"start_ns": -1}})");
    ConfigReader g = doc.root().child("gate", "");
    const std::string msg =
        config_error_of([&] { g.seconds("start_ns", std::nullopt, Range::closed(0, 1e7), ""); });
    expect_names_all(msg, {kFile, "gate.start_ns = -1", "[0, 1e+07]", "ns"});
}

TEST(ConfigReader, NumbersAtClosedEndsAreAccepted) {
    ConfigDocument doc = doc_from(R"({"a": 0, "b": 1})");
    ConfigReader r = doc.root();
    EXPECT_DOUBLE_EQ(r.number("a", std::nullopt, Range::closed(0, 1), ""), 0.0);
    EXPECT_DOUBLE_EQ(r.number("b", std::nullopt, Range::closed(0, 1), ""), 1.0);
}

TEST(ConfigReader, DefaultOutsideRangeIsRejected) {
    ConfigDocument doc = doc_from("{}");
    const std::string msg =
        config_error_of([&] { doc.root().number("a", 2.0, Range::closed(0, 1), ""); });
    expect_names_all(msg, {kFile, "a = 2", "[0, 1]"});
}

TEST(ConfigReader, NeverReturnsNan) {
    // JSON has no NaN literal; a NaN can only come from a default, which the range check rejects.
    ConfigDocument doc = doc_from("{}");
    const double nan = std::numeric_limits<double>::quiet_NaN();
    EXPECT_THROW(doc.root().number("a", nan, Range::any(), ""), ConfigError);
    EXPECT_THROW(doc.root().numbers("b", std::vector<double>{1.0, nan}, Range::any(), 1, ""),
                 ConfigError);
    // "NaN" given on the command line is not JSON, so it is a string, and a string is no number.
    ConfigDocument d2 = doc_from("{}");
    d2.apply_override("a_ns=NaN");
    const std::string msg =
        config_error_of([&] { d2.root().seconds("a_ns", std::nullopt, Range::any(), ""); });
    expect_names_all(msg, {kFile, "a_ns = \"NaN\"", "(-inf, inf)", "must be a number"});
}

// ---- integers ----

TEST(ConfigReader, IntegerGivenAsFractionIsRejected) {
    ConfigDocument doc = doc_from(R"({"focal_plane": {"rows": 1.5}})");
    ConfigReader fp = doc.root().child("focal_plane", "");
    const std::string msg =
        config_error_of([&] { fp.integer("rows", 1, Range::closed(1, 4096), ""); });
    expect_names_all(msg, {kFile, "focal_plane.rows = 1.5", "[1, 4096]", "must be an integer"});
}

TEST(ConfigReader, IntegerWrittenWithFractionZeroIsAccepted) {
    ConfigDocument doc = doc_from(R"({"rows": 32.0, "cols": 7})");
    EXPECT_EQ(doc.root().integer("rows", std::nullopt, Range::closed(1, 4096), ""), 32);
    EXPECT_EQ(doc.root().integer("cols", std::nullopt, Range::closed(1, 4096), ""), 7);
}

TEST(ConfigReader, IntegerOutOfRangeNamesKeyValueAndRange) {
    ConfigDocument doc = doc_from(R"({"focal_plane": {"rows": 5000}})");
    ConfigReader fp = doc.root().child("focal_plane", "");
    const std::string msg =
        config_error_of([&] { fp.integer("rows", 1, Range::closed(1, 4096), ""); });
    expect_names_all(msg, {kFile, "focal_plane.rows = 5000", "[1, 4096]"});
}

TEST(ConfigReader, IntegerOfWrongTypeNamesKeyValueAndRange) {
    ConfigDocument doc = doc_from(R"({"rows": "32"})");
    const std::string msg =
        config_error_of([&] { doc.root().integer("rows", 1, Range::closed(1, 4096), ""); });
    expect_names_all(msg, {kFile, "rows = \"32\"", "[1, 4096]", "must be an integer"});
}

TEST(ConfigReader, MissingRequiredIntegerNamesKeyAndRange) {
    ConfigDocument doc = doc_from(R"({"g": {}})");
    ConfigReader g = doc.root().child("g", "");
    const std::string msg =
        config_error_of([&] { g.integer("k_nearest", std::nullopt, Range::closed(1, 4096), ""); });
    expect_names_all(msg, {kFile, "g.k_nearest", "[1, 4096]", "required key is missing"});
}

TEST(ConfigReader, IntegerTooLargeForInt64IsRejected) {
    ConfigDocument doc = doc_from(R"({"seed": 1e19})");
    const std::string msg =
        config_error_of([&] { doc.root().integer("seed", 1, Range::any(), ""); });
    expect_names_all(msg, {kFile, "seed = ", "must be an integer"});
}

// ---- booleans, strings, choices ----

TEST(ConfigReader, BooleanOfWrongTypeNamesKeyAndValue) {
    ConfigDocument doc = doc_from(R"({"simulation": {"jitter_samples": "yes"}})");
    ConfigReader s = doc.root().child("simulation", "");
    const std::string msg = config_error_of([&] { s.boolean("jitter_samples", true, ""); });
    expect_names_all(msg, {kFile, "simulation.jitter_samples = \"yes\"", "true or false"});
}

TEST(ConfigReader, MissingRequiredBooleanNamesKey) {
    ConfigDocument doc = doc_from("{}");
    const std::string msg = config_error_of([&] { doc.root().boolean("flag", std::nullopt, ""); });
    expect_names_all(msg, {kFile, "flag", "required key is missing", "true or false"});
}

TEST(ConfigReader, StringOfWrongTypeNamesKeyAndValue) {
    ConfigDocument doc = doc_from(R"({"name": 3})");
    const std::string msg = config_error_of([&] { doc.root().string("name", std::nullopt, ""); });
    expect_names_all(msg, {kFile, "name = 3", "must be a string"});
}

TEST(ConfigReader, ChoiceOutsideTheListSuggestsTheNearest) {
    ConfigDocument doc = doc_from(R"({"source": {"pulse_shape": "gausian"}})");
    ConfigReader s = doc.root().child("source", "");
    const std::string msg = config_error_of([&] {
        s.choice("pulse_shape", std::string("gaussian"), {"gaussian", "sech2", "table"}, "");
    });
    expect_names_all(msg, {kFile, "source.pulse_shape = \"gausian\"",
                           "\"gaussian\", \"sech2\", \"table\"", "did you mean \"gaussian\"?"});
}

TEST(ConfigReader, ChoiceOfWrongTypeNamesTheChoices) {
    ConfigDocument doc = doc_from(R"({"pulse_shape": 2})");
    const std::string msg = config_error_of([&] {
        doc.root().choice("pulse_shape", std::nullopt, {"gaussian", "sech2"}, "");
    });
    expect_names_all(msg, {kFile, "pulse_shape = 2", "one of \"gaussian\", \"sech2\""});
}

TEST(ConfigReader, MissingRequiredChoiceNamesTheChoices) {
    ConfigDocument doc = doc_from(R"({"g": {}})");
    ConfigReader g = doc.root().child("g", "");
    const std::string msg = config_error_of([&] {
        g.choice("type", std::nullopt, {"plane", "obj", "dem"}, "");
    });
    expect_names_all(msg,
                     {kFile, "g.type", "required key is missing", "\"plane\", \"obj\", \"dem\""});
}

TEST(ConfigReader, ChoiceInTheListIsReturned) {
    ConfigDocument doc = doc_from(R"({"pulse_shape": "sech2"})");
    EXPECT_EQ(doc.root().choice("pulse_shape", std::nullopt, {"gaussian", "sech2"}, ""), "sech2");
}

// ---- enumerations: a closed family read through its table of names ----

enum class Shape : uint8_t { kGaussian, kSech2, kTable };
constexpr EnumNames<Shape, 3> kShapeNames{{"gaussian", "sech2", "table"}};

TEST(EnumNames, NamesParsesAndListsInDeclarationOrder) {
    static_assert(kShapeNames.name(Shape::kSech2) == std::string_view("sech2"));
    static_assert(kShapeNames.parse("table") == Shape::kTable);
    static_assert(!kShapeNames.parse("Table"));  // names are exact
    EXPECT_STREQ(kShapeNames.name(Shape(7), "?"), "?");
    EXPECT_EQ(kShapeNames.listed(), "gaussian, sech2 or table");
    EXPECT_EQ(kShapeNames.names(), (std::vector<std::string>{"gaussian", "sech2", "table"}));
    const std::array<Shape, 3> all = kShapeNames.values();
    for (size_t i = 0; i < all.size(); ++i)
        EXPECT_EQ(kShapeNames.parse(kShapeNames.name(all[i])), all[i]);
}

TEST(ConfigReader, EnumerationReadsTheValueAndRecordsTheDefaultByName) {
    ConfigDocument doc = doc_from(R"({"given": "table"})");
    EXPECT_EQ(doc.root().enumeration("given", std::optional(Shape::kGaussian), kShapeNames, ""),
              Shape::kTable);
    EXPECT_EQ(doc.root().enumeration("absent", std::optional(Shape::kSech2), kShapeNames, ""),
              Shape::kSech2);
    EXPECT_NE(doc.root().dump().find(R"("absent":"sech2")"), std::string::npos)
        << doc.root().dump();
}

TEST(ConfigReader, EnumerationOutsideTheTableNamesItsChoices) {
    ConfigDocument doc = doc_from(R"({"pulse_shape": "sech"})");
    const std::string msg = config_error_of(
        [&] { doc.root().enumeration("pulse_shape", std::optional<Shape>(), kShapeNames, ""); });
    expect_names_all(msg, {kFile, "pulse_shape = \"sech\"", "\"gaussian\", \"sech2\", \"table\"",
                           "did you mean \"sech2\"?"});
}

// ---- vectors and lists ----

TEST(ConfigReader, Vec3IsConvertedBySuffix) {
    ConfigDocument doc = doc_from(R"({"position_km": [1, -2, 0.5], "angles_deg": [0, 90, 180]})");
    const glm::dvec3 p = doc.root().vec3("position_km", std::nullopt, Range::any(), "");
    EXPECT_DOUBLE_EQ(p.x, 1000.0);
    EXPECT_DOUBLE_EQ(p.y, -2000.0);
    EXPECT_DOUBLE_EQ(p.z, 500.0);
    const glm::dvec3 a = doc.root().vec3("angles_deg", std::nullopt, Range::closed(-180, 180), "");
    EXPECT_DOUBLE_EQ(a.y, kPi / 2);
    EXPECT_DOUBLE_EQ(a.z, kPi);
}

TEST(ConfigReader, Vec3WithWrongLengthNamesKeyValueAndRange) {
    ConfigDocument doc = doc_from(R"({"receiver": {"position_instr_m": [1, 2]}})");
    ConfigReader rx = doc.root().child("receiver", "");
    const std::string msg = config_error_of(
        [&] { rx.vec3("position_instr_m", glm::dvec3(0.0), Range::closed(-100, 100), ""); });
    expect_names_all(msg, {kFile, "receiver.position_instr_m = [1,2]", "[-100, 100]", "3 numbers"});
}

TEST(ConfigReader, Vec3ComponentOutOfRangeNamesKeyValueAndRange) {
    ConfigDocument doc = doc_from(R"({"receiver": {"position_instr_m": [1, 200, 3]}})");
    ConfigReader rx = doc.root().child("receiver", "");
    const std::string msg = config_error_of(
        [&] { rx.vec3("position_instr_m", glm::dvec3(0.0), Range::closed(-100, 100), ""); });
    expect_names_all(msg, {kFile, "receiver.position_instr_m = [1,200,3]", "[-100, 100]"});
}

TEST(ConfigReader, Vec3WithNonNumberNamesKeyValueAndRange) {
    ConfigDocument doc = doc_from(R"({"p_m": [1, "a", 3]})");
    const std::string msg =
        config_error_of([&] { doc.root().vec3("p_m", std::nullopt, Range::closed(-1, 1), ""); });
    expect_names_all(msg, {kFile, "p_m = [1,\"a\",3]", "[-1, 1]"});
}

TEST(ConfigReader, NumbersAreConvertedAndRangeChecked) {
    ConfigDocument doc = doc_from(R"({"time_ns": [-1, 0, 2.5], "bad_ns": [1, 2e6]})");
    const std::vector<double> t =
        doc.root().numbers("time_ns", std::nullopt, Range::closed(-1e6, 1e6), 2, "");
    ASSERT_EQ(t.size(), 3u);
    EXPECT_DOUBLE_EQ(t[0], -1e-9);
    EXPECT_DOUBLE_EQ(t[1], 0.0);
    EXPECT_DOUBLE_EQ(t[2], 2.5e-9);
    const std::string msg = config_error_of(
        [&] { doc.root().numbers("bad_ns", std::nullopt, Range::closed(-1e6, 1e6), 2, ""); });
    expect_names_all(msg, {kFile, "bad_ns = [1,2000000", "[-1e+06, 1e+06]", "ns"});
}

TEST(ConfigReader, NumbersWithTooFewEntriesNamesKeyAndCount) {
    ConfigDocument doc = doc_from(R"({"t": {"power": [1]}})");
    ConfigReader t = doc.root().child("t", "");
    const std::string msg =
        config_error_of([&] { t.numbers("power", std::nullopt, Range::at_least(0), 2, ""); });
    expect_names_all(msg, {kFile, "t.power = [1]", "at least 2"});
}

TEST(ConfigReader, NumbersThatAreNotAListNameKeyValueAndRange) {
    ConfigDocument doc = doc_from(R"({"power": 3})");
    const std::string msg = config_error_of(
        [&] { doc.root().numbers("power", std::nullopt, Range::at_least(0), 2, ""); });
    expect_names_all(msg, {kFile, "power = 3", "[0, inf", "list of numbers"});
}

// ---- paths and sections ----

TEST(ConfigReader, RelativePathIsResolvedAgainstTheConfigDirectory) {
    ConfigDocument doc = doc_from(R"({"a": "meshes/../house.obj", "b": "/abs/dem.tif", "c": ""})");
    EXPECT_EQ(doc.root().path("a", ""), fs::path("/base/dir/house.obj"));
    EXPECT_EQ(doc.root().path("b", ""), fs::path("/abs/dem.tif"));
    const std::string msg = config_error_of([&] { doc.root().path("c", ""); });
    expect_names_all(msg, {kFile, "c = \"\"", "non-empty path"});
}

TEST(ConfigReader, MissingRequiredSectionNamesItsPath) {
    ConfigDocument doc = doc_from(R"({"instrument": {}})");
    ConfigReader instr = doc.root().child("instrument", "");
    const std::string msg = config_error_of([&] { instr.child("source", ""); });
    expect_names_all(msg, {kFile, "instrument.source", "required section is missing"});
}

TEST(ConfigReader, SectionThatIsNotAnObjectNamesKeyAndValue) {
    ConfigDocument doc = doc_from(R"({"instrument": [1, 2]})");
    const std::string msg = config_error_of([&] { doc.root().child("instrument", ""); });
    expect_names_all(msg, {kFile, "instrument = [1,2]", "must be an object"});
}

TEST(ConfigReader, OptionalChildIsAbsentOrRead) {
    ConfigDocument doc = doc_from(R"({"simulation": {"seed": 3}})");
    ConfigReader r = doc.root();
    EXPECT_FALSE(r.optional_child("atmosphere", "").has_value());
    auto s = r.optional_child("simulation", "");
    ASSERT_TRUE(s.has_value());
    EXPECT_EQ(s->path_of("seed"), "simulation.seed");
    EXPECT_EQ(s->integer("seed", 1, Range::any(), ""), 3);
    EXPECT_NO_THROW(doc.finish());
}

TEST(ConfigReader, ObjectsAreIndexedInKeyPaths) {
    ConfigDocument doc =
        doc_from(R"({"scene": {"geometry": [{"half_size_m": 1}, {"half_size_m": -2}]}})");
    ConfigReader scene = doc.root().child("scene", "");
    std::vector<ConfigReader> gs = scene.objects("geometry", 1, "");
    ASSERT_EQ(gs.size(), 2u);
    EXPECT_EQ(gs[0].path_of("half_size_m"), "scene.geometry[0].half_size_m");
    EXPECT_DOUBLE_EQ(
        gs[0].meters("half_size_m", std::nullopt, Range::open_closed(0, 5e4), "").value(), 1.0);
    const std::string msg = config_error_of(
        [&] { gs[1].meters("half_size_m", std::nullopt, Range::open_closed(0, 5e4), ""); });
    expect_names_all(msg, {kFile, "scene.geometry[1].half_size_m = -2", "(0, 50000]"});
}

TEST(ConfigReader, ObjectsWithTooFewEntriesNameKeyAndCount) {
    ConfigDocument doc = doc_from(R"({"tasks": []})");
    const std::string msg = config_error_of([&] { doc.root().objects("tasks", 1, ""); });
    expect_names_all(msg, {kFile, "tasks = []", "at least 1"});
    ConfigDocument missing = doc_from("{}");
    const std::string msg2 = config_error_of([&] { missing.root().objects("tasks", 1, ""); });
    expect_names_all(msg2, {kFile, "tasks", "required list is missing", "at least 1"});
    EXPECT_TRUE(missing.root().objects("optional_list", 0, "").empty());
}

TEST(ConfigReader, ObjectsEntryThatIsNotAnObjectNamesItsIndex) {
    ConfigDocument doc = doc_from(R"({"tasks": [{"pulses": 1}, 7]})");
    const std::string msg = config_error_of([&] { doc.root().objects("tasks", 1, ""); });
    expect_names_all(msg, {kFile, "tasks[1] = 7", "must be an object"});
    ConfigDocument not_list = doc_from(R"({"tasks": {"pulses": 1}})");
    const std::string msg2 = config_error_of([&] { not_list.root().objects("tasks", 1, ""); });
    expect_names_all(msg2, {kFile, "tasks = {\"pulses\":1}", "must be a list of objects"});
}

TEST(ConfigReader, MemberNamesListsEveryKeyAndMembersCountAsRead) {
    ConfigDocument doc = doc_from(R"({"materials": {"soil": {"r": 0.3}, "asphalt": {"r": 0.1}}})");
    ConfigReader m = doc.root().child("materials", "");
    std::vector<std::string> names = m.member_names();
    std::sort(names.begin(), names.end());
    EXPECT_EQ(names, (std::vector<std::string>{"asphalt", "soil"}));
    for (const auto& n : names) {
        ConfigReader one = m.member(n);
        EXPECT_EQ(one.path_of("r"), "materials." + n + ".r");
        one.number("r", std::nullopt, Range::closed(0, 1), "");
    }
    EXPECT_NO_THROW(doc.finish());
}

TEST(ConfigReader, MemberThatIsNotAnObjectNamesKeyAndValue) {
    ConfigDocument doc = doc_from(R"({"materials": {"soil": 0.3}})");
    ConfigReader m = doc.root().child("materials", "");
    const std::string msg = config_error_of([&] { m.member("soil"); });
    expect_names_all(msg, {kFile, "materials.soil = 0.3", "must be an object"});
}

TEST(ConfigReader, LongValuesAreShortenedInMessages) {
    std::string list = "[";
    for (int i = 0; i < 100; ++i) list += (i ? "," : "") + std::to_string(1000 + i);
    list += "]";
    ConfigDocument doc = doc_from(R"({"p_m": )" + list + "}");
    const std::string msg =
        config_error_of([&] { doc.root().vec3("p_m", std::nullopt, Range::any(), ""); });
    expect_names_all(msg, {kFile, "p_m = [1000,1001,", "..."});
    EXPECT_LT(msg.size(), 250u);
}

// ---- finish(): unknown keys ----

TEST(ConfigDocument, UnknownKeySuggestsTheNearestDeclaredKey) {
    ConfigDocument doc = doc_from(R"({"instrument": {"source": {"pulse_enrgy_uj": 10}}})");
    ConfigReader src = doc.root().child("instrument", "").child("source", "");
    src.joules("pulse_energy_uj", 1.0, Range::open_closed(0, 1e9), "");
    src.meters("wavelength_nm", 1064.0, Range::closed(200, 20000), "");
    const std::string msg = config_error_of([&] { doc.finish(); });
    expect_names_all(msg, {kFile, "instrument.source.pulse_enrgy_uj = 10", "unknown key",
                           "did you mean 'pulse_energy_uj'?"});
}

TEST(ConfigDocument, UnknownKeyWithNothingCloseHasNoSuggestion) {
    ConfigDocument doc = doc_from(R"({"rows": 1, "something_else_entirely": true})");
    doc.root().integer("rows", 1, Range::any(), "");
    const std::string msg = config_error_of([&] { doc.finish(); });
    expect_names_all(msg, {kFile, "something_else_entirely = true", "unknown key"});
    EXPECT_EQ(msg.find("did you mean"), std::string::npos) << msg;
}

TEST(ConfigDocument, UnreadTopLevelSectionIsUnknown) {
    ConfigDocument doc = doc_from(R"({"scene": {}, "scenery": {"a": 1}})");
    doc.root().child("scene", "");
    const std::string msg = config_error_of([&] { doc.finish(); });
    expect_names_all(msg, {kFile, "scenery = {\"a\":1}", "did you mean 'scene'?"});
}

TEST(ConfigDocument, DeclaredConsumedKeyIsNotUnknown) {
    ConfigDocument doc = doc_from(R"({"raw": {"anything": [1, 2]}})");
    doc.root().declare_consumed("raw");
    EXPECT_NO_THROW(doc.finish());
}

TEST(ConfigDocument, KeyReadOnlyInOneArrayEntryIsUnknownInTheOther) {
    ConfigDocument doc = doc_from(R"({"tasks": [{"pulses": 1}, {"pulses": 2, "pulsess": 3}]})");
    for (ConfigReader t : doc.root().objects("tasks", 1, ""))
        t.integer("pulses", std::nullopt, Range::any(), "");
    const std::string msg = config_error_of([&] { doc.finish(); });
    expect_names_all(msg, {kFile, "tasks[1].pulsess = 3", "did you mean 'pulses'?"});
}

// ---- parsing ----

TEST(ConfigDocument, MalformedJsonReportsLineAndColumn) {
    const std::string msg = config_error_of([] { doc_from("{\n  \"a\": 1,\n  \"b\": ]\n}"); });
    expect_names_all(msg, {std::string(kFile) + ":3:8:", "malformed JSON", "unexpected ']'"});
}

TEST(ConfigDocument, TruncatedJsonReportsLineAndColumn) {
    const std::string msg = config_error_of([] { doc_from("{\"a\": 1,\n"); });
    expect_names_all(msg, {std::string(kFile) + ":2:1:", "malformed JSON", "end of input"});
}

TEST(ConfigDocument, CommentsAreAllowed) {
    ConfigDocument doc = doc_from(R"(// a scene
{
  /* block
     comment */
  "delta_ns": 0.1, // trailing
  "rows": /* inline */ 4
})");
    EXPECT_DOUBLE_EQ(doc.root().seconds("delta_ns", std::nullopt, Range::any(), "").value(), 1e-10);
    EXPECT_EQ(doc.root().integer("rows", std::nullopt, Range::any(), ""), 4);
    EXPECT_NO_THROW(doc.finish());
}

TEST(ConfigDocument, TopLevelMustBeAnObject) {
    const std::string msg = config_error_of([] { doc_from("[1, 2]"); });
    expect_names_all(msg, {kFile, "top level must be a JSON object"});
}

TEST(ConfigDocument, LoadNamesTheFileAndResolvesPathsNextToIt) {
    TempDir dir;
    const fs::path file = dir.write("scene.json", R"({"mesh": "house.obj", "rows": 1.5})");
    ConfigDocument doc = ConfigDocument::load(file);
    EXPECT_EQ(doc.file(), file.string());
    EXPECT_EQ(doc.root().path("mesh", ""), (dir.path() / "house.obj").lexically_normal());
    const std::string msg =
        config_error_of([&] { doc.root().integer("rows", 1, Range::closed(1, 4096), ""); });
    expect_names_all(msg, {file.string(), "rows = 1.5", "[1, 4096]"});
}

TEST(ConfigDocument, LoadOfMalformedFileNamesFileLineAndColumn) {
    TempDir dir;
    const fs::path file = dir.write("bad.json", "{\n\n  \"a\": tru\n}");
    const std::string msg = config_error_of([&] { ConfigDocument::load(file); });
    expect_names_all(msg, {file.string() + ":3:", "malformed JSON"});
}

TEST(ConfigDocument, LoadOfMissingFileIsAnInputError) {
    TempDir dir;
    EXPECT_THROW(ConfigDocument::load(dir.path() / "nope.json"), InputError);
}

// ---- --set overrides ----

TEST(ConfigOverride, BracketIndexAddressesArrayElement) {
    ConfigDocument doc =
        doc_from(R"({"scene": {"geometry": [{"material": "soil"}, {"material": "soil"}]}})");
    doc.apply_override("scene.geometry[1].material=asphalt");
    const json j = json::parse(doc.dump());
    EXPECT_EQ(j["scene"]["geometry"][0]["material"], "soil");
    EXPECT_EQ(j["scene"]["geometry"][1]["material"], "asphalt");
}

TEST(ConfigOverride, DotIndexAddressesArrayElement) {
    ConfigDocument doc = doc_from(R"({"tasks": [{"pulses": 4}]})");
    doc.apply_override("tasks.0.pulses=7");
    EXPECT_EQ(json::parse(doc.dump())["tasks"][0]["pulses"], 7);
    ConfigReader t = doc.root().objects("tasks", 1, "")[0];
    EXPECT_EQ(t.integer("pulses", std::nullopt, Range::closed(1, 1e9), ""), 7);
}

TEST(ConfigOverride, ValueIsParsedAsJson) {
    ConfigDocument doc = doc_from(R"({"a": {"b": 1}})");
    doc.apply_override("a.b=2.5");
    doc.apply_override("a.v_m=[1, 2, 3]");
    doc.apply_override("a.flag=true");
    doc.apply_override("a.obj={\"x\": 1}");
    const json j = json::parse(doc.dump());
    EXPECT_DOUBLE_EQ(j["a"]["b"].get<double>(), 2.5);
    EXPECT_EQ(j["a"]["v_m"], json::parse("[1,2,3]"));
    EXPECT_EQ(j["a"]["flag"], true);
    EXPECT_EQ(j["a"]["obj"]["x"], 1);
}

TEST(ConfigOverride, ValueThatIsNotJsonIsTakenAsString) {
    ConfigDocument doc = doc_from(R"({"source": {"pulse_shape": "gaussian"}})");
    doc.apply_override("source.pulse_shape=sech2");
    doc.apply_override("source.label=two words");
    const json j = json::parse(doc.dump());
    EXPECT_EQ(j["source"]["pulse_shape"], "sech2");
    EXPECT_EQ(j["source"]["label"], "two words");
    ConfigReader s = doc.root().child("source", "");
    EXPECT_EQ(s.choice("pulse_shape", std::nullopt, {"gaussian", "sech2"}, ""), "sech2");
}

TEST(ConfigOverride, CreatesMissingKeysWhichFinishThenChecks) {
    ConfigDocument doc = doc_from(R"({"simulation": {}})");
    doc.apply_override("simulation.sede=5");
    ConfigReader s = doc.root().child("simulation", "");
    s.integer("seed", 1, Range::any(), "");
    const std::string msg = config_error_of([&] { doc.finish(); });
    expect_names_all(msg, {kFile, "simulation.sede = 5", "did you mean 'seed'?"});
}

TEST(ConfigOverride, IndexOutOfRangeNamesPathAndValidIndices) {
    ConfigDocument doc = doc_from(R"({"tasks": [{"pulses": 4}, {"pulses": 5}]})");
    const std::string msg = config_error_of([&] { doc.apply_override("tasks[2].pulses=1"); });
    expect_names_all(msg, {kFile, "tasks.2", "index must be in [0, 2)"});
    const std::string msg2 = config_error_of([&] { doc.apply_override("tasks.x.pulses=1"); });
    expect_names_all(msg2, {kFile, "tasks.x", "index must be in [0, 2)"});
    // Nothing was changed by the failed overrides.
    EXPECT_EQ(json::parse(doc.dump()), json::parse(R"({"tasks": [{"pulses": 4}, {"pulses": 5}]})"));
}

TEST(ConfigOverride, DescendingIntoAScalarIsRejected) {
    ConfigDocument doc = doc_from(R"({"a": 3})");
    const std::string msg = config_error_of([&] { doc.apply_override("a.b=1"); });
    expect_names_all(msg, {kFile, "a.b", "parent is not an object"});
}

TEST(ConfigOverride, MissingSectionIsCreated) {
    ConfigDocument doc = doc_from(R"({"a": {"x": 1}})");
    doc.apply_override("b.c.d=2");
    doc.apply_override("a.y=3");
    EXPECT_EQ(json::parse(doc.dump()),
              json::parse(R"({"a": {"x": 1, "y": 3}, "b": {"c": {"d": 2}}})"));
}

TEST(ConfigOverride, AssignmentWithoutEqualsIsAUsageError) {
    ConfigDocument doc = doc_from("{}");
    EXPECT_THROW(doc.apply_override("a.b"), UsageError);
    EXPECT_THROW(doc.apply_override("=1"), UsageError);
}

// ---- declared keys ----

TEST(ConfigDocument, DeclaredKeysCarryTypeUnitDefaultAndRange) {
    ConfigDocument doc = doc_from(R"({"source": {"pulse_energy_uj": 10}})");
    ConfigReader s = doc.root().child("source", "");
    s.joules("pulse_energy_uj", std::nullopt, Range::open_closed(0, 1e9), "energy per pulse");
    s.meters("wavelength_nm", 1064.0, Range::closed(200, 20000), "laser wavelength");
    const std::vector<KeyDoc> keys = doc.declared_keys();
    auto find = [&](const std::string& p) -> const KeyDoc* {
        for (const auto& k : keys)
            if (k.path == p) return &k;
        return nullptr;
    };
    const KeyDoc* e = find("source.pulse_energy_uj");
    ASSERT_NE(e, nullptr);
    EXPECT_EQ(e->type, "number");
    EXPECT_EQ(e->unit, "uJ");
    EXPECT_EQ(e->default_value, "");
    EXPECT_EQ(e->range, "(0, 1e+09]");
    EXPECT_EQ(e->help, "energy per pulse");
    const KeyDoc* w = find("source.wavelength_nm");
    ASSERT_NE(w, nullptr);
    EXPECT_EQ(w->default_value, "1064");
    EXPECT_EQ(w->unit, "nm");
}

TEST(ConfigDocument, DeclaredKeysOfArrayEntriesUseEmptyBrackets) {
    ConfigDocument doc = doc_from(R"({"g": [{"p_m": [1, 2, 3]}, {"p_m": [4, 5, 6]}]})");
    for (ConfigReader g : doc.root().objects("g", 1, ""))
        g.vec3("p_m", std::nullopt, Range::any(), "");
    int count = 0;
    for (const auto& k : doc.declared_keys())
        if (k.path == "g[].p_m") {
            ++count;
            EXPECT_EQ(k.type, "vec3");
        }
    EXPECT_EQ(count, 1);
}

// vec3() once relabelled docs.back(), another key's doc row when the vec3 key's pattern had been
// declared by an earlier array entry.
TEST(ConfigDocument, Vec3InSecondArrayEntryKeepsOtherKeysTypes) {
    ConfigDocument doc =
        doc_from(R"({"l": [{"p_m": [1, 2, 3], "q": 1}, {"p_m": [1, 2, 3], "q": 2}]})");
    for (ConfigReader o : doc.root().objects("l", 1, "")) {
        o.vec3("p_m", std::nullopt, Range::any(), "");
        o.integer("q", 0, Range::any(), "");
    }
    for (const auto& k : doc.declared_keys())
        if (k.path == "l[].q") {
            EXPECT_EQ(k.type, "integer");
        }
}

// A number too large for a double once escaped from_text() as nlohmann::json::out_of_range
// instead of a ConfigError naming the file.
TEST(ConfigDocument, NumberOverflowIsAConfigError) {
    const std::string msg = config_error_of([] { doc_from(R"({"a_ns": 1e999})"); });
    expect_names_all(msg, {kFile, "malformed JSON", "1e999"});
    ConfigDocument doc = doc_from("{}");
    try {
        doc.apply_override("a_ns=1e999");  // taken as a string or rejected: both are fine
    } catch (const ConfigError&) {
    }
}

}  // namespace
}  // namespace photongate
