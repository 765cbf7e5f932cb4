// Where a design rollout's sensitivity to a design parameter grows (issue 22, item 6;
// results/design/funnel_gradient_horizons.md): two forward rollouts of a problem's learned model, cast
// to double, at theta and theta + eps e_i (the tangent dx_t / dtheta_i by a forward difference in
// double), and per frame the largest |dx_t / dtheta_i| over the particles, which particle it is, its
// speed, its distance F to the design surface and its fluid neighbours within R; and that particle's
// own step as a linear map of its two frames (x_t, x_(t-1)) -> (x_(t+1), x_t), the others held
// (central differences of Simulator::step, h = 1e-7 m): the largest |eigenvalue| ("own growth")
// is how much the particle's step alone amplifies a perturbation per frame, with the projection on
// and off.
// Build (after scripts/setup) and run from the repository root:
//   g++ -O2 -march=native -std=c++20 -fopenmp -I. -Ibuild/core/generated -I/usr/include/eigen3 -I/usr/include/hdf5/serial scripts/analysis/rollout_sensitivity.cpp -o /tmp/rollout_sensitivity build/design/libsurfsup_design.a build/model/libsurfsup_model.a build/sph/libsurfsup_sph.a build/sdf/libsurfsup_sdf.a build/io/libsurfsup_io.a build/ad/libsurfsup_ad.a build/core/libsurfsup_core.a -L/usr/lib/x86_64-linux-gnu/hdf5/serial -lhdf5 -lfmt -lpng -lz -ltomlplusplus -lglog -lceres -lnlopt -lipopt
//   /tmp/rollout_sensitivity PROBLEM.toml PARAM_INDEX EPS THETA_0 THETA_1 ...
#include <cstdio>
#include <cstdlib>
#include <exception>

#include "design/optimizers.h"
#include "design/rollout_evaluator.h"
#include "model/checkpoint.h"
#include "model/simulator.h"

#include <Eigen/Eigenvalues>

