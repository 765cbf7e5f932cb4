// The boundary-offset scan of results/sph/standoff.md ("Fourteenth session"): runs
// problems/scenes/drop_on_sphere.toml with SolverSettings overridden by "key value" pairs (offset,
// support, xsph, av, cfl, dens, div) and prints the centre of mass z every 0.1 s from 0.3 s and the
// standoffs. Build (after scripts/setup) and run from the repository root:
//   g++ -O2 -march=native -std=c++20 -fopenmp -I. -Ibuild/core/generated -I/usr/include/eigen3 -I/usr/include/hdf5/serial scripts/analysis/boundary_offset_scan.cpp -o /tmp/scan build/sph/libsurfsup_sph.a build/sdf/libsurfsup_sdf.a build/io/libsurfsup_io.a build/ad/libsurfsup_ad.a build/core/libsurfsup_core.a -L/usr/lib/x86_64-linux-gnu/hdf5/serial -lhdf5 -lfmt -lpng -lz -ltomlplusplus -lglog -lceres
//   /tmp/scan offset 1.75
#include <cstdio>
#include <cstdlib>
#include "sph/scene.h"
#include "sph/dfsph.h"
using namespace surfsup;
int main(int argc, char** argv) {
  sph::Scene sc = sph::load_scene("problems/scenes/drop_on_sphere.toml");
  sph::SolverSettings st = sc.settings;
  for (int i = 1; i + 1 < argc; i += 2) {
    std::string k = argv[i]; double v = std::atof(argv[i + 1]);
    if (k == "offset") st.boundary_offset = v; else if (k == "support") st.boundary_support = v;
    else if (k == "xsph") st.xsph = v; else if (k == "av") st.artificial_viscosity = v; else if (k == "cfl") st.cfl = v;
    else if (k == "dens") st.max_density_error = v; else if (k == "div") st.max_divergence_error = v;
    else if (k == "model") st.boundary_model = v != 0.0 ? sph::BoundaryModel::kSample : sph::BoundaryModel::kIntegral;
    else if (k == "push") st.push_out_standoff = v;
  }
  sph::Positions x, v;
  sc.initial_state(x, v);
  sph::Solver s(st, sc.container, sc.surfaces, x, v);
  std::printf("COM z:");
  double floor_min = 1e9, sphere_min = 1e9, xmax = -1e9;
  int pushed = 0;
  std::vector<double> lows;
  for (int f = 1; f <= 200; ++f) {
    pushed += s.step_frame().pushed_out;
    if (f % 20 == 0) std::printf(" %.1f:%.3f", f * 0.005, s.positions().col(2).mean());
    if (f >= 100) floor_min = std::min(floor_min, s.positions().col(2).minCoeff());
    if (f >= 60) xmax = std::max(xmax, s.positions().col(0).maxCoeff());
    if (f >= 60) {
      Eigen::VectorXd F; sdf::Points G;
      sc.surfaces[0]->values_and_gradients(s.positions(), F, G);
      sphere_min = std::min(sphere_min, F.minCoeff());
    }
  }
  std::printf(" | floor min after 0.5 s %.4f, sphere min F after 0.3 s %.4f, largest x %.4f, push-outs %d, steps %lld\n",
              floor_min, sphere_min, xmax, pushed, static_cast<long long>(s.total_steps()));
}
