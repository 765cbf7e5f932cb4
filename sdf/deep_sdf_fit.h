#pragma once
// Training a DeepSDF shape family (sdf/deep_sdf.h) on sampled shapes (sdf/shape_samples.h): the
// auto-decoder of Park et al. 2019, sec. 4 — network weights and one latent code per shape
// optimised together, with their clamped L1 loss and code regulariser:
//   L = (1 / B) sum_points | clamp(f(x, z_s), d) - clamp(t, d) | + code_reg (1 / S) sum_shapes |z_s|^2
// over a batch of S shapes with B points in all (points_per_shape from each shape's near, volume
// and domain samples), in the family's normalised units (f and t = sdf / scale; d = clamp / scale).
// The frame is the shapes' common box: the cube their domain points were drawn in
// (ShapeSamples::domain, the same for every shape), else the cube around the shapes' boxes
// (family_cube with `padding`); centre its middle, scale half its longest side. Codes start from
// N(0, code_init_std^2). Adam (ad/adam.h) on weights and codes with the GNS schedule. The batch of step k is drawn by an RNG seeded by (seed, k), and the
// shapes of a batch are evaluated in parallel and summed in order: a resumed fit retraces an
// uninterrupted one bitwise, for any thread count.
//
// Held-out shapes are reconstructed by test-time optimisation of a code alone (reconstruct_code):
// the weights fixed, the same loss on the shape's samples, from the zero code.
#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "ad/adam.h"
#include "sdf/deep_sdf.h"
#include "sdf/shape_samples.h"

namespace surfsup::sdf {

struct DeepSdfFitSettings {
  int width = 128, depth = 4, code_dim = 32;
  double first_omega = 30.0, hidden_omega = 30.0;
  int steps = 20000;
  int shapes_per_batch = 8, points_per_shape = 1024;
  double clamp = 0.1;          // m
  double code_reg = 1e-4;
  double code_init_std = 0.01;
  double padding = 0.1;        // of the half longest side; samples with a domain bring their own box
  double lr_initial = 5e-4, lr_final = 1e-5, lr_decay = 0.1;  // decay over `steps`
  std::uint64_t seed = 1;
  // Throws Error naming the field.
  void validate() const;
  std::string to_string() const;
};

class DeepSdfFitter {
 public:
  // Throws Error for no shapes, a shape without samples, or bad settings.
  DeepSdfFitter(std::vector<ShapeSamples> shapes, const DeepSdfFitSettings& settings, std::string family);

  // One Adam step; returns the batch loss before the update.
  double step();
  int steps_done() const { return static_cast<int>(adam_.steps()); }
  const DeepSdfFitSettings& settings() const { return settings_; }
  int num_shapes() const { return static_cast<int>(shapes_.size()); }

  // The family now; code_sigma is the standard deviation of the codes' entries.
  DeepSdfFamily family() const;
  // The family and the optimiser's state in one file (a family file with a group fit_state),
  // atomically; resume() reads it back. Error if the file's settings or shapes differ.
  void save(const std::filesystem::path& path) const;
  void resume(const std::filesystem::path& path);

  // The loss curve, kept with the state so that a resumed run's curve starts at step 0: points
  // (step, mean batch loss) as the caller records them; save() writes them (fit_state/curve,
  // K x 2), resume() reads them back (none in files written before the curve was kept).
  void record_curve(double step, double loss) { curve_.push_back({step, loss}); }
  const std::vector<std::array<double, 2>>& curve() const { return curve_; }

  // The loss over the given points and its gradient with respect to the flat parameters (all
  // layers' W column-major then b, then Wz column-major, then the codes, shape after shape), in
  // double, for tests against central differences. shape[i] is point i's shape; x in metres.
  double loss_and_gradient(const Eigen::VectorXd& params, const Points& x, const std::vector<int>& shape,
                           const Eigen::VectorXd& sdf, Eigen::VectorXd* grad) const;
  Eigen::VectorXd flat_params() const { return params_.cast<double>(); }

 private:
  DeepSdfFitSettings settings_;
  std::string family_;
  std::vector<ShapeSamples> shapes_;
  Eigen::Vector3d centre_ = Eigen::Vector3d::Zero();
  double scale_ = 1;
  Eigen::VectorXf params_;
  ad::Adam adam_;
  std::vector<std::array<double, 2>> curve_;
};

// A code for `samples` with the family's weights fixed: `steps` Adam steps (learning rate lr) of
// the fit's loss on batches of `points` samples, from the zero code. Returns the code; *loss (may
// be null) gets the loss over all the shape's samples at the end.
Eigen::VectorXd reconstruct_code(const DeepSdfFamily& family, const ShapeSamples& samples, int steps, double lr,
                                 int points, double clamp, double code_reg, std::uint64_t seed, double* loss);

}  // namespace surfsup::sdf
