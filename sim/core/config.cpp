#include "sim/core/config.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "sim/core/error.h"

namespace photongate {

using nlohmann::json;

namespace {

std::string fmt_num(double v) {
    if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
    return fmt::format("{:g}", v);
}

struct SuffixEntry {
    const char* suffix;
    double to_si;
    const char* name;
    const char* dimension;
};

// Longest suffixes first so "_mrad" wins over "_rad" and "_nm" is not read as "_m".
constexpr SuffixEntry kSuffixes[] = {
    {"_per_m_sr", 1.0, "1/(m sr)", "backscatter"},
    {"_w_m2_nm", 1e9, "W/(m^2 nm)", "spectral irradiance"},
    {"_per_m", 1.0, "1/m", "attenuation"},
    {"_mrad", 1e-3, "mrad", "angle"},
    {"_urad", 1e-6, "urad", "angle"},
    {"_rad", 1.0, "rad", "angle"},
    {"_deg", kDegToRad, "deg", "angle"},
    {"_mps", 1.0, "m/s", "speed"},
    {"_khz", 1e3, "kHz", "frequency"},
    {"_mhz", 1e6, "MHz", "frequency"},
    {"_hz", 1.0, "Hz", "frequency"},
    {"_ns", 1e-9, "ns", "time"},
    {"_us", 1e-6, "us", "time"},
    {"_ms", 1e-3, "ms", "time"},
    {"_ps", 1e-12, "ps", "time"},
    {"_s", 1.0, "s", "time"},
    {"_nm", 1e-9, "nm", "length"},
    {"_um", 1e-6, "um", "length"},
    {"_mm", 1e-3, "mm", "length"},
    {"_km", 1e3, "km", "length"},
    {"_m", 1.0, "m", "length"},
    {"_uj", 1e-6, "uJ", "energy"},
    {"_mj", 1e-3, "mJ", "energy"},
    {"_nj", 1e-9, "nJ", "energy"},
    {"_j", 1.0, "J", "energy"},
    {"_w", 1.0, "W", "power"},
};

bool ends_with(std::string_view s, std::string_view suf) {
    return s.size() >= suf.size() && s.substr(s.size() - suf.size()) == suf;
}

size_t edit_distance(std::string_view a, std::string_view b) {
    std::vector<size_t> prev(b.size() + 1), cur(b.size() + 1);
    for (size_t j = 0; j <= b.size(); ++j) prev[j] = j;
    for (size_t i = 1; i <= a.size(); ++i) {
        cur[0] = i;
        for (size_t j = 1; j <= b.size(); ++j)
            cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] != b[j - 1])});
        std::swap(prev, cur);
    }
    return prev[b.size()];
}

// "scene.geometry[3].material" → "scene.geometry[].material"
std::string doc_pattern(const std::string& path) {
    std::string out;
    for (size_t i = 0; i < path.size(); ++i) {
        if (path[i] == '[') {
            out += "[]";
            while (i < path.size() && path[i] != ']') ++i;
        } else {
            out += path[i];
        }
    }
    return out;
}

}  // namespace

bool Range::contains(double v) const {
    if (std::isnan(v)) return false;
    if (lo_open ? !(v > lo) : !(v >= lo)) return false;
    if (hi_open ? !(v < hi) : !(v <= hi)) return false;
    return true;
}

std::string Range::describe() const {
    const bool lo_inf = lo <= -1e308, hi_inf = hi >= 1e308;
    return fmt::format("{}{}, {}{}", lo_open || lo_inf ? "(" : "[", lo_inf ? "-inf" : fmt_num(lo),
                       hi_inf ? "inf" : fmt_num(hi), hi_open || hi_inf ? ")" : "]");
}

UnitSuffix unit_of_key(std::string_view key) {
    for (const auto& s : kSuffixes)
        if (ends_with(key, s.suffix)) return {s.to_si, s.name, s.dimension};
    return {};
}

std::string nearest_name(std::string_view name, const std::vector<std::string>& candidates) {
    std::string best;
    size_t best_d = std::max<size_t>(3, name.size() / 3) + 1;
    for (const auto& c : candidates) {
        const size_t d = edit_distance(name, c);
        if (d < best_d) best_d = d, best = c;
    }
    return best;
}

