// How far the SDF gradient stencil (model/sdf_features.h) moves the gradient feature from grad F
// near a problem's design surface at its start (thirty-second session, results/models/README.md):
// points drawn uniformly in the surface's box grown by R, kept where 0 < F < R (where a SURFSUP
// model reads the feature, outside the solid); for each stencil h, the angle between g and grad F
// and | |g| - |grad F| | at the median, 90th and 99th percentiles, and the share of points where
// the angle exceeds 10 degrees.
// Build (after scripts/setup) and run from the repository root:
//   g++ -O3 -march=native -DNDEBUG -std=c++20 -fopenmp -I. -Ibuild/core/generated -I/usr/include/eigen3 -I/usr/include/hdf5/serial scripts/analysis/stencil_error.cpp -o /tmp/stencil_error build/design/libsurfsup_design.a build/design/libsurfsup_design_nlopt.a build/design/libsurfsup_design_ipopt.a build/design/libsurfsup_design_ceres.a build/design/libsurfsup_design_core.a build/model/libsurfsup_model.a build/sph/libsurfsup_sph.a build/sdf/libsurfsup_sdf.a build/io/libsurfsup_io.a build/ad/libsurfsup_ad.a build/core/libsurfsup_core.a -L/usr/lib/x86_64-linux-gnu/hdf5/serial -lhdf5 -lfmt -lpng -lz -ltomlplusplus -lglog -lceres -lmpi -lnlopt -lipopt
//   /tmp/stencil_error problems/funnel.toml 20000 0.005,0.0125
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "design/optimizers.h"
#include "model/sdf_features.h"

using namespace surfsup;

namespace {

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 4) {
    std::fprintf(stderr, "usage: %s PROBLEM.toml POINTS h1,h2,...\n", argv[0]);
    return 2;
  }
  const design::Problem problem = design::load_problem(argv[1]);
  const sdf::SdfPtr surface = problem.design.make_surface();
  const long want = std::atol(argv[2]);
  std::vector<double> hs;
  std::stringstream ss(argv[3]);
  for (std::string tok; std::getline(ss, tok, ',');) hs.push_back(std::stod(tok));
  const double R = 0.09;  // the shipped models' radius (results/models/README.md)
  sdf::Aabb box = surface->bounds();
  if (!box.bounded()) {
    box.lo = problem.scene.container.lo;
    box.hi = problem.scene.container.hi;
  }
  const Eigen::Vector3d lo = box.lo.array() - R, hi = box.hi.array() + R;
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  model::Positions pts(want, 3);
  Eigen::Index kept = 0;
  while (kept < want) {
    model::Positions cand(4096, 3);
    for (Eigen::Index i = 0; i < cand.rows(); ++i)
      for (int d = 0; d < 3; ++d) cand(i, d) = lo[d] + (hi[d] - lo[d]) * u(rng);
    Eigen::VectorXd F;
    surface->values(cand, F);
    for (Eigen::Index i = 0; i < cand.rows() && kept < want; ++i)
      if (F[i] > 0 && F[i] < R) pts.row(kept++) = cand.row(i);
  }
  Eigen::VectorXd F0;
  model::Positions g0;
  surface->values_and_gradients(pts, F0, g0);
  std::printf("%s (%s, %s): %ld points with 0 < F < R = %.2f m\n\n", argv[1], surface->type().c_str(),
              sdf::to_string(surface->exactness()), want, R);
  std::printf("| h (m) | angle to grad F (deg): median / 90th / 99th | | |g| - |grad F| |: median / 90th / 99th | share with angle > 10 deg |\n");
  std::printf("|---:|---:|---:|---:|\n");
  for (const double h : hs) {
    model::SdfFeatureSampler sampler(h);
    Eigen::VectorXd F;
    model::Positions g;
    sampler.sample(*surface, pts, F, g);
    std::vector<double> angle, norm;
    long big = 0;
    for (Eigen::Index i = 0; i < pts.rows(); ++i) {
      const double c = g.row(i).dot(g0.row(i)) / std::max(1e-300, g.row(i).norm() * g0.row(i).norm());
      const double a = std::acos(std::clamp(c, -1.0, 1.0)) * 180.0 / M_PI;
      angle.push_back(a);
      norm.push_back(std::abs(g.row(i).norm() - g0.row(i).norm()));
      if (a > 10) ++big;
    }
    std::printf("| %.4g | %.3g / %.3g / %.3g | %.3g / %.3g / %.3g | %.2f %% |\n", h, quantile(angle, 0.5),
                quantile(angle, 0.9), quantile(angle, 0.99), quantile(norm, 0.5), quantile(norm, 0.9),
                quantile(norm, 0.99), 100.0 * static_cast<double>(big) / static_cast<double>(pts.rows()));
  }
  return 0;
}
