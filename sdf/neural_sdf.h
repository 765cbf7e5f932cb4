#pragma once
// NeuralSdf: a signed distance function represented by a multilayer perceptron with sine
// activations (SIREN, Sitzmann et al. 2020), as `surfsup fit-sdf` fits it to a mesh
// (DESIGN.md, sdf/: neural SDFs).
//
// The network works in the mesh's normalised frame x = (p - centre) / scale, inside the box
// B = [-1, 1]^3 (in metres: centre +- scale):
//   h_0 = x
//   h_k = sin(omega_k (W_k h_{k-1} + b_k)),  k = 1..depth   (W_1: width x 3, others width x width;
//                                                           omega_1 = first_omega, else hidden_omega)
//   f(x) = W_out h_depth + b_out                             (W_out: 1 x width)
//   F(p) = scale * f(x)  inside B;  outside, F(p) = F(q) + |p - q| with q = clamp(p, B), so F
//   stays continuous and grows away from the box wherever the network is positive on its faces.
// Derivatives are exact: grad F and H u by forward mode through the layers (one tangent per input
// axis, and their directional derivatives along u). The batched methods evaluate whole blocks of
// points as GEMMs (in float by default, in double with set_float_kernels(false)); the per-point Jet
// evaluation (SdfNode) gives the same values at much higher cost per point and is what a
// Transform or Csg parent calls. No design parameters (the weights are fixed). Exactness::kBound.
//
// Files (HDF5, schema "surfsup.neural_sdf" version 1): root attributes width, depth (int32),
// first_omega, hidden_omega, scale (float64), centre (float64 [3]), source (string, what it was
// fitted to, may be empty), optionally solid_min / solid_max (float64 [3], the mesh's bounding box); groups layer_1 .. layer_<depth + 1> (the last is the output layer),
// each with datasets W (rows x cols, float64) and b (rows). In TOML: { type = "neural", file = "x.h5" }.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "sdf/sdf.h"

namespace surfsup::io {
class H5File;
}

namespace surfsup::sdf {

struct SirenNetwork {
  double first_omega = 30.0, hidden_omega = 30.0;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();  // m
  double scale = 1.0;                                 // m, > 0
  std::vector<Eigen::MatrixXd> W;  // depth + 1 layers: width x 3, (width x width) ..., 1 x width
  std::vector<Eigen::VectorXd> b;  // their biases: width, ..., 1
  std::string source;              // e.g. the mesh file it was fitted to
  // A box known to hold the solid {F < 0} (the fitted mesh's bounding box), tighter than the
  // network's box (to the fit's accuracy); unbounded if unknown (then bounds() is the network's box).
  Aabb solid;

  int depth() const { return static_cast<int>(W.size()) - 1; }
  int width() const { return W.empty() ? 0 : static_cast<int>(W[0].rows()); }
  // Throws Error naming the layer if shapes are inconsistent, a value is not finite, depth < 1,
  // width < 1, the omegas or the scale are not positive.
  void check() const;
  // Sitzmann et al.'s initialisation: W_1 ~ U(-1/3, 1/3), hidden and output W ~ U(-c, c) with
  // c = sqrt(6 / width) / hidden_omega, biases ~ U(-1/sqrt(fan_in), 1/sqrt(fan_in)); seeded.
  static SirenNetwork random(int width, int depth, std::uint64_t seed, double first_omega = 30.0,
                             double hidden_omega = 30.0);
};

class NeuralSdf : public SdfNode<NeuralSdf> {
 public:
  inline static const char* const kSchema = "surfsup.neural_sdf";
  static constexpr int kSchemaVersion = 1;

  // Throws Error if the network is malformed (SirenNetwork::check). `file`: where it is stored.
  explicit NeuralSdf(SirenNetwork net, std::string file = "");

  // Writes the network (atomically) and records `path` as this SDF's file.
  void save(const std::filesystem::path& path);
  // Writes the network's attributes and layer groups into a created file's root (save() and the
  // fitter's state files share it); the caller commits.
  void write_to(io::H5File& file) const;
  // Reads a network written by save(). Throws Error naming the file and what is wrong.
  static std::shared_ptr<NeuralSdf> load(const std::filesystem::path& path);
  // The network's attributes and layer groups from an open file's root, as write_to wrote them
  // (load() and the DeepSDF family's files share it). Throws Error saying what is wrong.
  static SirenNetwork read_from(const io::H5File& file);

