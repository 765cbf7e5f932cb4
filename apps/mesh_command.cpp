// surfsup mesh <surface.toml> [-o out.stl] [--resolution N] [--png out.png] [--bounds ...]
// Meshes a surface by marching cubes (STL/OBJ/PLY/VTP by extension) and renders a shaded picture
// by sphere tracing its SDF. Unbounded surfaces (a half-space) are cut to --bounds.
#include <filesystem>

#include <fmt/format.h>

#include "apps/commands.h"
#include "core/error.h"
#include "io/mesh_io.h"
#include "io/mesh_stats.h"
#include "io/png.h"
#include "sdf/csg.h"
#include "sdf/grid_sdf.h"
#include "sdf/marching_cubes.h"
#include "sdf/primitives.h"
#include "sdf/render.h"
#include "sdf/surface_toml.h"
#include "sdf/transform.h"

namespace surfsup::apps {
namespace fs = std::filesystem;

namespace {

struct MeshArgs {
  std::string surface;
  std::string out;
  std::string png;
  bool no_png = false;
  int resolution = 128;
  std::vector<double> bounds;
  std::vector<int> size{800, 600};
};

// The SDF cut to a box: max(F, box), so that an unbounded solid becomes a closed one.
sdf::SdfPtr cut_to(sdf::SdfPtr f, const sdf::Aabb& box) {
  auto b = std::make_shared<sdf::Box>(Eigen::Vector3d(box.hi - box.lo));
  auto placed = std::make_shared<sdf::Transform>(b, 0.5 * (box.lo + box.hi), Eigen::Vector3d::UnitZ(), 0.0, 1.0);
  return std::make_shared<sdf::Csg>(sdf::CsgOp::kIntersection, std::vector<sdf::SdfPtr>{std::move(f), placed});
}

void run_mesh(const MeshArgs& a) {
  sdf::SdfPtr f = sdf::load_surface_file(a.surface);
  const std::string stem = fs::path(a.surface).stem().string();
  const fs::path out = a.out.empty() ? fs::path("results/surfaces") / (stem + ".stl") : fs::path(a.out);
  const fs::path png = a.png.empty() ? fs::path(out).replace_extension(".png") : fs::path(a.png);

  fmt::print("surface {}: type {} ({} SDF), {} parameters\n", a.surface, f->type(), to_string(f->exactness()),
             f->num_params());
  for (const auto& p : f->params()) fmt::print("  {:<28} = {:<10g} [{:g}, {:g}]\n", p.name, p.value, p.lower, p.upper);

  sdf::Aabb box = f->bounds();
  if (!a.bounds.empty()) {
    box.lo = {a.bounds[0], a.bounds[1], a.bounds[2]};
    box.hi = {a.bounds[3], a.bounds[4], a.bounds[5]};
    if (!((box.hi - box.lo).array() > 0).all()) fail("--bounds: max must exceed min on every axis");
  }
  sdf::SdfPtr shown = f;
  if (!f->bounds().bounded()) {
    if (a.bounds.empty()) {
      box = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Ones()};
      fmt::print("the surface is unbounded: cut to the box [0, 1]^3 (set --bounds to change)\n");
    }
    shown = cut_to(f, box);
  }
  // A margin of a few cells so the surface closes inside the grid.
  const double margin = 3.0 * (box.hi - box.lo).maxCoeff() / a.resolution;
  io::TriangleMesh mesh = sdf::mesh_sdf(*shown, box.lo.array() - margin, box.hi.array() + margin, a.resolution);
  const io::MeshStats st = io::mesh_stats(mesh);
  fmt::print("mesh: {} vertices, {} triangles, {}, volume {:.6g} m^3, area {:.6g} m^2 (resolution {})\n",
             st.vertices, st.faces, st.closed_and_oriented() ? "closed and oriented" : "NOT closed", st.volume,
             st.area, a.resolution);
  io::write_mesh(out, mesh);
  fmt::print("wrote {}\n", out.string());

  if (!a.no_png) {
    sdf::RenderOptions ro;
    ro.width = a.size[0];
    ro.height = a.size[1];
    ro.frame = box;
    io::write_png(png, sdf::render(*sdf::sampled_if_costly(shown, box, a.resolution), ro));
    fmt::print("wrote {} ({}x{})\n", png.string(), ro.width, ro.height);
  }
}

}  // namespace

void add_mesh_command(CLI::App& app) {
  auto args = std::make_shared<MeshArgs>();
  CLI::App* cmd = app.add_subcommand("mesh", "Mesh a surface file (marching cubes) and render a picture of it");
  cmd->add_option("surface", args->surface, "surface TOML file ([surface] table)")->required()->check(CLI::ExistingFile);
  cmd->add_option("-o,--output", args->out, "mesh file: .stl .obj .ply .vtp (default results/surfaces/<name>.stl)");
  cmd->add_option("--resolution", args->resolution, "marching-cubes cells along the longest side")
      ->check(CLI::Range(8, 2048));
  cmd->add_option("--png", args->png, "picture file (default: the mesh path with .png)");
  cmd->add_flag("--no-png", args->no_png, "do not render a picture");
  cmd->add_option("--bounds", args->bounds, "region to mesh and frame: xmin ymin zmin xmax ymax zmax (m)")
      ->expected(6);
  cmd->add_option("--size", args->size, "picture size: width height (pixels)")->expected(2)->check(CLI::Range(16, 8192));
  cmd->callback([args] { run_mesh(*args); });
}

}  // namespace surfsup::apps