struct ConfigContext {
    json root;
    std::string file;  // as shown in messages
    std::filesystem::path base_dir;
    struct Node {
        json* obj;
        std::string path;
        std::vector<std::string> declared;  // in declaration order
    };
    std::vector<Node> nodes;
    std::vector<KeyDoc> docs;
    std::set<std::string> doc_paths;
    std::set<std::string>
        optional_paths;  // keys asked for with optional(): no default, not required
    std::vector<std::filesystem::path> paths_read;  // every ConfigReader::path() result, in order

    size_t add_node(json* obj, std::string path) {
        nodes.push_back({obj, std::move(path), {}});
        return nodes.size() - 1;
    }
};

// ---- ConfigReader ----

std::string ConfigReader::path_of(std::string_view key) const {
    const auto& p = ctx_->nodes[node_].path;
    if (key.empty()) return p;
    return p.empty() ? std::string(key) : p + "." + std::string(key);
}

const std::string& ConfigReader::file() const {
    return ctx_->file;
}

const json* ConfigReader::get(std::string_view key) const {
    const json& obj = *ctx_->nodes[node_].obj;
    auto it = obj.find(std::string(key));
    if (it == obj.end()) return nullptr;
    if (it->is_null()) null_value(key);
    return &*it;
}

void ConfigReader::null_value(std::string_view key) const {
    // Not through fail(): it quotes the value, which would read the key again.
    throw ConfigError(ctx_->file, path_of(key), "null",
                      "is null: give a value, or leave the key out for its default (--set KEY=null "
                      "removes a key)");
}

bool ConfigReader::has(std::string_view key) const {
    return get(key) != nullptr;
}

std::string ConfigReader::value_text(std::string_view key) const {
    const json* v = get(key);
    if (!v) return "";
    std::string s = v->dump();
    if (s.size() > 80) s = s.substr(0, 77) + "...";
    return s;
}

void ConfigReader::fail(std::string_view key, const std::string& problem) const {
    std::string p = problem;
    // A missing required key is often a misspelt one that is present: name it.
    if (p.rfind("required", 0) == 0 && !key.empty()) {
        for (auto& [k, v] : ctx_->nodes[node_].obj->items())
            if (k != key && !nearest_name(k, {std::string(key)}).empty()) {
                p += " (is '" + k + "' a misspelling of it?)";
                break;
            }
    }
    throw ConfigError(ctx_->file, path_of(key), value_text(key), p);
}

std::string ConfigReader::dump() const {
    return ctx_->nodes[node_].obj->dump();
}

void ConfigReader::note(std::string_view key, std::string type, std::string unit, std::string def,
                        std::string range, std::string_view help) {
    auto& declared = ctx_->nodes[node_].declared;
    if (std::find(declared.begin(), declared.end(), key) == declared.end())
        declared.emplace_back(key);
    std::string pattern = doc_pattern(path_of(key));
    if (def.empty() && type != "any" && ctx_->optional_paths.count(pattern)) def = "(optional)";
    if (ctx_->doc_paths.insert(pattern).second) {
        ctx_->docs.push_back({pattern, std::move(type), std::move(unit), std::move(def),
                              std::move(range), std::string(help)});
        return;
    }
    // A typed read documents a key so far only declared consumed (absent where it was met).
    if (type == "any") return;
    for (KeyDoc& d : ctx_->docs)
        if (d.path == pattern && d.type == "any")
            d = {pattern,        std::move(type),  std::move(unit),
                 std::move(def), std::move(range), std::string(help)};
}

void ConfigReader::declare_consumed(std::string_view key) {
    note(key, "any", "", "", "", "");
}

bool ConfigReader::optional(std::string_view key) {
    ctx_->optional_paths.insert(doc_pattern(path_of(key)));
    if (has(key)) return true;
    declare_consumed(key);
    return false;
}

std::string ConfigReader::raw(std::string_view key) {
    declare_consumed(key);
    const json* v = get(key);
    return v ? v->dump() : std::string();
}

