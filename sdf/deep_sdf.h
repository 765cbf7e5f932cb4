#pragma once
// DeepSdfFamily: a learned family of shapes, f(x, z), as the DeepSDF auto-decoder (Park et al.
// 2019) learns it from the shapes of sdf/shape_samples.h, with the sine activations of SIREN
// (sdf/neural_sdf.h) so that every shape it decodes has the exact, smooth derivatives the adjoint
// needs. In the family's normalised frame x = (p - centre) / scale:
//   h_1 = sin(omega_1 (W_1 x + W_z z + b_1))       W_1: width x 3, W_z: width x code_dim
//   h_k = sin(omega (W_k h_{k-1} + b_k)),  k = 2..depth
//   f(x, z) = W_out h_depth + b_out;  F(p) = scale f(x, z) (outside the box as NeuralSdf)
// For a fixed code z the family is a SIREN with first bias b_1 + W_z z: decode(z) returns it, so a
// decoded shape is a NeuralSdf (values, gradients, Hessian products, meshes, pictures).
//
// Files (HDF5, schema "surfsup.deep_sdf" version 1): the network as a neural SDF file writes it
// (root attributes and groups layer_1 .. layer_<depth + 1>), plus a dataset Wz (width x code_dim),
// codes (shapes x code_dim, float64), a string dataset names (one training shape per line) and
// root attributes code_dim, code_sigma (the standard deviation of the training codes' entries: the
// prior a design problem puts on the code), family (its name).
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "sdf/neural_sdf.h"

namespace surfsup::sdf {

struct DeepSdfFamily {
  inline static const char* const kSchema = "surfsup.deep_sdf";
  static constexpr int kSchemaVersion = 1;

  std::string family;
  SirenNetwork net;        // W[0] acts on x (width x 3); b[0] is b_1 without the code's part
  Eigen::MatrixXd Wz;      // width x code_dim
  Eigen::MatrixXd codes;   // one row per training shape
  std::vector<std::string> names;
  double code_sigma = 0;

  int code_dim() const { return static_cast<int>(Wz.cols()); }
  // Throws Error naming what is inconsistent (the network's check, Wz's rows, the codes' width,
  // one name per code, non-finite values, code_sigma < 0).
  void check() const;
  // The shape of code z (code_dim entries; Error otherwise) as a SIREN.
  SirenNetwork decode(const Eigen::VectorXd& z) const;
  // The code of a training shape; Error naming the shape and listing a few names if unknown.
  Eigen::VectorXd code_of(const std::string& name) const;
  // Indices of the k training codes nearest to z (Euclidean), nearest first, with their distances.
  std::vector<std::pair<int, double>> nearest(const Eigen::VectorXd& z, int k) const;

  void save(const std::filesystem::path& path) const;
  // Writes the family into a created file's root (save() and the fitter's state files share it);
  // the caller commits.
  void write_to(io::H5File& file) const;
  static DeepSdfFamily load(const std::filesystem::path& path);
};

}  // namespace surfsup::sdf
