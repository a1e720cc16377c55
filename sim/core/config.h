// Reading config files: JSON with comments, snake_case keys that end in their unit. Every key is
// declared once where a concept reads it (type, unit, default, valid range, help); the unit
// suffix of the key decides the conversion to SI, so a value is converted exactly once, here.
// Unknown or unread keys, wrong types and out-of-range values are ConfigErrors that name the
// file, the key path, the value and the expected range.
#pragma once

#include <filesystem>
#include <glm/vec3.hpp>
#include <memory>
#include <nlohmann/json_fwd.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "sim/core/enum_names.h"
#include "sim/core/units.h"

namespace photongate {

// An interval of valid values, in the key's own unit (the one its suffix names).
struct Range {
    double lo = -1e308, hi = 1e308;
    bool lo_open = false, hi_open = false;

    static Range closed(double lo, double hi) { return {lo, hi, false, false}; }
    static Range open(double lo, double hi) { return {lo, hi, true, true}; }
    static Range open_closed(double lo, double hi) { return {lo, hi, true, false}; }
    static Range closed_open(double lo, double hi) { return {lo, hi, false, true}; }
    static Range at_least(double lo) { return {lo, 1e308, false, false}; }
    static Range positive() { return {0.0, 1e308, true, false}; }
    static Range any() { return {}; }
    bool contains(double v) const;
    std::string describe() const;  // "(0, 1e+06]", "[0, inf)"
};

// One declared key, as collected for `photongate validate --keys` and docs/config.md.
struct KeyDoc {
    std::string path;           // "instrument.source.pulse_energy_uj", arrays as "scene.geometry[]"
    std::string type;           // number, integer, boolean, string, vec3, object, array
    std::string unit;           // from the suffix: "uJ", "ns", ... ("" if none)
    std::string default_value;  // "" = required
    std::string range;          // "(0, 1e+06]" or the choices
    std::string help;
};

// SI factor and display name for a key's unit suffix ("_ns" → 1e-9, "ns"). Keys without a unit
// suffix give factor 1 and an empty name.
struct UnitSuffix {
    double to_si = 1.0;
    std::string name;
    std::string dimension;  // "time", "length", "angle", "energy", "frequency", ""
};
UnitSuffix unit_of_key(std::string_view key);

struct ConfigContext;

// A handle on one JSON object of a config tree. Cheap to copy; not thread-safe. Reads are
// recorded, and ConfigDocument::finish() rejects every key of every object that nobody read.
class ConfigReader {
  public:
    // Numbers whose key ends in a unit suffix, returned in SI. `def` and `range` are in the
    // key's unit (as the user writes them); no default = required.
    double si(std::string_view key, std::optional<double> def, Range range, std::string_view help);
    Seconds seconds(std::string_view key, std::optional<double> def, Range range,
                    std::string_view help);
    Meters meters(std::string_view key, std::optional<double> def, Range range,
                  std::string_view help);
    Radians radians(std::string_view key, std::optional<double> def, Range range,
                    std::string_view help);
    Joules joules(std::string_view key, std::optional<double> def, Range range,
                  std::string_view help);
    // A dimensionless number (or one whose unit suffix is SI already, e.g. _per_m).
    double number(std::string_view key, std::optional<double> def, Range range,
                  std::string_view help);
    int64_t integer(std::string_view key, std::optional<int64_t> def, Range range,
                    std::string_view help);
    bool boolean(std::string_view key, std::optional<bool> def, std::string_view help);
    std::string string(std::string_view key, std::optional<std::string> def, std::string_view help);
    std::string choice(std::string_view key, std::optional<std::string> def,
                       const std::vector<std::string>& choices, std::string_view help);
    // A choice read straight into its enum, spelled by the enum's table (sim/core/enum_names.h).
    template <typename E, size_t N>
    E enumeration(std::string_view key, std::optional<E> def, const EnumNames<E, N>& names,
                  std::string_view help) {
        std::optional<std::string> spelled;
        if (def) spelled = names.name(*def);
        return *names.parse(choice(key, spelled, names.names(), help));
    }
    // A 3-vector in SI (converted by the key's suffix); components checked against `range`.
    glm::dvec3 vec3(std::string_view key, std::optional<glm::dvec3> def, Range range,
                    std::string_view help);
    // A list of numbers in SI.
    std::vector<double> numbers(std::string_view key, std::optional<std::vector<double>> def,
                                Range range, size_t min_count, std::string_view help);
    // A path, resolved relative to the directory of the config file.
    std::filesystem::path path(std::string_view key, std::string_view help);

