// surfsup fit-sdf MESH -o OUT.h5 [--size S] [--width W] [--depth D] [--steps N] [--omega W0]
// [--batch B] [--seed K] [--normal-weight W] [--eikonal-weight W] [--resume] [--report DIR]: fits a SIREN neural SDF to a triangle mesh
// (OBJ, STL, PLY; sdf/siren_fit.h) and writes it as a neural SDF file (sdf/neural_sdf.h) usable as
// { type = "neural", file = "OUT.h5" } in any surface. Progress on stderr; the state is saved in
// OUT.h5 every 250 steps and on Ctrl-C, and --resume continues from it bitwise. At the end a
// report (DIR, default OUT's stem + "_report/"): fit_report.md / .json (errors against the mesh
// distance within 5 cm, normals, |grad F|), fitted.stl (marching cubes of the fit) and fitted.png.
#include <chrono>
#include <filesystem>
#include <optional>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "apps/commands.h"
#include "apps/interrupt.h"
#include "core/atomic_path.h"
#include "core/error.h"
#include "core/progress.h"
#include "io/mesh_io.h"
#include "io/png.h"
#include "sdf/grid_sdf.h"
#include "sdf/marching_cubes.h"
#include "sdf/render.h"
#include "sdf/scalar_grid.h"
#include "sdf/siren_fit.h"

