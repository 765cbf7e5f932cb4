// Free fall, one step against a rollout (issue "Learned simulator v2", item 3): over the free-fall
// window of each scene of a dataset split (model/free_fall_window.h), the centre-of-mass
// acceleration along g of
//   one-step: the model's prediction from the truth's own history at every frame of the window
//             (teacher forcing, no noise), and the same with the training's random-walk noise;
//   rollout:  the model's own rollout from the first K + 1 frames (what `evaluate` reports);
// in g. One step right but the rollout wrong means the rollout leaves the data (its own errors
// feed back); one step wrong means the model has not learned the step. SURFSUP models only.
// Build (after scripts/setup) and run from the repository root:
//   g++ -O2 -march=native -std=c++20 -fopenmp -I. -Ibuild/core/generated -I/usr/include/eigen3 -I/usr/include/hdf5/serial scripts/analysis/free_fall_one_step.cpp -o /tmp/ff1 build/model/libsurfsup_model.a build/sph/libsurfsup_sph.a build/sdf/libsurfsup_sdf.a build/io/libsurfsup_io.a build/ad/libsurfsup_ad.a build/core/libsurfsup_core.a -L/usr/lib/x86_64-linux-gnu/hdf5/serial -lhdf5 -lfmt -lpng -lz -ltomlplusplus -lglog -lceres
//   /tmp/ff1 MODEL.h5 data/primshapes train 8 [noise_std]
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include "model/checkpoint.h"
#include "model/free_fall_window.h"
#include "model/rollout.h"
#include "model/simulator.h"
#include "sph/trajectory.h"

using namespace surfsup;
using model::Positions;

namespace {

Positions frame(const sph::Trajectory& t, int f) {
  Positions p(t.num_particles(), 3);
  for (int i = 0; i < t.num_particles(); ++i) p.row(i) = t.position(f, i).transpose();
  return p;
}

double com_along(const Positions& a, const Eigen::Vector3d& g) { return a.colwise().mean().dot(g) / g.squaredNorm(); }

}  // namespace

int main(int argc, char** argv) {
  if (argc < 5) {
    std::fprintf(stderr, "usage: %s MODEL.h5 DATASET_DIR SPLIT SCENES [noise_std]\n", argv[0]);
    return 2;
  }
  const model::Model<float> m = model::load_model(argv[1]);
  const std::string dir = argv[2], split = argv[3];
  const int scenes = std::atoi(argv[4]);
  const double sigma = argc > 5 ? std::atof(argv[5]) : 1e-4;
  const int K = m.config().features.num_velocities;
  const double R = m.config().features.radius;
  std::mt19937_64 rng(7);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::printf("scene  window  truth  one-step  one-step+noise  const-velocity-history  rollout   (g; one-step: mean over the window's frames)\n");
  double sum1 = 0, sumn = 0, sumr = 0, sumc = 0;
  int counted = 0;
  for (int s = 0; s < scenes; ++s) {
    char name[32];
    std::snprintf(name, sizeof name, "%05d.h5", s);
    const sph::Trajectory tr = sph::read_trajectory(dir + "/" + split + "/" + name);
    const auto surface = tr.surface();
    const Eigen::Vector3d g = tr.settings.gravity * (m.config().dt * m.config().dt);
    std::vector<Positions> truth;
    for (int f = K; f < tr.num_frames(); ++f) truth.push_back(frame(tr, f));
    const int last = model::free_fall_window_end(truth, surface.get(), tr.container_min, tr.container_max, R);
    if (last < 10) continue;
    model::Simulator<float> sim(m, surface.get());
    double one = 0, noisy = 0, constv = 0;
    Positions next;
    for (int t = 0; t < last; ++t) {  // predict rollout frame t + 1 from truth frames t - K .. t
      std::vector<Positions> hist;
      for (int k = 0; k <= K; ++k) hist.push_back(frame(tr, t + k));
      sim.step(hist, next);
      one += com_along(next - 2 * hist[K] + hist[K - 1], g);
      // Random-walk noise as training draws it: increments of std sigma / sqrt(K), oldest frame 0.
      Positions n = Positions::Zero(next.rows(), 3), dn = n;
      std::vector<Positions> noisy_hist = hist;
      for (int k = 1; k <= K; ++k) {
        for (Eigen::Index i = 0; i < dn.rows(); ++i)
          for (int d = 0; d < 3; ++d) dn(i, d) += sigma / std::sqrt(double(K)) * normal(rng);
        n += dn;
        noisy_hist[k] += n;
      }
      sim.step(noisy_hist, next);
      noisy += com_along(next - 2 * noisy_hist[K] + noisy_hist[K - 1], g);
      // The same current position and velocity, but a history without acceleration: how much of
      // the prediction comes from the acceleration the history shows?
      std::vector<Positions> cv_hist = hist;
      const Positions v = hist[K] - hist[K - 1];
      for (int k = 0; k < K; ++k) cv_hist[k] = hist[K] - (K - k) * v;
      sim.step(cv_hist, next);
      constv += com_along(next - 2 * cv_hist[K] + cv_hist[K - 1], g);
    }
    constv /= last;
    one /= last;
    noisy /= last;
    std::vector<Positions> hist(truth.begin(), truth.begin() + 1);
    for (int k = 0; k < K; ++k) hist.insert(hist.begin() + k, frame(tr, k));
    const auto r = model::rollout<float>(m, surface.get(), hist, last);
    const double ra = r.steps_run() >= last ? model::com_acceleration_along_g(r.frames, last, g) : NAN;
    const double ta = model::com_acceleration_along_g(truth, last, g);
    std::printf("%5d  %6d  %5.3f  %8.3f  %14.3f  %22.3f  %7.3f\n", s, last, ta, one, noisy, constv, ra);
    sumc += constv;
    sum1 += one;
    sumn += noisy;
    sumr += ra;
    ++counted;
  }
  if (counted) std::printf("mean over %d scenes: one-step %.3f, one-step+noise %.3f, const-velocity history %.3f, rollout %.3f\n",
                           counted, sum1 / counted, sumn / counted, sumc / counted, sumr / counted);
}