  template <class T>
  T f(const Vec3<T>& p, int seed) const;

  std::string type() const override { return "neural"; }
  Exactness exactness() const override { return Exactness::kBound; }
  // { type = "neural", file = "<path>" } (+ name). Throws Error if it was never saved or loaded.
  toml::table to_toml() const override;
  // The solid's box if the file records one (SirenNetwork::solid), else the network's box B (the
  // solid is assumed inside it: F > 0 on B's faces after a fit).
  Aabb bounds() const override;
  bool prefers_batches() const override { return true; }

  // Batched overrides (same contracts as Sdf): blocks of points through the layers as GEMMs.
  void values(const Points& p, Eigen::VectorXd& F) const override;
  void values_and_gradients(const Points& p, Eigen::VectorXd& F, Points& grad) const override;
  void hessian_times(const Points& p, const Points& u, Points& Hu) const override;
  void vjp(const Points& p, const Eigen::VectorXd& dL_dF, const Points& dL_dgrad, Points* dL_dp,
           Eigen::VectorXd* dL_dtheta, const std::vector<int>& which = {}) const override;

  // Float kernels in the batched methods (the default): vectorised sines and cosines and float
  // GEMMs, about 20x faster than double (results/bench/neural_sdf.md), values within about 1e-6
  // relative of double. Gradient checks against finite differences switch to double.
  void set_float_kernels(bool on) { float_kernels_ = on; }
  bool float_kernels() const { return float_kernels_; }

  const SirenNetwork& network() const { return net_; }
  const std::string& file() const { return file_; }

 private:
  // F, grad F and (if u) H u at every point, batched; grad and Hu may be null.
  void batched(const Points& p, const Points* u, Eigen::VectorXd& F, Points* grad, Points* Hu) const;

  SirenNetwork net_;
  std::vector<Eigen::MatrixXf> Wf_;  // float copies for the float kernels
  std::vector<Eigen::VectorXf> bf_;
  std::string file_;
  bool float_kernels_ = true;
};

// The network at p in the scalar type T: scale f(x) inside the box, F(q) + |p - q| outside (q = p
// clamped to it). `first_extra` (width entries, may be null) is added to the first layer's
// pre-activations: a DeepSDF code's W_z z (sdf/deep_sdf_shape.h), in T so that it may carry a
// parameter's derivative.
template <class T>
T siren_value(const SirenNetwork& net, const Vec3<T>& p, const std::vector<T>* first_extra) {
  using std::sin;
  const double inv_s = 1.0 / net.scale;
  Vec3<T> x;
  T out2 = cst<T>(0.0);
  for (int k = 0; k < 3; ++k) {
    const T q = clamp(p(k), net.centre(k) - net.scale, net.centre(k) + net.scale);
    const T d = p(k) - q;
    out2 += d * d;
    x(k) = (q - cst<T>(net.centre(k))) * cst<T>(inv_s);
  }
  std::vector<T> h(x.data(), x.data() + 3), next;
  for (int l = 0; l < net.depth(); ++l) {
    const Eigen::MatrixXd& W = net.W[static_cast<std::size_t>(l)];
    const Eigen::VectorXd& b = net.b[static_cast<std::size_t>(l)];
    const double omega = l == 0 ? net.first_omega : net.hidden_omega;
    next.assign(static_cast<std::size_t>(W.rows()), cst<T>(0.0));
    for (Eigen::Index j = 0; j < W.rows(); ++j) {
      T a = cst<T>(b[j]);
      for (Eigen::Index i = 0; i < W.cols(); ++i) a += cst<T>(W(j, i)) * h[static_cast<std::size_t>(i)];
      if (l == 0 && first_extra) a += (*first_extra)[static_cast<std::size_t>(j)];
      next[static_cast<std::size_t>(j)] = sin(cst<T>(omega) * a);
    }
    h.swap(next);
  }
  const Eigen::MatrixXd& Wo = net.W.back();
  T out = cst<T>(net.b.back()[0]);
  for (Eigen::Index i = 0; i < Wo.cols(); ++i) out += cst<T>(Wo(0, i)) * h[static_cast<std::size_t>(i)];
  return cst<T>(net.scale) * out + safe_sqrt(out2);
}

template <class T>
T NeuralSdf::f(const Vec3<T>& p, int /*seed*/) const {
  return siren_value<T>(net_, p, nullptr);
}

}  // namespace surfsup::sdf