namespace surfsup::apps {
namespace fs = std::filesystem;

void add_fit_sdf_command(CLI::App& app) {
  struct Args {
    std::string mesh, out, report;
    double size = 0.0;
    bool resume = false;
    sdf::SirenFitSettings s;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand("fit-sdf", "Fit a neural SDF (SIREN) to a triangle mesh");
  cmd->add_option("mesh", a->mesh, "triangle mesh (OBJ, STL, PLY)")->required()->check(CLI::ExistingFile);
  cmd->add_option("-o,--output", a->out, "neural SDF file to write (HDF5)")->required();
  cmd->add_option("--size", a->size, "scale the mesh so that its longest side is S metres, centred on the origin (default: as it is)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--width", a->s.width, "neurons per hidden layer")->check(CLI::Range(1, 1024));
  cmd->add_option("--depth", a->s.depth, "hidden layers")->check(CLI::Range(1, 16));
  cmd->add_option("--steps", a->s.steps, "Adam steps")->check(CLI::Range(0, 10000000));
  cmd->add_option("--batch", a->s.batch, "points per step")->check(CLI::Range(8, 1 << 22));
  cmd->add_option("--omega", a->s.first_omega, "frequency of the sines (first and hidden layers)")->check(CLI::PositiveNumber);
  cmd->add_option("--seed", a->s.seed, "seed of the samples, the initialisation and the batches");
  cmd->add_option("--normal-weight", a->s.w_normal, "weight of the normal term (1 - cos(grad F, n) on the surface)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--eikonal-weight", a->s.w_eikonal, "weight of the eikonal term ((|grad F| - 1)^2 at every point)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_flag("--resume", a->resume, "continue the fit saved in the output file");
  cmd->add_option("--report", a->report, "report folder (default: <output stem>_report)");
  cmd->callback([a] {
    io::TriangleMesh mesh = io::read_mesh(a->mesh);
    if (mesh.faces.rows() == 0) fail("{}: the mesh has no faces", a->mesh);
    if (!mesh.vertices.allFinite()) fail("{}: the mesh has non-finite vertex coordinates", a->mesh);
    if (a->size > 0) {
      const Eigen::RowVector3d lo = mesh.vertices.colwise().minCoeff(), hi = mesh.vertices.colwise().maxCoeff();
      const double longest = (hi - lo).maxCoeff();
      if (!(longest > 0)) fail("{}: the mesh has no extent", a->mesh);
      mesh.vertices = ((mesh.vertices.rowwise() - 0.5 * (lo + hi)) * (a->size / longest)).eval();
    }
    a->s.hidden_omega = a->s.first_omega;
    const auto t0 = std::chrono::steady_clock::now();
    // Errors of the sampling (a mesh of zero-area faces only, ...) name the mesh file.
    std::optional<sdf::SirenFitter> made;
    try {
      made.emplace(mesh, a->s, a->mesh);
    } catch (const std::exception& e) {
      rethrow_with_context(a->mesh, e);
    }
    sdf::SirenFitter& fit = *made;
    fmt::print(stderr, "fit-sdf: {} ({} vertices, {} faces, {}), sampled in {:.1f} s\n", a->mesh, mesh.vertices.rows(),
               mesh.faces.rows(), fit.closed() ? "closed: sign from pseudo-normals" : "open: sign from winding numbers",
               std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    const fs::path out(a->out);
    if (a->resume) {
      if (!fs::exists(out)) fail("--resume: {} does not exist (nothing to resume)", out.string());
      fit.resume(out);
      fmt::print(stderr, "fit-sdf: resuming at step {}\n", fit.steps_done());
    } else if (fs::exists(out)) {
      fail("{} exists; pass --resume to continue that fit, or remove it to start afresh", out.string());
    }
    if (!out.parent_path().empty()) fs::create_directories(out.parent_path());
    const SigintScope sigint;
    Progress progress("fit-sdf", a->s.steps);
    double loss = 0;
    while (fit.steps_done() < a->s.steps && !sigint.interrupted()) {
      loss = fit.step();
      if (fit.steps_done() % 250 == 0) fit.save(out);
      progress.update(fit.steps_done(), fmt::format("loss {:.3e}", loss));
    }
    fit.save(out);
    progress.finish(fmt::format("loss {:.3e}", loss));
    if (sigint.interrupted()) {
      fmt::print("interrupted at step {}: saved in {}; continue with --resume\n", fit.steps_done(), out.string());
      return;
    }
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

    // Report.
    const fs::path dir = a->report.empty() ? out.parent_path() / (out.stem().string() + "_report") : fs::path(a->report);
    fs::create_directories(dir);
    const sdf::SirenFitReport r = fit.report(20000, 0.05);
    const sdf::NeuralSdf net = fit.network();
    const sdf::Aabb box = net.bounds();
    const io::TriangleMesh fitted = sdf::mesh_sdf(net, box.lo, box.hi, 128);
    io::write_mesh(dir / "fitted.stl", fitted);
    // The picture: a grid of the network's values (batched) rendered by sphere tracing.
    const sdf::GridSdf grid(sdf::sample_grid(net, box.lo, box.hi, 128));
    sdf::RenderOptions ro;
    ro.width = 640;
    ro.height = 480;
    ro.frame = box;
    io::write_png(dir / "fitted.png", sdf::render(grid, ro));
    nlohmann::json j = {{"mesh", a->mesh},           {"output", out.string()},
                        {"closed", r.closed},        {"width", a->s.width},
                        {"depth", a->s.depth},       {"omega", a->s.first_omega},
                        {"steps", fit.steps_done()}, {"seconds", seconds},
                        {"final_loss", loss},        {"band_m", r.band},
                        {"points", r.points},        {"mean_abs_error_m", r.mean_abs_error},
                        {"p95_abs_error_m", r.p95_abs_error},
                        {"mean_normal_error_deg", r.mean_normal_deg},
                        {"p95_normal_error_deg", r.p95_normal_deg},
                        {"mean_grad_norm_error", r.mean_grad_norm_error},
                        {"max_grad_norm_error", r.max_grad_norm_error},
                        {"size_m", a->size},         {"normal_weight", a->s.w_normal},
                        {"eikonal_weight", a->s.w_eikonal}};
    write_file_atomic(dir / "fit_report.json", j.dump(2) + "\n");
    // Every setting on the command line, so the report's command reproduces the fit whatever the defaults.
    const std::string command = fmt::format(
        "surfsup fit-sdf {} -o {}{} --width {} --depth {} --steps {} --batch {} --omega {} --seed {} --normal-weight {} "
        "--eikonal-weight {}",
        a->mesh, out.string(), a->size > 0 ? fmt::format(" --size {}", a->size) : "", a->s.width, a->s.depth,
        a->s.steps, a->s.batch, a->s.first_omega, a->s.seed, a->s.w_normal, a->s.w_eikonal);
    const std::string md = fmt::format(
        "# Neural SDF fit: {}\n\n`{}` ({} x {} SIREN, omega {}, {} steps, {:.0f} s).\n\n"
        "Mesh: {} vertices, {} faces, {} (sign of the targets from {}).\n\n"
        "| within {:.0f} cm of the surface ({} held-out points) | |\n|---|---|\n"
        "| mean abs(F - d_mesh) | {:.3f} mm |\n| 95th percentile | {:.3f} mm |\n"
        "| mean abs(abs(grad F) - 1) | {:.4f} |\n| largest | {:.4f} |\n"
        "| on the surface: mean angle between grad F and the mesh normal | {:.2f} deg |\n| 95th percentile | {:.2f} deg |\n\n"
        "![fitted](fitted.png)\n\n`fitted.stl`: marching cubes of the fit (128 cells along the box).\n",
        a->mesh, command, a->s.depth, a->s.width,
        a->s.first_omega, fit.steps_done(), seconds, mesh.vertices.rows(), mesh.faces.rows(), r.closed ? "closed" : "open",
        r.closed ? "angle-weighted pseudo-normals" : "generalised winding numbers", 100 * r.band, r.points,
        1e3 * r.mean_abs_error, 1e3 * r.p95_abs_error, r.mean_grad_norm_error, r.max_grad_norm_error, r.mean_normal_deg,
        r.p95_normal_deg);
    write_file_atomic(dir / "fit_report.md", md);
    fmt::print("{}: {} x {} SIREN after {} steps ({:.0f} s): mean |F - d| {:.3f} mm within {:.0f} cm, normals {:.2f} deg, "
               "| |grad F| - 1 | {:.4f}; report in {}\n",
               out.string(), a->s.depth, a->s.width, fit.steps_done(), seconds, 1e3 * r.mean_abs_error, 100 * r.band,
               r.mean_normal_deg, r.mean_grad_norm_error, (dir / "fit_report.md").string());
  });
}

}  // namespace surfsup::apps
