// surfsup train-sdf RECIPE [--resume] [--steps N]: trains a DeepSDF shape family (sdf/deep_sdf_fit.h)
// on the samples `surfsup sdf-samples RECIPE` wrote, then reports how well it reconstructs its
// shapes. Progress on stderr; the family and its optimiser state are saved to [output] family every
// checkpoint_every steps and on Ctrl-C, and --resume continues from there bitwise. The report
// ([output] report): README.md and report.json — per shape, the Chamfer distance between the
// decoded shape's surface (marching cubes, [output] report_resolution cells along the family's box)
// and the placed mesh as it is (not thickened: sdf/signed_samples.h),
// in mm and in % of the mesh's bounding-box diagonal; training shapes at their learned codes,
// held-out shapes at codes fitted with the weights fixed — and pictures: training.png (decoded
// training shapes), held_out.png (held-out reconstructions), interpolation.png (the codes between
// the first two training shapes), curves.png (the batch loss).
#include <chrono>
#include <filesystem>
#include <fstream>
#include <memory>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "apps/commands.h"
#include "apps/interrupt.h"
#include "apps/sdf_family_recipe.h"
#include "core/atomic_path.h"
#include "core/error.h"
#include "core/progress.h"
#include "io/draw.h"
#include "io/mesh_io.h"
#include "io/plot.h"
#include "io/png.h"
#include "sdf/deep_sdf_fit.h"
#include "sdf/grid_sdf.h"
#include "sdf/marching_cubes.h"
#include "sdf/mesh_chamfer.h"
#include "sdf/render.h"
#include "sdf/scalar_grid.h"

