// surfsup sdf-samples RECIPE [--list]: builds a neural SDF shape family's training data from a
// recipe (apps/sdf_family_recipe.h): selects the pieces of Sweet Home 3D furniture libraries by
// name, places each upright on the floor (io/furniture_catalog.h), scaled down to fit max_size,
// and samples its signed distance (sdf/shape_samples.h). Writes into the recipe's samples folder:
//   <shape>.h5    the samples (schema surfsup.shape_samples)
//   <shape>.obj   the placed mesh (what the samples were taken from; for reconstruction errors)
//   family.json   the shapes in order: name, split (train | held_out), source piece, creator,
//                 library, licence, size (m), scale, faces, seconds; with domain points, the
//                 family's cube they were drawn in (domain_lo, domain_hi, m)
//   ATTRIBUTION.md  who made each model and under which licence
// Resumes: a shape whose samples exist with the same source and settings is not sampled again.
// Ctrl-C stops after the current shape. --list prints the selection and writes nothing.
#include <algorithm>
#include <cctype>
#include <chrono>
#include <filesystem>
#include <memory>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "apps/commands.h"
#include "apps/interrupt.h"
#include "apps/sdf_family_recipe.h"
#include "core/atomic_path.h"
#include "core/error.h"
#include "core/progress.h"
#include "io/furniture_catalog.h"
#include "io/mesh_io.h"
#include "io/zip_archive.h"
#include "sdf/shape_samples.h"