double ConfigReader::si(std::string_view key, std::optional<double> def, Range range,
                        std::string_view help) {
    const UnitSuffix u = unit_of_key(key);
    note(key, "number", u.name, def ? fmt_num(*def) : "", range.describe(), help);
    const json* v = get(key);
    double x;
    if (!v) {
        if (!def)
            fail(key, fmt::format("required key is missing, expected a number in {} {}",
                                  range.describe(), u.name));
        x = *def;
        (*ctx_->nodes[node_].obj)[std::string(key)] = x;  // the resolved config shows defaults
    } else {
        if (!v->is_number())
            fail(key, fmt::format("must be a number in {} {}", range.describe(), u.name));
        x = v->get<double>();
    }
    if (!range.contains(x) || !std::isfinite(x))
        fail(key, fmt::format("must be in {} {}", range.describe(), u.name));
    return x * u.to_si;
}

namespace {
void require_dimension(const ConfigReader& r, std::string_view key, const char* dim) {
    const UnitSuffix u = unit_of_key(key);
    if (u.dimension != dim)
        throw Error(fmt::format("internal error: key '{}' read as {} but its suffix says '{}'",
                                r.path_of(key), dim, u.dimension));
}
}  // namespace

Seconds ConfigReader::seconds(std::string_view key, std::optional<double> def, Range range,
                              std::string_view help) {
    require_dimension(*this, key, "time");
    return Seconds{si(key, def, range, help)};
}
Meters ConfigReader::meters(std::string_view key, std::optional<double> def, Range range,
                            std::string_view help) {
    require_dimension(*this, key, "length");
    return Meters{si(key, def, range, help)};
}
Radians ConfigReader::radians(std::string_view key, std::optional<double> def, Range range,
                              std::string_view help) {
    require_dimension(*this, key, "angle");
    return Radians{si(key, def, range, help)};
}
Joules ConfigReader::joules(std::string_view key, std::optional<double> def, Range range,
                            std::string_view help) {
    require_dimension(*this, key, "energy");
    return Joules{si(key, def, range, help)};
}

double ConfigReader::number(std::string_view key, std::optional<double> def, Range range,
                            std::string_view help) {
    return si(key, def, range, help);
}

int64_t ConfigReader::integer(std::string_view key, std::optional<int64_t> def, Range range,
                              std::string_view help) {
    note(key, "integer", "", def ? std::to_string(*def) : "", range.describe(), help);
    const json* v = get(key);
    int64_t x;
    if (!v) {
        if (!def)
            fail(key, fmt::format("required key is missing, expected an integer in {}",
                                  range.describe()));
        x = *def;
        (*ctx_->nodes[node_].obj)[std::string(key)] = x;
    } else {
        if (!v->is_number() ||
            (v->is_number_float() && v->get<double>() != std::floor(v->get<double>())))
            fail(key, fmt::format("must be an integer in {}", range.describe()));
        const double d = v->get<double>();
        if (!(std::abs(d) < 9e18))
            fail(key, fmt::format("must be an integer in {}", range.describe()));
        x = v->is_number_float() ? int64_t(d) : v->get<int64_t>();
    }
    if (!range.contains(double(x))) fail(key, fmt::format("must be in {}", range.describe()));
    return x;
}

bool ConfigReader::boolean(std::string_view key, std::optional<bool> def, std::string_view help) {
    note(key, "boolean", "", def ? (*def ? "true" : "false") : "", "true, false", help);
    const json* v = get(key);
    if (!v) {
        if (!def) fail(key, "required key is missing, expected true or false");
        (*ctx_->nodes[node_].obj)[std::string(key)] = *def;
        return *def;
    }
    if (!v->is_boolean()) fail(key, "must be true or false");
    return v->get<bool>();
}

std::string ConfigReader::string(std::string_view key, std::optional<std::string> def,
                                 std::string_view help) {
    note(key, "string", "", def ? (def->empty() ? "\"\"" : *def) : "", "", help);
    const json* v = get(key);
    if (!v) {
        if (!def) fail(key, "required key is missing, expected a string");
        (*ctx_->nodes[node_].obj)[std::string(key)] = *def;
        return *def;
    }
    if (!v->is_string()) fail(key, "must be a string");
    return v->get<std::string>();
}

