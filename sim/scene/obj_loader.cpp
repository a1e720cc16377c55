#include "sim/scene/obj_loader.h"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <glm/geometric.hpp>
#include <limits>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "sim/core/check.h"
#include "sim/core/error.h"

namespace photongate::sim {
namespace {

// Statements that carry no surface geometry we trace (texture/normal data, smoothing, materials
// libraries, points, lines and display/render attributes).
constexpr std::string_view kIgnoredStatements[] = {
    "vt",  "vn",     "vp",     "s",          "mtllib",    "l",     "p",        "mg",
    "lod", "usemap", "maplib", "shadow_obj", "trace_obj", "bevel", "c_interp", "d_interp"};

// Free-form curve and surface statements: rejected rather than silently dropped.
constexpr std::string_view kFreeformStatements[] = {"cstype", "deg",  "bmat", "step", "curv",
                                                    "curv2",  "surf", "parm", "trim", "hole",
                                                    "scrv",   "sp",   "end",  "con"};

constexpr size_t kMaxMessageToken = 40;  // longest file excerpt quoted in a message

bool is_space(char c) {
    return c == ' ' || c == '\t' || c == '\v' || c == '\f' || c == '\r';
}

std::string_view next_token(std::string_view& s) {
    size_t b = 0;
    while (b < s.size() && is_space(s[b])) ++b;
    size_t e = b;
    while (e < s.size() && !is_space(s[e])) ++e;
    std::string_view tok = s.substr(b, e - b);
    s.remove_prefix(e);
    return tok;
}

std::string_view trim(std::string_view s) {
    while (!s.empty() && is_space(s.front())) s.remove_prefix(1);
    while (!s.empty() && is_space(s.back())) s.remove_suffix(1);
    return s;
}

// A token quoted for a message: non-printable bytes as \xNN, long tokens cut, so binary garbage
// cannot corrupt the terminal or produce huge messages.
std::string printable(std::string_view tok) {
    std::string out;
    for (size_t i = 0; i < tok.size() && i < kMaxMessageToken; ++i) {
        const auto c = static_cast<unsigned char>(tok[i]);
        if (c >= 0x20 && c < 0x7f)
            out += static_cast<char>(c);
        else
            out += fmt::format("\\x{:02x}", c);
    }
    if (tok.size() > kMaxMessageToken) out += "...";
    return out;
}

bool parse_double(std::string_view tok, double& v) {
    if (!tok.empty() && tok.front() == '+') tok.remove_prefix(1);
    if (tok.empty()) return false;
    const auto [end, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), v);
    return ec == std::errc{} && end == tok.data() + tok.size() && std::isfinite(v);
}

bool parse_int(std::string_view tok, int64_t& v) {
    if (!tok.empty() && tok.front() == '+') tok.remove_prefix(1);
    if (tok.empty()) return false;
    const auto [end, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), v);
    return ec == std::errc{} && end == tok.data() + tok.size();
}

template <size_t N>
bool contains(const std::string_view (&set)[N], std::string_view s) {
    for (std::string_view x : set)
        if (x == s) return true;
    return false;
}

// Parses the OBJ text line by line; one instance per load_obj call.
class ObjParser {
  public:
    ObjParser(const std::filesystem::path& path, const glm::dvec3& offset_enu_m, double scale,
              const std::function<uint16_t(const std::string&)>& material_of)
        : file_(path.string()),
          offset_enu_m_(offset_enu_m),
          scale_(scale),
          material_of_(material_of) {}

    TriangleMesh run(std::istream& in, size_t* degenerate_dropped);

  private:
    [[noreturn]] void fail(const std::string& problem) const {
        throw InputError(fmt::format("{}:{}", file_, line_no_), problem);
    }
    void parse_line(std::string_view line);
    void parse_vertex(std::string_view rest);
    void parse_face(std::string_view rest);
    uint32_t resolve_corner(std::string_view corner) const;
    uint16_t current_material();

    std::string file_;
    glm::dvec3 offset_enu_m_;
    double scale_;
    const std::function<uint16_t(const std::string&)>& material_of_;

