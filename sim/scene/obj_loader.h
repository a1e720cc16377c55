// Wavefront OBJ reader (polygonal subset) producing a TriangleMesh in ENU metres.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <glm/vec3.hpp>
#include <string>

#include "sim/scene/mesh.h"

namespace photongate::sim {

// Reads the polygonal part of an OBJ file. File positions are ENU metres (x east, y north, z up);
// each vertex becomes p_enu = scale * p_file + offset_enu_m. Supported statements: `v x y z [w]`
// (w ignored), `f` with `i`, `i/t`, `i//n`, `i/t/n` corners and negative (relative) indices,
// polygons fan-triangulated from their first corner, `g`, `o`, `usemtl` and `#` comments.
// `vt`, `vn`, `vp`, `s`, `mtllib`, `l`, `p` and display attributes are ignored; free-form geometry
// and unknown statements are InputErrors, so geometry is never silently lost.
//
// Each triangle's material is material_of(name), where name is the latest `usemtl` name or, before
// the first `usemtl`, the latest `g`/`o` name ("" if none). material_of is called once per distinct
// name and may throw ConfigError, which propagates unchanged.
//
// Zero-area triangles are dropped; their count goes to *degenerate_dropped if it is non-null.
// Throws InputError ("FILE:LINE: problem") for a missing file, malformed numbers or indices, faces
// with fewer than 3 corners and files without faces; ConfigError for a scale that is not finite
// and > 0 or a non-finite offset.
// mesh.name is the file name. Thread-safe if material_of is.
TriangleMesh load_obj(const std::filesystem::path& path, const glm::dvec3& offset_enu_m,
                      double scale, const std::function<uint16_t(const std::string&)>& material_of,
                      size_t* degenerate_dropped = nullptr);

}  // namespace photongate::sim