std::string ConfigReader::choice(std::string_view key, std::optional<std::string> def,
                                 const std::vector<std::string>& choices, std::string_view help) {
    std::string list;
    for (const auto& c : choices) list += (list.empty() ? "" : ", ") + ("\"" + c + "\"");
    note(key, "string", "", def ? (def->empty() ? "\"\"" : *def) : "", "one of " + list, help);
    const json* v = get(key);
    std::string s;
    if (!v) {
        if (!def) fail(key, "required key is missing, expected one of " + list);
        s = *def;
        (*ctx_->nodes[node_].obj)[std::string(key)] = s;
    } else {
        if (!v->is_string()) fail(key, "must be one of " + list);
        s = v->get<std::string>();
    }
    if (std::find(choices.begin(), choices.end(), s) == choices.end()) {
        const std::string near = nearest_name(s, choices);
        fail(key,
             "must be one of " + list + (near.empty() ? "" : " (did you mean \"" + near + "\"?)"));
    }
    return s;
}

std::vector<double> ConfigReader::numbers(std::string_view key,
                                          std::optional<std::vector<double>> def, Range range,
                                          size_t min_count, std::string_view help) {
    const UnitSuffix u = unit_of_key(key);
    std::string def_text;
    if (def) {
        for (double d : *def) def_text += (def_text.empty() ? "" : ", ") + fmt_num(d);
        def_text = "[" + def_text + "]";
    }
    note(key, "array of numbers", u.name, def_text, range.describe(), help);
    const json* v = get(key);
    std::vector<double> out;
    if (!v) {
        if (!def)
            fail(key, fmt::format("required key is missing, expected a list of at least {} numbers",
                                  min_count));
        out = *def;
        (*ctx_->nodes[node_].obj)[std::string(key)] = out;
    } else {
        if (!v->is_array())
            fail(key, fmt::format("must be a list of numbers in {} {}", range.describe(), u.name));
        for (const auto& e : *v) {
            if (!e.is_number())
                fail(key,
                     fmt::format("must be a list of numbers in {} {}", range.describe(), u.name));
            out.push_back(e.get<double>());
        }
    }
    if (out.size() < min_count) fail(key, fmt::format("must have at least {} entries", min_count));
    for (double& d : out) {
        if (!range.contains(d) || !std::isfinite(d))
            fail(key, fmt::format("every entry must be in {} {}", range.describe(), u.name));
        d *= u.to_si;
    }
    return out;
}

glm::dvec3 ConfigReader::vec3(std::string_view key, std::optional<glm::dvec3> def, Range range,
                              std::string_view help) {
    const UnitSuffix u = unit_of_key(key);
    const double f = u.to_si;
    std::optional<std::vector<double>> d;
    if (def) d = std::vector<double>{(*def).x / f, (*def).y / f, (*def).z / f};
    if (const json* v = get(key); v && (!v->is_array() || v->size() != 3))
        fail(key, fmt::format("must be a list of 3 numbers in {} {}", range.describe(), u.name));
    note(key, "vec3", u.name, "", range.describe(), help);  // first declaration wins the doc row
    const auto xs = numbers(key, d, range, 3, help);
    return {xs[0], xs[1], xs[2]};
}

std::filesystem::path ConfigReader::path(std::string_view key, std::string_view help) {
    std::filesystem::path p = string(key, std::nullopt, help);
    if (p.empty()) fail(key, "must be a non-empty path");
    if (p.is_relative()) p = ctx_->base_dir / p;
    p = p.lexically_normal();
    ctx_->paths_read.push_back(p);
    return p;
}

ConfigReader ConfigReader::child(std::string_view key, std::string_view help) {
    note(key, "object", "", "", "", help);
    auto c = optional_child(key, help);
    if (!c) fail(key, "required section is missing");
    return *c;
}

std::optional<ConfigReader> ConfigReader::optional_child(std::string_view key,
                                                         std::string_view help) {
    note(key, "object", "", "(optional)", "", help);
    json& obj = *ctx_->nodes[node_].obj;
    auto it = obj.find(std::string(key));
    if (it == obj.end()) return std::nullopt;
    if (it->is_null()) null_value(key);
    if (!it->is_object()) fail(key, "must be an object ({...})");
    return ConfigReader(ctx_, ctx_->add_node(&*it, path_of(key)));
}