    size_t line_no_ = 0;
    std::vector<glm::dvec3> p_file_;  // positions as written in the file (before scale/offset)
    std::vector<uint32_t> corners_;   // scratch for the face being parsed
    std::string group_name_;
    std::string usemtl_name_;
    bool have_usemtl_ = false;
    std::unordered_map<std::string, uint16_t> material_cache_;
    size_t n_faces_ = 0;
    size_t n_degenerate_ = 0;
    TriangleMesh mesh_;
};

TriangleMesh ObjParser::run(std::istream& in, size_t* degenerate_dropped) {
    std::string line;
    while (std::getline(in, line)) {
        ++line_no_;
        std::string_view view(line);
        if (line_no_ == 1 && view.starts_with("\xEF\xBB\xBF")) view.remove_prefix(3);  // BOM
        parse_line(view);
    }
    if (in.bad()) throw InputError(file_, fmt::format("read error after line {}", line_no_));

    if (n_faces_ == 0)
        throw InputError(file_, fmt::format("file has no faces ({} lines, {} vertices)", line_no_,
                                            p_file_.size()));
    if (mesh_.triangles.empty())
        throw InputError(file_,
                         fmt::format("all {} triangles are degenerate (zero area)", n_degenerate_));

    mesh_.vertices_enu.reserve(p_file_.size());
    for (const glm::dvec3& p : p_file_) mesh_.vertices_enu.push_back(scale_ * p + offset_enu_m_);
    if (degenerate_dropped) *degenerate_dropped = n_degenerate_;
    return std::move(mesh_);
}

void ObjParser::parse_line(std::string_view line) {
    if (const size_t hash = line.find('#'); hash != std::string_view::npos)
        line = line.substr(0, hash);
    std::string_view rest = line;
    const std::string_view keyword = next_token(rest);
    if (keyword.empty()) return;

    if (keyword == "v") {
        parse_vertex(rest);
    } else if (keyword == "f") {
        parse_face(rest);
    } else if (keyword == "g" || keyword == "o") {
        group_name_ = std::string(trim(rest));
    } else if (keyword == "usemtl") {
        usemtl_name_ = std::string(trim(rest));
        have_usemtl_ = true;
    } else if (contains(kIgnoredStatements, keyword)) {
        return;
    } else if (contains(kFreeformStatements, keyword)) {
        fail(fmt::format("free-form geometry ('{}') is not supported, export as polygons",
                         printable(keyword)));
    } else {
        fail(fmt::format("unknown statement '{}'", printable(keyword)));
    }
}

void ObjParser::parse_vertex(std::string_view rest) {
    // x y z [w]; some writers append r g b colours, which are ignored too.
    constexpr int kMaxValues = 7;
    double values[kMaxValues];
    int n = 0;
    for (std::string_view tok = next_token(rest); !tok.empty(); tok = next_token(rest)) {
        if (n == kMaxValues)
            fail(fmt::format("vertex has more than {} values, expected x y z [w]", kMaxValues));
        if (!parse_double(tok, values[n]))
            fail(fmt::format("malformed vertex coordinate '{}'", printable(tok)));
        ++n;
    }
    if (n < 3) fail(fmt::format("vertex has {} coordinates, expected x y z [w]", n));
    if (p_file_.size() == std::numeric_limits<uint32_t>::max())
        fail("more than 4294967294 vertices are not supported");
    p_file_.emplace_back(values[0], values[1], values[2]);
}