namespace surfsup::apps {
namespace fs = std::filesystem;
namespace {

// "BlendSwap-CC-0", 17, "Chair with cushion" -> "blendswap-cc-0-017-chair-with-cushion".
std::string shape_name(const io::FurniturePiece& p) {
  std::string out;
  const auto add = [&out](const std::string& s) {
    for (unsigned char c : s) {
      if (std::isalnum(c)) out += static_cast<char>(std::tolower(c));
      else if (!out.empty() && out.back() != '-') out += '-';
    }
    if (!out.empty() && out.back() != '-') out += '-';
  };
  add(p.library);
  add(fmt::format("{:03d}", p.index));
  add(p.name);
  while (!out.empty() && out.back() == '-') out.pop_back();
  return out;
}

struct Selected {
  std::size_t library = 0;
  io::FurniturePiece piece;
  std::string name;
  bool held_out = false;
};

}  // namespace

void add_sdf_samples_command(CLI::App& app) {
  struct Args {
    std::string recipe;
    bool list = false;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand("sdf-samples", "Sample the shapes of a neural SDF family (DeepSDF) from its recipe");
  cmd->add_option("recipe", a->recipe, "family recipe (problems/sdf/*.toml)")->required()->check(CLI::ExistingFile);
  cmd->add_flag("--list", a->list, "print the selected pieces and their split, write nothing");
  cmd->callback([a] {
    const SdfFamilyRecipe r = parse_sdf_family_recipe(a->recipe);
    std::vector<io::ZipArchive> archives;
    std::vector<std::string> licences;
    for (const fs::path& l : r.libraries) {
      if (!fs::exists(l))
        fail("{}: library {} does not exist (the furniture libraries are Debian's sweethome3d-furniture: "
             "scripts/setup --furniture installs it)",
             a->recipe, l.string());
      archives.emplace_back(l);
      licences.push_back(io::furniture_library_licence(archives.back()));
    }
    std::vector<Selected> shapes;
    for (std::size_t i = 0; i < archives.size(); ++i)
      for (io::FurniturePiece& p : io::read_furniture_catalog(archives[i]))
        if (selects(r, p.name)) shapes.push_back({i, p, shape_name(p), false});
    if (shapes.empty()) fail("{}: no piece of the {} libraries matches [source] include / exclude", a->recipe, archives.size());
    for (std::size_t k = 0; k < shapes.size(); ++k) shapes[k].held_out = r.held_out > 0 && k % static_cast<std::size_t>(r.held_out) == static_cast<std::size_t>(r.held_out - 1);
    const auto held = std::count_if(shapes.begin(), shapes.end(), [](const Selected& s) { return s.held_out; });
    if (a->list) {
      for (const Selected& s : shapes)
        fmt::print("{:<48} {:<9} {} #{} \"{}\" by {} ({:.0f} x {:.0f} x {:.0f} cm)\n", s.name, s.held_out ? "held_out" : "train",
                   s.piece.library, s.piece.index, s.piece.name, s.piece.creator.empty() ? "?" : s.piece.creator,
                   s.piece.size_cm[0], s.piece.size_cm[1], s.piece.size_cm[2]);
      fmt::print("{}: {} pieces ({} for training, {} held out)\n", r.name, shapes.size(), shapes.size() - held, held);
      return;
    }
    // Every piece placed first: the domain points of each shape are drawn in the cube around all
    // of them (the network's box), which needs every box before the first shape is sampled.
    std::vector<io::TriangleMesh> meshes(shapes.size());
    std::vector<double> scales(shapes.size());
    std::vector<Eigen::Vector3d> extents(shapes.size());  // as the library gives them, before scaling
    Eigen::Vector3d all_lo = Eigen::Vector3d::Constant(1e300), all_hi = -all_lo;
    for (std::size_t k = 0; k < shapes.size(); ++k) {
      io::TriangleMesh& mesh = meshes[k];
      mesh = io::furniture_mesh(archives[shapes[k].library], shapes[k].piece);
      extents[k] = (mesh.vertices.colwise().maxCoeff() - mesh.vertices.colwise().minCoeff()).transpose();
      scales[k] = std::min(1.0, r.max_size.cwiseQuotient(extents[k]).minCoeff());
      mesh.vertices *= scales[k];  // about the footprint's centre on the floor: still centred, still on the floor
      all_lo = all_lo.cwiseMin(mesh.vertices.colwise().minCoeff().transpose());
      all_hi = all_hi.cwiseMax(mesh.vertices.colwise().maxCoeff().transpose());
    }
    sdf::ShapeSampleSettings sampling = r.sampling;
    if (sampling.domain > 0) sampling.domain_box = sdf::family_cube(all_lo, all_hi, r.fit.padding).box();
    fs::create_directories(r.samples);
    const std::string settings = sampling.to_string();
    const SigintScope sigint;
    Progress progress("sdf-samples " + r.name, static_cast<std::int64_t>(shapes.size()));
    nlohmann::json list = nlohmann::json::array();
    int sampled = 0, reused = 0;
    std::string attribution = fmt::format(
        "# The {} family: where its shapes come from\n\nEach shape is a model of Debian's `sweethome3d-furniture` "
        "package (Sweet Home 3D furniture libraries), placed upright on the floor and scaled as the library's "
        "catalogue gives its size (scaled down uniformly to fit {:.2f} x {:.2f} x {:.2f} m). Recipe: `{}`.\n\n"
        "| shape | model | creator | library | licence |\n|---|---|---|---|---|\n",
        r.name, r.max_size[0], r.max_size[1], r.max_size[2], a->recipe);
    for (std::size_t k = 0; k < shapes.size() && !sigint.interrupted(); ++k) {
      const Selected& s = shapes[k];
      const io::ZipArchive& zip = archives[s.library];
      const std::string source = fmt::format("{}:{}", zip.path().string(), s.piece.model);
      const fs::path h5 = r.samples / (s.name + ".h5"), obj = r.samples / (s.name + ".obj");
      const io::TriangleMesh& mesh = meshes[k];
      const double scale = scales[k];
      const Eigen::Vector3d& extent = extents[k];
      const auto t0 = std::chrono::steady_clock::now();
      bool reuse = false;
      if (fs::exists(h5) && fs::exists(obj)) {
        try {
          const sdf::ShapeSamples old = sdf::ShapeSamples::load(h5);
          reuse = old.settings == settings && old.source == source;
        } catch (const Error&) {
          reuse = false;  // unreadable or another schema: sampled again, replaced atomically
        }
      }
      if (!reuse) {
        sdf::ShapeSamples samples;
        try {
          samples = sdf::sample_shape(mesh, sampling, s.name, source);
        } catch (const std::exception& e) {
          rethrow_with_context(source, e);
        }
        io::write_obj(obj, mesh);
        samples.save(h5);
        ++sampled;
      } else {
        ++reused;
      }
      const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      list.push_back({{"name", s.name},
                      {"split", s.held_out ? "held_out" : "train"},
                      {"library", s.piece.library},
                      {"index", s.piece.index},
                      {"piece", s.piece.name},
                      {"creator", s.piece.creator},
                      {"licence", licences[s.library]},
                      {"size_m", {scale * extent[0], scale * extent[1], scale * extent[2]}},
                      {"scale", scale},
                      {"faces", mesh.faces.rows()},
                      {"seconds", reuse ? 0.0 : seconds}});
      attribution += fmt::format("| {} | {} | {} | {} | {} |\n", s.name, s.piece.name, s.piece.creator.empty() ? "-" : s.piece.creator,
                                 s.piece.library, licences[s.library].empty() ? "see the library's LICENSE.TXT" : licences[s.library]);
      progress.update(static_cast<std::int64_t>(k + 1), s.name);
    }
    progress.finish();
    if (sigint.interrupted()) {
      fmt::print("interrupted after {} of {} shapes; run again to continue (finished shapes are kept)\n", list.size(), shapes.size());
      return;
    }
    nlohmann::json family = {{"schema", "surfsup.sdf_family_samples"}, {"version", 1},     {"name", r.name},
                             {"recipe", a->recipe},                    {"settings", settings}, {"shapes", list}};
    if (sampling.domain > 0) {
      const sdf::Aabb& b = sampling.domain_box;
      family["domain_lo"] = {b.lo[0], b.lo[1], b.lo[2]};
      family["domain_hi"] = {b.hi[0], b.hi[1], b.hi[2]};
    }
    write_file_atomic(r.samples / "family.json", family.dump(2) + "\n");
    write_file_atomic(r.samples / "ATTRIBUTION.md", attribution);
    fmt::print("{}: {} shapes ({} for training, {} held out): {} sampled, {} already there; {}\n", r.name, shapes.size(),
               shapes.size() - held, held, sampled, reused, (r.samples / "family.json").string());
  });
}

}  // namespace surfsup::apps