namespace surfsup::apps {
namespace fs = std::filesystem;
namespace {

struct ShapeEntry {
  std::string name, split, piece;
};

// A decoded shape's picture (tile x tile pixels), labelled.
io::Image picture(const sdf::NeuralSdf& shape, const sdf::Aabb& box, int tile, const std::string& label) {
  const sdf::GridSdf grid(sdf::sample_grid(shape, box.lo, box.hi, 64));
  sdf::RenderOptions ro;
  ro.width = tile;
  ro.height = tile;
  ro.frame = box;
  ro.shadows = false;
  io::Image img = sdf::render(grid, ro);
  // Names share long library prefixes ("blendswap-cc-0-031-chair"): keep the end, which tells them apart.
  std::string shown = label;
  while (shown.size() > 3 && io::draw::text_width(shown, 1) > tile - 8) shown = ".." + shown.substr(3);
  io::draw::text(img, 4, 4, shown, {20, 20, 20}, 1);
  return img;
}


}  // namespace

void add_train_sdf_command(CLI::App& app) {
  struct Args {
    std::string recipe;
    bool resume = false;
    int steps = -1;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand("train-sdf", "Train a DeepSDF shape family on the samples of its recipe and report its reconstructions");
  cmd->add_option("recipe", a->recipe, "family recipe (problems/sdf/*.toml)")->required()->check(CLI::ExistingFile);
  cmd->add_flag("--resume", a->resume, "continue the training saved in [output] family");
  cmd->add_option("--steps", a->steps, "train to this many steps instead of the recipe's")->check(CLI::Range(0, 100000000));
  cmd->callback([a] {
    SdfFamilyRecipe r = parse_sdf_family_recipe(a->recipe);
    if (r.family_file.empty()) fail("{}: train-sdf needs an [output] section (family, report)", a->recipe);
    if (a->steps >= 0) r.fit.steps = a->steps;
    const fs::path manifest = r.samples / "family.json";
    if (!fs::exists(manifest)) fail("{} does not exist: run `surfsup sdf-samples {}` first", manifest.string(), a->recipe);
    nlohmann::json fam_json;
    try {
      fam_json = nlohmann::json::parse(read_file(manifest));
    } catch (const nlohmann::json::exception& e) {
      fail("{}: {}", manifest.string(), e.what());
    }
    // The domain's box comes from the placed pieces, which sdf-samples measured; the rest of the
    // settings must be the recipe's.
    if (r.sampling.domain > 0 && fam_json.contains("domain_lo") && fam_json.contains("domain_hi")) {
      try {
        const auto lo = fam_json["domain_lo"].get<std::vector<double>>(), hi = fam_json["domain_hi"].get<std::vector<double>>();
        if (lo.size() == 3 && hi.size() == 3) r.sampling.domain_box = {{lo[0], lo[1], lo[2]}, {hi[0], hi[1], hi[2]}};
      } catch (const nlohmann::json::exception& e) {
        fail("{}: domain_lo / domain_hi: {}", manifest.string(), e.what());
      }
    }
    if (fam_json.value("settings", std::string()) != r.sampling.to_string())
      fail("{}: the samples were taken with other settings ({}); run `surfsup sdf-samples {}` again", manifest.string(),
           fam_json.value("settings", std::string("?")), a->recipe);
    std::vector<ShapeEntry> entries;
    for (const auto& s : fam_json.at("shapes")) entries.push_back({s.at("name"), s.at("split"), s.value("piece", std::string())});
    std::vector<sdf::ShapeSamples> train;
    for (const ShapeEntry& e : entries)
      if (e.split == "train") train.push_back(sdf::ShapeSamples::load(r.samples / (e.name + ".h5")));
    fmt::print(stderr, "train-sdf {}: {} training shapes, {} held out\n", r.name, train.size(), entries.size() - train.size());
    sdf::DeepSdfFitter fit(train, r.fit, r.name);
    const fs::path out = r.family_file;
    if (a->resume) {
      if (!fs::exists(out)) fail("--resume: {} does not exist (nothing to resume)", out.string());
      fit.resume(out);
      fmt::print(stderr, "train-sdf: resuming at step {}\n", fit.steps_done());
    } else if (fs::exists(out)) {
      fail("{} exists; pass --resume to continue that training, or remove it to start afresh", out.string());
    }
    if (!out.parent_path().empty()) fs::create_directories(out.parent_path());
    const auto t0 = std::chrono::steady_clock::now();
    const SigintScope sigint;
    Progress progress("train-sdf " + r.name, r.fit.steps);
    double sum = 0;
    int n = 0;
    while (fit.steps_done() < r.fit.steps && !sigint.interrupted()) {
      sum += fit.step();
      ++n;
      if (fit.steps_done() % 50 == 0) {
        fit.record_curve(fit.steps_done(), sum / n);
        sum = 0;
        n = 0;
      }
      if (fit.steps_done() % r.checkpoint_every == 0) fit.save(out);
      progress.update(fit.steps_done(), fit.curve().empty() ? "" : fmt::format("loss {:.3e}", fit.curve().back()[1]));
    }
    std::vector<double> curve_x, curve_y;
    for (const auto& [x, y] : fit.curve()) {
      curve_x.push_back(x);
      curve_y.push_back(y);
    }
    fit.save(out);
    progress.finish();
    if (sigint.interrupted()) {
      fmt::print("interrupted at step {}: saved in {}; continue with --resume\n", fit.steps_done(), out.string());
      return;
    }
    const double train_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

    // Report: reconstructions of every shape.
    const fs::path dir = r.report_dir;
    fs::create_directories(dir);
    const sdf::DeepSdfFamily family = fit.family();
    const sdf::SirenNetwork& net = family.net;
    const sdf::Aabb box{net.centre.array() - net.scale, net.centre.array() + net.scale};
    nlohmann::json shapes = nlohmann::json::array();
    std::vector<io::Image> train_tiles, held_tiles;
    double train_sum = 0, held_sum = 0, train_worst = 0, held_worst = 0;
    int train_n = 0, held_n = 0;
    std::string table = "| shape | model | split | Chamfer (mm) | of the box diagonal |\n|---|---|---|---:|---:|\n";
    Progress report_progress("train-sdf report", static_cast<std::int64_t>(entries.size()));
    for (std::size_t k = 0; k < entries.size(); ++k) {
      const ShapeEntry& e = entries[k];
      const io::TriangleMesh truth = io::read_mesh(r.samples / (e.name + ".obj"));
      Eigen::VectorXd z;
      double fit_loss = 0;
      if (e.split == "train") {
        z = family.code_of(e.name);
      } else {
        const sdf::ShapeSamples s = sdf::ShapeSamples::load(r.samples / (e.name + ".h5"));
        z = sdf::reconstruct_code(family, s, r.reconstruction_steps, r.reconstruction_lr, 2048, r.fit.clamp, r.fit.code_reg,
                                  r.fit.seed + 17, &fit_loss);
      }
      const sdf::NeuralSdf decoded(family.decode(z));
      const io::TriangleMesh mesh = sdf::mesh_sdf(decoded, box.lo, box.hi, r.report_resolution);
      const Eigen::RowVector3d lo = truth.vertices.colwise().minCoeff(), hi = truth.vertices.colwise().maxCoeff();
      const double diagonal = (hi - lo).norm();
      double chamfer = std::nan("");
      if (mesh.faces.rows() > 0) chamfer = sdf::mesh_chamfer(mesh, truth, 20000, 7).chamfer();
      const double rel = chamfer / diagonal;
      if (e.split == "train") {
        train_sum += rel;
        train_worst = std::max(train_worst, rel);
        ++train_n;
        if (train_tiles.size() < 16) train_tiles.push_back(picture(decoded, box, 200, e.name));
      } else {
        held_sum += rel;
        held_worst = std::max(held_worst, rel);
        ++held_n;
        held_tiles.push_back(picture(decoded, box, 200, e.name));
      }
      table += fmt::format("| {} | {} | {} | {:.1f} | {:.2f} % |\n", e.name, e.piece, e.split, 1e3 * chamfer, 100 * rel);
      shapes.push_back({{"name", e.name}, {"split", e.split}, {"chamfer_m", chamfer}, {"diagonal_m", diagonal},
                        {"relative", rel}, {"decoded_faces", mesh.faces.rows()}, {"reconstruction_loss", fit_loss},
                        {"code_norm", z.norm()}});
      report_progress.update(static_cast<std::int64_t>(k + 1), e.name);
    }
    report_progress.finish();
    io::write_png(dir / "training.png", io::draw::tile(train_tiles, 4));
    io::write_png(dir / "held_out.png", io::draw::tile(held_tiles, 4));
    if (family.codes.rows() >= 2) {
      std::vector<io::Image> tiles;
      for (int k = 0; k <= 4; ++k) {
        const double t = k / 4.0;
        const Eigen::VectorXd z = (1 - t) * family.codes.row(0).transpose() + t * family.codes.row(1).transpose();
        tiles.push_back(picture(sdf::NeuralSdf(family.decode(z)), box, 200, fmt::format("t = {:.2f}", t)));
      }
      io::write_png(dir / "interpolation.png", io::draw::tile(tiles, 5));
    }
    io::PlotOptions po;
    po.title = fmt::format("{}: batch loss (clamped L1 + code regulariser)", r.name);
    po.x_label = "step";
    po.y_label = "loss";
    po.log_y = true;
    if (!curve_x.empty()) io::write_png(dir / "curves.png", io::line_plot({{"batch loss", curve_x, curve_y}}, po));
    const double train_mean = train_n ? train_sum / train_n : std::nan(""), held_mean = held_n ? held_sum / held_n : std::nan("");
    const nlohmann::json report = {{"recipe", a->recipe},
                                   {"family", out.string()},
                                   {"settings", r.fit.to_string()},
                                   {"sampling", r.sampling.to_string()},
                                   {"report_resolution", r.report_resolution},
                                   {"steps", fit.steps_done()},
                                   {"train_seconds_this_run", train_seconds},
                                   {"code_sigma", family.code_sigma},
                                   {"train_mean_relative_chamfer", train_mean},
                                   {"held_out_mean_relative_chamfer", held_mean},
                                   {"shapes", shapes}};
    write_file_atomic(dir / "report.json", report.dump(2) + "\n");
    const std::string md = fmt::format(
        "# The {} shape family (DeepSDF)\n\n`surfsup train-sdf {}` ({} steps; {}). The family file: `{}`.\n\n"
        "Reconstruction, as the Chamfer distance between the decoded surface (marching cubes, {} cells along the "
        "family's box) and the placed mesh{}, mean of both directions over 20,000 points each:\n\n"
        "| | shapes | mean | worst | target |\n|---|---:|---:|---:|---:|\n"
        "| training shapes (their learned codes) | {} | {:.2f} % | {:.2f} % | 1 % |\n"
        "| held-out shapes (codes fitted in {} steps, weights fixed) | {} | {:.2f} % | {:.2f} % | 2 % |\n\n"
        "(% of each mesh's bounding-box diagonal.) The codes' entries have a standard deviation of {:.4f} "
        "(code_sigma, the prior a design problem puts on them).\n\n"
        "![training shapes](training.png)\n\nHeld-out reconstructions:\n\n![held out](held_out.png)\n\n"
        "{}![loss](curves.png)\n\n{}\n",
        r.name, a->recipe, fit.steps_done(), r.fit.to_string(), out.string(), r.report_resolution,
        r.sampling.min_thickness > 0
            ? fmt::format(" as it is (the samples thicken parts thinner than {:g} cm to that: the offset counts here)",
                          100 * r.sampling.min_thickness)
            : std::string(),
        train_n, 100 * train_mean, 100 * train_worst,
        r.reconstruction_steps, held_n, 100 * held_mean, 100 * held_worst, family.code_sigma,
        family.codes.rows() >= 2 ? "Between the first two training shapes' codes:\n\n![interpolation](interpolation.png)\n\n" : "",
        table);
    write_file_atomic(dir / "README.md", md);
    fmt::print("{}: {} steps; reconstruction (Chamfer / box diagonal): training shapes {:.2f} % (worst {:.2f} %), held out "
               "{:.2f} % (worst {:.2f} %); report {}\n",
               out.string(), fit.steps_done(), 100 * train_mean, 100 * train_worst, 100 * held_mean, 100 * held_worst,
               (dir / "README.md").string());
  });
}

}  // namespace surfsup::apps