std::vector<ConfigReader> ConfigReader::objects(std::string_view key, size_t min_count,
                                                std::string_view help) {
    note(key, "array of objects", "", "", "", help);
    json& obj = *ctx_->nodes[node_].obj;
    auto it = obj.find(std::string(key));
    std::vector<ConfigReader> out;
    if (it != obj.end() && it->is_null()) null_value(key);
    if (it == obj.end()) {
        if (min_count > 0)
            fail(key,
                 fmt::format("required list is missing, expected at least {} entries", min_count));
        return out;
    }
    if (!it->is_array()) fail(key, "must be a list of objects ([{...}, ...])");
    if (it->size() < min_count) fail(key, fmt::format("must have at least {} entries", min_count));
    for (size_t i = 0; i < it->size(); ++i) {
        json& e = (*it)[i];
        const std::string p = fmt::format("{}[{}]", path_of(key), i);
        if (!e.is_object()) throw ConfigError(ctx_->file, p, e.dump(), "must be an object ({...})");
        out.push_back(ConfigReader(ctx_, ctx_->add_node(&e, p)));
    }
    return out;
}

std::vector<std::string> ConfigReader::member_names() {
    std::vector<std::string> names;
    for (auto& [k, v] : ctx_->nodes[node_].obj->items()) names.push_back(k);
    return names;
}

ConfigReader ConfigReader::member(const std::string& name) {
    json& obj = *ctx_->nodes[node_].obj;
    auto& declared = ctx_->nodes[node_].declared;
    if (std::find(declared.begin(), declared.end(), name) == declared.end())
        declared.push_back(name);
    auto it = obj.find(name);
    if (it == obj.end() || !it->is_object()) fail(name, "must be an object ({...})");
    return ConfigReader(ctx_, ctx_->add_node(&*it, path_of(name)));
}

// ---- ConfigDocument ----

ConfigDocument::ConfigDocument() : ctx_(std::make_shared<ConfigContext>()) {}
ConfigDocument::ConfigDocument(ConfigDocument&&) noexcept = default;
ConfigDocument& ConfigDocument::operator=(ConfigDocument&&) noexcept = default;
ConfigDocument::~ConfigDocument() = default;

ConfigDocument ConfigDocument::from_text(const std::string& text, const std::string& display_name,
                                         const std::filesystem::path& base_dir) {
    ConfigDocument doc;
    doc.ctx_->file = display_name;
    doc.ctx_->base_dir = base_dir;
    try {
        // While parsing: refuse nesting deeper than any config needs (a 100 000-deep array
        // would exhaust the stack later) and a key given twice in one object (JSON keeps the
        // last silently; a config means one of them).
        constexpr int kMaxDepth = 64;
        std::vector<std::vector<std::string>> keys;  // per open object: keys seen so far
        std::vector<std::string> path;               // key path of the value being parsed
        auto check = [&](int depth, json::parse_event_t event, json& parsed) {
            if (depth > kMaxDepth)
                throw ConfigError(fmt::format(
                    "{}: JSON nested deeper than {} levels (at {})", display_name, kMaxDepth,
                    path.empty() ? std::string("the top level")
                                 : fmt::format("{}", fmt::join(path, "."))));
            switch (event) {
                case json::parse_event_t::object_start:
                    keys.emplace_back();
                    break;
                case json::parse_event_t::object_end:
                    keys.pop_back();
                    path.resize(keys.size());
                    break;
                case json::parse_event_t::key: {
                    const std::string k = parsed.get<std::string>();
                    auto& seen = keys.back();
                    path.resize(keys.size());
                    path.back() = k;
                    if (std::find(seen.begin(), seen.end(), k) != seen.end())
                        throw ConfigError(display_name, fmt::format("{}", fmt::join(path, ".")), "",
                                          "key given twice in the same object");
                    seen.push_back(k);
                    break;
                }
                default:
                    break;
            }
            return true;
        };
        doc.ctx_->root =
            json::parse(text, check, /*allow_exceptions=*/true, /*ignore_comments=*/true);
    } catch (const json::parse_error& e) {
        // Turn the byte offset into line:column.
        size_t line = 1, col = 1;
        for (size_t i = 0; i + 1 < e.byte && i < text.size(); ++i) {
            if (text[i] == '\n')
                ++line, col = 1;
            else
                ++col;
        }
        std::string what = e.what();
        if (auto p = what.find("syntax error"); p != std::string::npos) what = what.substr(p);
        throw ConfigError(
            fmt::format("{}:{}:{}: malformed JSON: {}", display_name, line, col, what));
    } catch (const json::exception& e) {  // e.g. a number beyond the range of a double
        throw ConfigError(fmt::format("{}: malformed JSON: {}", display_name, e.what()));
    }
    if (!doc.ctx_->root.is_object())
        throw ConfigError(display_name + ": the top level must be a JSON object ({...})");
    return doc;
}

