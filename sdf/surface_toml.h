#pragma once
// Surfaces in TOML, the tree form of DESIGN.md:
//
//   [surface]
//   type = "difference"
//   children = [ { type = "cylinder", radius = 0.3, height = 0.4 },
//                { type = "capped_cone", height = 0.4, r_bottom = 0.05, r_top = 0.25 } ]
//   transform = { translate = [0.5, 0.5, 0.2], rotate_axis_angle = [0, 0, 1, 0.3], scale = 1.0 }
//
// Every node: `type` (required), optional `name` (prefix of its parameters' names) and optional
// `transform`. Primitives take the keys of their ShapeSpec (docs/surfaces.md); CSG nodes take
// `children` (and `k` for smooth ones). Unknown keys, wrong types, missing keys and values
// outside their bounds are errors naming file:line:column and the key path.
#include <filesystem>
#include <string>

#include "core/toml_reader.h"
#include "sdf/sdf.h"

namespace surfsup::sdf {

// Builds the SDF of one node table (and its subtree).
SdfPtr parse_surface(const TomlReader& node);
// Reads a surface file: a top-level [surface] table and nothing else.
SdfPtr load_surface_file(const std::filesystem::path& path);
// "[surface]\n..." text that parse_surface rebuilds into the same SDF (all values exact).
std::string surface_to_toml(const Sdf& sdf);
// Names of every node type parse_surface knows, in documentation order.
std::vector<std::string> surface_types();

}  // namespace surfsup::sdf