    bool has(std::string_view key) const;
    // An optional key without a default: whether it is given. Absent, it counts as read; given,
    // the typed read that follows documents it as "(optional)", not as required.
    bool optional(std::string_view key);
    ConfigReader child(std::string_view key, std::string_view help);
    std::optional<ConfigReader> optional_child(std::string_view key, std::string_view help);
    std::vector<ConfigReader> objects(std::string_view key, size_t min_count,
                                      std::string_view help);
    // Keys of this object (for maps such as "materials"); each returned child counts as read.
    std::vector<std::string> member_names();
    ConfigReader member(const std::string& name);
    // A key that some reader will take later (e.g. passed through raw): counts as read.
    void declare_consumed(std::string_view key);
    // The value of `key` as JSON text (whole, not abbreviated), "" if absent; counts as read.
    std::string raw(std::string_view key);

    // "instrument.source.pulse_energy_uj"
    std::string path_of(std::string_view key) const;
    const std::string& file() const;
    std::string value_text(std::string_view key) const;
    [[noreturn]] void fail(std::string_view key, const std::string& problem) const;
    [[noreturn]] void null_value(std::string_view key) const;
    // A JSON dump of this object.
    std::string dump() const;

  private:
    friend class ConfigDocument;
    ConfigReader(std::shared_ptr<ConfigContext> ctx, size_t node)
        : ctx_(std::move(ctx)), node_(node) {}
    const nlohmann::json* get(std::string_view key) const;
    void note(std::string_view key, std::string type, std::string unit, std::string def,
              std::string range, std::string_view help);
    std::shared_ptr<ConfigContext> ctx_;
    size_t node_ = 0;
};

// A parsed config file (or an inline JSON object) with overrides applied.
class ConfigDocument {
  public:
    // Parses `file` (comments allowed); errors name the line and column.
    static ConfigDocument load(const std::filesystem::path& file);
    static ConfigDocument from_text(const std::string& text, const std::string& display_name,
                                    const std::filesystem::path& base_dir);
    ConfigDocument(ConfigDocument&&) noexcept;
    ConfigDocument& operator=(ConfigDocument&&) noexcept;
    ~ConfigDocument();

    // Applies "key.path=value" (value parsed as JSON, else taken as a string). Array elements
    // are addressed by index: "scene.geometry.0.material" or "scene.geometry[0].material".
    void apply_override(const std::string& assignment);
    ConfigReader root();
    // Throws ConfigError for the first key that no reader declared, suggesting the nearest one.
    void finish();
    // Every key declared so far (for docs and `validate --keys`).
    std::vector<KeyDoc> declared_keys() const;
    // The whole tree after overrides, as compact JSON: this is the "resolved config".
    std::string dump() const;
    const std::string& file() const;
    // Every path a reader resolved with ConfigReader::path(), in reading order (the files a
    // config depends on: DEMs, meshes, trajectories; hashed for stage re-use).
    std::vector<std::filesystem::path> paths_read() const;

  private:
    ConfigDocument();
    std::shared_ptr<ConfigContext> ctx_;
};

// Nearest candidate by edit distance, or "" when nothing is close.
std::string nearest_name(std::string_view name, const std::vector<std::string>& candidates);

}  // namespace photongate