int main(int argc, char** argv) {
  using namespace surfsup;
  if (argc < 5) {
    std::fprintf(stderr, "usage: %s PROBLEM.toml PARAM_INDEX EPS THETA...\n", argv[0]);
    return 2;
  }
  try {
    const design::Problem problem = design::load_problem(argv[1]);
    const model::Checkpoint ck = model::load_checkpoint(problem.checkpoint);
    const model::Model<double> m = ck.model.cast<double>();
    design::RolloutEvaluator<double> ev(problem, m);
    const int which = std::atoi(argv[2]);
    const double eps = std::atof(argv[3]);
    Eigen::VectorXd theta(argc - 4);
    for (int i = 4; i < argc; ++i) theta[i - 4] = std::atof(argv[i]);
    Eigen::VectorXd moved = theta;
    moved[which] += eps;
    const model::RolloutResult a = ev.rollout_at(theta), b = ev.rollout_at(moved);
    const sdf::SdfPtr surface = ev.surface_at(theta);
    const double R = m.config().features.radius, dt = m.config().dt;
    std::printf("| frame | max |dx/dtheta| | particle | speed (m/s) | F (m) | neighbours | growth per frame | own growth, no projection | own growth |\n|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
    // Particle i's own step at frame t as a linear map of its two frames (the others held):
    // x_(t+1) = 2 x_t - x_(t-1) + a(x_t, v_t), v_t = x_t - x_(t-1), so with A = d x_(t+1) / d x_t and
    // B = d x_(t+1) / d x_(t-1): a_v = -(B + I), a_x = A - 2 I - a_v.
    struct OwnMap {
      double growth;  // the largest |eigenvalue| of [[A, B], [I, 0]]
      Eigen::Matrix3d a_v, a_x;
    };
    model::SimulatorOptions with_projection, without_projection;
    with_projection.project = true;
    without_projection.project = false;
    model::Simulator<double> sim_on(m, surface.get(), nullptr, with_projection);
    model::Simulator<double> sim_off(m, surface.get(), nullptr, without_projection);
    auto own_map = [&](model::Simulator<double>& sim, std::size_t t, Eigen::Index i) {
      Eigen::Matrix<double, 6, 6> J = Eigen::Matrix<double, 6, 6>::Zero();
      const double h = 1e-7;
      for (int k = 0; k < 2; ++k)
        for (int c = 0; c < 3; ++c) {
          model::Positions hp[2] = {a.frames[t - 1], a.frames[t]}, hm[2] = {a.frames[t - 1], a.frames[t]};
          hp[1 - k](i, c) += h;
          hm[1 - k](i, c) -= h;
          model::Positions np, nm;
          sim.step(hp, np);
          sim.step(hm, nm);
          J.block<3, 1>(0, 3 * k + c) = (np.row(i) - nm.row(i)).transpose() / (2 * h);
        }
      J.block<3, 3>(3, 0).setIdentity();
      const Eigen::Matrix3d A = J.block<3, 3>(0, 0), B = J.block<3, 3>(0, 3);
      OwnMap o;
      o.growth = Eigen::EigenSolver<Eigen::Matrix<double, 6, 6>>(J, false).eigenvalues().cwiseAbs().maxCoeff();
      o.a_v = -(B + Eigen::Matrix3d::Identity());
      o.a_x = A - 2 * Eigen::Matrix3d::Identity() - o.a_v;
      return o;
    };
    // SURFSUP_TRACK=i: particle i's track in both rollouts (frame, position, F, |x_b - x_a|).
    if (const char* tr = std::getenv("SURFSUP_TRACK")) {
      const Eigen::Index i = std::atoi(tr);
      const sdf::SdfPtr moved_surface = ev.surface_at(moved);
      for (std::size_t t = 0; t < std::min(a.frames.size(), b.frames.size()); ++t) {
        const Eigen::Vector3d pa = a.frames[t].row(i).transpose(), pb = b.frames[t].row(i).transpose();
        std::printf("track %zu: x %.6f %.6f %.6f  F %.6f | moved: F %.6f | |dx| %.3e\n", t, pa[0], pa[1], pa[2],
                    surface->eval(sdf::Vec3<double>(pa[0], pa[1], pa[2]), -1),
                    moved_surface->eval(sdf::Vec3<double>(pb[0], pb[1], pb[2]), -1), (pb - pa).norm());
      }
    }
    double last = 0;
    const std::size_t frames = std::min(a.frames.size(), b.frames.size());
    for (std::size_t t = 1; t < frames; ++t) {
      const model::Positions d = (b.frames[t] - a.frames[t]) / eps;
      Eigen::Index i = 0;
      const double s = d.rowwise().norm().maxCoeff(&i);
      const double speed = (a.frames[t].row(i) - a.frames[t - 1].row(i)).norm() / dt;
      const Eigen::Vector3d p = a.frames[t].row(i).transpose();
      const double F = surface->eval(sdf::Vec3<double>(p[0], p[1], p[2]), -1);
      int nb = 0;
      for (Eigen::Index j = 0; j < a.frames[t].rows(); ++j)
        nb += j != i && (a.frames[t].row(j) - a.frames[t].row(i)).norm() < R;
      const OwnMap off = own_map(sim_off, t, i), on = own_map(sim_on, t, i);
      std::printf("| %zu | %.3g | %lld | %.2f | %.4f | %d | %.3f | %.3f | %.3f |\n", t, s, static_cast<long long>(i), speed, F,
                  nb, last > 0 ? s / last : 0.0, off.growth, on.growth);
      // The surface's largest curvature at the particle (Hess F projected on the tangent plane) and
      // the step's acceleration along n (m per frame^2): a push a_n along a normal that turns by
      // kappa per metre gives a tangential a_n kappa per metre.
      const sdf::Points at = p.transpose();
      Eigen::VectorXd Fv;
      sdf::Points g, Hu;
      surface->values_and_gradients(at, Fv, g);
      const Eigen::Vector3d n = g.row(0).transpose().normalized();
      Eigen::Matrix3d H;
      for (int c = 0; c < 3; ++c) {
        surface->hessian_times(at, sdf::Points(Eigen::RowVector3d::Unit(c)), Hu);
        H.col(c) = Hu.row(0).transpose();
      }
      const Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - n * n.transpose();
      const double kappa =
          Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(P * (0.5 * (H + H.transpose())) * P).eigenvalues().maxCoeff();
      const Eigen::Vector3d acc = t + 1 < a.frames.size()
                                      ? Eigen::Vector3d((a.frames[t + 1] - 2 * a.frames[t] + a.frames[t - 1]).row(i).transpose())
                                      : Eigen::Vector3d::Zero();
      const Eigen::Matrix3d axt = P * (0.5 * (on.a_x + on.a_x.transpose())) * P;
      std::printf("    | n.a_v.n %.3f | n.a_x.n %.3f | tangential max eig a_x %.3f | kappa %.1f /m | a.n %.2e m/frame^2 | a.n kappa %.3f |\n",
                  n.dot(on.a_v * n), n.dot(on.a_x * n), Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(axt).eigenvalues().maxCoeff(),
                  kappa, acc.dot(n), acc.dot(n) * kappa);
      last = s;
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
