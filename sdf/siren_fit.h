#pragma once
// Fitting a SIREN (sdf/neural_sdf.h) to a triangle mesh: `surfsup fit-sdf` (DESIGN.md, sdf/).
//
// Frame: the network's box is centred on the mesh's bounding box, half-width (1 + padding) x half
// its longest side; x = (p - centre) / scale.
// Samples (drawn once, deterministic for the seed):
//   surface  points uniform by area with their face normals (sdf/surface_sampling.h)
//   near     surface points moved by N(0, sigma^2) per axis, half with sigma = near_sigma and half
//            with 10 near_sigma (metres)
//   volume   uniform in the box
// Targets: the signed distance of near and volume points: exact distance to the mesh
// (sdf/mesh_distance.h) with its sign from angle-weighted pseudo-normals for a closed, oriented
// mesh, and from the generalised winding number (sdf/winding_number.h, inside where w > 1/2) for
// an open or multi-part one.
// Loss on a batch (x units, f = F / scale, g = grad F), the mean of each term over its points:
//   w_sdf     |f - d / scale|                     near and volume points
//   w_surface |f|                                 surface points
//   w_normal  1 - g . n / |g|                     surface points
//   w_eikonal (|g| - 1)^2                         every point
// Gradients by reverse-over-forward through the layers (the tangents of grad F are part of the
// forward pass), Adam (ad/adam.h) with the GNS learning-rate schedule. Each step's batch is drawn
// by an RNG seeded by (seed, step), so a resumed fit retraces an uninterrupted one bitwise.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

#include <Eigen/Core>

#include "ad/adam.h"
#include "io/mesh.h"
#include "sdf/neural_sdf.h"

namespace surfsup::sdf {

class MeshDistance;

struct SirenFitSettings {
  int width = 64, depth = 3;
  double first_omega = 30.0, hidden_omega = 30.0;
  int steps = 3000;
  int batch = 4096;  // points per step: a quarter each surface and volume, half near
  int surface_samples = 100000, near_samples = 200000, volume_samples = 50000;
  double near_sigma = 0.005;  // m
  double padding = 0.1;       // of the half longest side
  double w_sdf = 1.0, w_surface = 1.0, w_normal = 0.05, w_eikonal = 0.05;
  double lr_initial = 1e-4, lr_final = 1e-5, lr_decay = 0.1;  // decay over `steps`
  std::uint64_t seed = 1;
  // Throws Error naming the field.
  void validate() const;
};

struct SirenFitReport {
  int points = 0;               // held-out near points within band of the surface
  double band = 0.05;           // m
  double mean_abs_error = 0;    // m, |F - d| over those points
  double p95_abs_error = 0;     // m
  double mean_normal_deg = 0;   // angle between grad F and the face normal at held-out surface points
  double p95_normal_deg = 0;
  double mean_grad_norm_error = 0;  // | |grad F| - 1 | within the band
  double max_grad_norm_error = 0;
  bool closed = true;           // the mesh was closed (sign from pseudo-normals) or not (winding numbers)
};

class SirenFitter {
 public:
  // Samples the mesh and computes the targets. Throws Error for a bad mesh (no faces, non-finite
  // vertices, face indices out of range) or bad settings.
  SirenFitter(const io::TriangleMesh& mesh, const SirenFitSettings& settings, std::string source = "");

  // One Adam step; returns the batch loss before the update.
  double step();
  int steps_done() const { return static_cast<int>(adam_.steps()); }
  // Whether the mesh was closed (target signs from pseudo-normals) or not (winding numbers).
  bool closed() const { return closed_; }
  const SirenFitSettings& settings() const { return settings_; }

  // The network now (double weights).
  NeuralSdf network() const;
  // Network and optimiser state in one file (a NeuralSdf file with a group fit_state), atomically;
  // resume() reads it back. Error if the file's settings differ from this fitter's.
  void save(const std::filesystem::path& path) const;
  void resume(const std::filesystem::path& path);

  // Errors against the mesh on fresh samples (seeded apart from the training ones).
  SirenFitReport report(int samples = 20000, double band = 0.05) const;

  // The loss of a batch and its gradient with respect to the flat parameter vector, in double
  // (for tests: central differences in double). `params` in flat order (layer by layer, W
  // column-major then b).
  double loss_and_gradient(const Eigen::VectorXd& params, const Points& near_p, const Eigen::VectorXd& near_d,
                           const Points& surf_p, const Points& surf_n, Eigen::VectorXd* grad) const;
  Eigen::VectorXd flat_params() const;

 private:
  SirenFitSettings settings_;
  std::string source_;
  io::TriangleMesh mesh_;
  std::shared_ptr<const MeshDistance> distance_;  // built once: the targets and the report's
  bool closed_ = true;
  Eigen::Vector3d centre_;
  double scale_ = 1;
  Points surf_p_, surf_n_, dist_p_;  // samples in metres
  Eigen::VectorXd dist_d_;            // signed distances of dist_p_ (near then volume)
  int near_count_ = 0;
  Eigen::VectorXf params_;
  ad::Adam adam_;
  // The step's per-chunk loss buffers (siren_fit.cpp), reused between steps. They hold no state
  // between steps, but copies of a fitter share them: do not step two copies at once.
  std::shared_ptr<void> workspace_;
};

}  // namespace surfsup::sdf