ConfigDocument ConfigDocument::load(const std::filesystem::path& file) {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(file, ec))
        throw InputError(file.string(), "no such config file");
    std::ifstream in(file, std::ios::binary);
    if (!in) throw InputError(file.string(), "cannot open config file");
    std::stringstream ss;
    ss << in.rdbuf();
    return from_text(ss.str(), file.string(), file.parent_path());
}

std::vector<std::filesystem::path> ConfigDocument::paths_read() const {
    return ctx_->paths_read;
}

void ConfigDocument::apply_override(const std::string& assignment) {
    const auto eq = assignment.find('=');
    if (eq == std::string::npos || eq == 0)
        throw UsageError(fmt::format("--set '{}': expected key.path=value", assignment));
    std::string key = assignment.substr(0, eq);
    const std::string text = assignment.substr(eq + 1);
    for (char& c : key)
        if (c == '[' || c == ']') c = '.';
    std::vector<std::string> parts;
    std::stringstream ks(key);
    for (std::string p; std::getline(ks, p, '.');)
        if (!p.empty()) parts.push_back(p);
    if (parts.empty())
        throw UsageError(fmt::format("--set '{}': expected key.path=value", assignment));
    json value;
    try {
        value = json::parse(text);
    } catch (const json::exception&) {
        value = text;  // a bare string such as gaussian
    }
    json* cur = &ctx_->root;
    std::string walked;
    for (size_t i = 0; i < parts.size(); ++i) {
        const std::string& p = parts[i];
        walked += (walked.empty() ? "" : ".") + p;
        const bool last = i + 1 == parts.size();
        if (cur->is_array()) {
            char* end = nullptr;
            const unsigned long idx = std::strtoul(p.c_str(), &end, 10);
            if (*end != '\0' || idx >= cur->size())
                throw ConfigError(ctx_->file, walked, "",
                                  fmt::format("--set: index must be in [0, {})", cur->size()));
            cur = &(*cur)[idx];
        } else {
            if (cur->is_null()) *cur = json::object();  // a section the file leaves out
            if (!cur->is_object())
                throw ConfigError(ctx_->file, walked, "", "--set: parent is not an object");
            if (last && value.is_null()) {  // --set KEY=null: back to the default
                cur->erase(p);
                return;
            }
            cur = &(*cur)[p];
        }
        if (last) *cur = value;
    }
}

ConfigReader ConfigDocument::root() {
    if (ctx_->nodes.empty()) ctx_->add_node(&ctx_->root, "");
    return ConfigReader(ctx_, 0);
}

void ConfigDocument::finish() {
    for (const auto& n : ctx_->nodes) {
        for (auto& [k, v] : n.obj->items()) {
            if (std::find(n.declared.begin(), n.declared.end(), k) != n.declared.end()) continue;
            const std::string path = n.path.empty() ? k : n.path + "." + k;
            const std::string near = nearest_name(k, n.declared);
            std::string s = v.dump();
            if (s.size() > 80) s = s.substr(0, 77) + "...";
            throw ConfigError(
                ctx_->file, path, s,
                "unknown key" + (near.empty() ? std::string() : " (did you mean '" + near + "'?)"));
        }
    }
}

std::vector<KeyDoc> ConfigDocument::declared_keys() const {
    return ctx_->docs;
}
std::string ConfigDocument::dump() const {
    return ctx_->root.dump();
}
const std::string& ConfigDocument::file() const {
    return ctx_->file;
}

}  // namespace photongate