uint32_t ObjParser::resolve_corner(std::string_view corner) const {
    // i, i/t, i//n or i/t/n. Texture and normal indices must be integers but are not used.
    std::string_view parts[3];
    int n_parts = 0;
    for (std::string_view rest = corner;;) {
        const size_t slash = rest.find('/');
        if (n_parts == 3) fail(fmt::format("malformed face corner '{}'", printable(corner)));
        parts[n_parts++] = rest.substr(0, slash);
        if (slash == std::string_view::npos) break;
        rest.remove_prefix(slash + 1);
    }
    int64_t index = 0;
    int64_t unused = 0;
    if (!parse_int(parts[0], index))
        fail(fmt::format("malformed face index '{}'", printable(parts[0])));
    const bool texture_ok =
        n_parts < 2 || (n_parts == 3 && parts[1].empty()) || parse_int(parts[1], unused);
    const bool normal_ok = n_parts < 3 || parse_int(parts[2], unused);
    if (!texture_ok || !normal_ok)
        fail(fmt::format("malformed face corner '{}'", printable(corner)));

    const auto n_vertices = static_cast<int64_t>(p_file_.size());
    if (index == 0) fail("face index 0 is invalid (OBJ indices start at 1)");
    const int64_t k = index > 0 ? index - 1 : n_vertices + index;
    if (k < 0 || k >= n_vertices)
        fail(fmt::format("face index {} out of range (file has {} vertices so far)", index,
                         n_vertices));
    return static_cast<uint32_t>(k);
}

uint16_t ObjParser::current_material() {
    const std::string& name = have_usemtl_ ? usemtl_name_ : group_name_;
    auto it = material_cache_.find(name);
    if (it == material_cache_.end()) it = material_cache_.emplace(name, material_of_(name)).first;
    return it->second;
}

void ObjParser::parse_face(std::string_view rest) {
    corners_.clear();
    for (std::string_view tok = next_token(rest); !tok.empty(); tok = next_token(rest))
        corners_.push_back(resolve_corner(tok));
    if (corners_.size() < 3)
        fail(fmt::format("face has {} vertices, needs at least 3", corners_.size()));
    ++n_faces_;

    const uint16_t material = current_material();
    const glm::dvec3& p0 = p_file_[corners_[0]];
    for (size_t k = 1; k + 1 < corners_.size(); ++k) {
        const glm::dvec3& p1 = p_file_[corners_[k]];
        const glm::dvec3& p2 = p_file_[corners_[k + 1]];
        // Zero area up to rounding: |e1 x e2| = |e1||e2| sin(angle); a relative test keeps it
        // independent of the file's units. Done in file coordinates, before the offset.
        const glm::dvec3 e1 = p1 - p0, e2 = p2 - p0, e3 = p2 - p1;
        const double longest2 = std::max({glm::dot(e1, e1), glm::dot(e2, e2), glm::dot(e3, e3)});
        const double twice_area = glm::length(glm::cross(e1, e2));
        if (!(twice_area > 1e-12 * longest2)) {
            ++n_degenerate_;
            continue;
        }
        mesh_.triangles.emplace_back(corners_[0], corners_[k], corners_[k + 1]);
        mesh_.material.push_back(material);
    }
}

}  // namespace

TriangleMesh load_obj(const std::filesystem::path& path, const glm::dvec3& offset_enu_m,
                      double scale, const std::function<uint16_t(const std::string&)>& material_of,
                      size_t* degenerate_dropped) {
    // scale and offset come from the scene config, so bad values are config errors, not bugs.
    if (!(std::isfinite(scale) && scale > 0.0))
        throw ConfigError(
            fmt::format("{}: obj scale = {}: must be finite and > 0", path.string(), scale));
    if (!(std::isfinite(offset_enu_m.x) && std::isfinite(offset_enu_m.y) &&
          std::isfinite(offset_enu_m.z)))
        throw ConfigError(fmt::format("{}: obj offset_enu_m = [{}, {}, {}] m: must be finite",
                                      path.string(), offset_enu_m.x, offset_enu_m.y,
                                      offset_enu_m.z));
    PG_CHECK(static_cast<bool>(material_of));

    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) throw InputError(path.string(), "file not found");
    if (std::filesystem::is_directory(path, ec))
        throw InputError(path.string(), "is a directory, expected an OBJ file");
    std::ifstream in(path, std::ios::binary);
    if (!in) throw InputError(path.string(), "cannot open file for reading");

    ObjParser parser(path, offset_enu_m, scale, material_of);
    TriangleMesh mesh = parser.run(in, degenerate_dropped);
    mesh.name = path.filename().string();
    return mesh;
}

}  // namespace photongate::sim
