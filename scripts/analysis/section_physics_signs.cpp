// A section landscape of a problem with a prior on its code (the chair): the prior term is the
// same closed-form function under the model and SPH, so it inflates both the rank correlation of
// J and the gradient-sign agreement. This program removes it: per point it subtracts the prior's
// value from the model's and SPH's J and its exact directional derivative (and its central
// difference at the landscape's step) from the adjoint's and the difference's columns, then
// reports the rank correlation and the sign agreement of what is left (the physics), and the
// SPH rank of the through design's physical J (results/design/landscapes.md).
// Build (after scripts/setup) and run from the repository root:
//   g++ -O3 -march=native -DNDEBUG -std=c++20 -DTOML_HEADER_ONLY=0 -DTOML_SHARED_LIB=1 -DFMT_SHARED -I. -Ibuild/core/generated -I/usr/include/eigen3 -I/usr/include/hdf5/serial scripts/analysis/section_physics_signs.cpp -o /tmp/section_physics_signs build/design/libsurfsup_design.a build/design/libsurfsup_design_nlopt.a build/design/libsurfsup_design_ipopt.a build/design/libsurfsup_design_ceres.a build/design/libsurfsup_design_core.a build/sph/libsurfsup_sph.a build/model/libsurfsup_model.a build/sdf/libsurfsup_sdf.a build/io/libsurfsup_io.a build/ad/libsurfsup_ad.a build/core/libsurfsup_core.a -L/usr/lib/x86_64-linux-gnu/hdf5/serial -lhdf5 -lfmt -lpng -lz -ltomlplusplus -lglog -lceres -lnlopt -lipopt -lmpi -fopenmp
//   /tmp/section_physics_signs problems/chair.toml results/chair/summary.json results/design/landscapes/chair_section t=-0.25:1.25:7,s=-0.5:0.5:5 0.01
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "core/statistics.h"
#include "design/landscape.h"
#include "design/optimizers.h"
#include "design/problem.h"

using namespace surfsup;

int main(int argc, char** argv) {
  if (argc != 6) {
    std::fprintf(stderr, "usage: %s PROBLEM.toml SUMMARY.json LANDSCAPE_DIR SECTION_SPEC FD_STEP\n", argv[0]);
    return 2;
  }
  const design::Problem p = design::load_problem(argv[1]);
  const std::vector<design::GridAxis> axes = design::parse_section_spec(argv[4], p, design::read_run_design(argv[2], p));
  const double fd_step = std::atof(argv[5]);
  std::ifstream in(std::string(argv[3]) + "/landscape.csv");
  std::string line;
  std::getline(in, line);
  std::vector<std::string> head;
  for (std::stringstream ss(line); std::getline(ss, line, ',');) head.push_back(line);
  const auto col = [&](const std::string& name) {
    for (std::size_t i = 0; i < head.size(); ++i)
      if (head[i] == name) return i;
    std::fprintf(stderr, "no column %s\n", name.c_str());
    std::exit(1);
  };
  const std::size_t D = p.start().size();
  const std::size_t cJ = col("model_J"), cS = col("sph_J");
  std::vector<double> model_phys, sph_phys;
  int pairs = 0, agree = 0, pairs_j = 0, agree_j = 0, through = -1, row = 0;
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    for (std::stringstream ss(line); std::getline(ss, line, ',');) f.push_back(line);
    Eigen::VectorXd theta(static_cast<Eigen::Index>(D));
    for (std::size_t i = 0; i < D; ++i) theta[static_cast<Eigen::Index>(i)] = std::stod(f[1 + i]);
    Eigen::VectorXd g = Eigen::VectorXd::Zero(theta.size());
    const double prior = p.objective.prior_term(theta, &g);
    model_phys.push_back(std::stod(f[cJ]) - prior);
    sph_phys.push_back(std::stod(f[cS]) - prior);
    const int i0 = row / (axes.size() > 1 ? axes[1].points : 1), i1 = axes.size() > 1 ? row % axes[1].points : 0;
    if (std::abs(axes[0].value(i0) - 1.0) < 1e-9 && (axes.size() == 1 || std::abs(axes[1].value(i1)) < 1e-9)) through = row;
    for (std::size_t a = 0; a < axes.size(); ++a) {
      const double adj = std::stod(f[col("model_dJ_d" + axes[a].name)]), fd = std::stod(f[col("model_fd_d" + axes[a].name)]);
      const double h = fd_step * (axes[a].last - axes[a].first);
      const double prior_fd = (p.objective.prior_term(theta + h * axes[a].direction, nullptr) -
                               p.objective.prior_term(theta - h * axes[a].direction, nullptr)) / (2 * h);
      const double adj_phys = adj - g.dot(axes[a].direction), fd_phys = fd - prior_fd;
      if (fd != 0) ++pairs_j, agree_j += (adj > 0) == (fd > 0);
      if (fd_phys != 0) ++pairs, agree += (adj_phys > 0) == (fd_phys > 0);
    }
    ++row;
  }
  int rank = 1;
  if (through >= 0)
    for (double v : sph_phys) rank += v > sph_phys[static_cast<std::size_t>(through)];
  std::printf("%d points; rank correlation model vs SPH of J without the prior: %.3f\n", row, spearman(model_phys, sph_phys));
  if (through >= 0)
    std::printf("the through design's J without the prior: model %.6g, SPH %.6g, SPH rank %d of %d\n", model_phys[static_cast<std::size_t>(through)],
                sph_phys[static_cast<std::size_t>(through)], rank, row);
  std::printf("gradient signs, J: %d of %d (%.1f %%); without the prior: %d of %d (%.1f %%)\n", agree_j, pairs_j, 100.0 * agree_j / pairs_j,
              agree, pairs, 100.0 * agree / pairs);
}
