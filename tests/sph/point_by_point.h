#pragma once
// Test helpers: a neural SDF seen point by point, the same function without prefers_batches(), to
// compare the volume maps' batched paths with their point-wise ones, and a small neural SDF.
#include <memory>
#include <string>

#include "sdf/neural_sdf.h"
#include "sdf/sdf.h"

namespace surfsup::sph {

class PointByPoint final : public sdf::SdfNode<PointByPoint> {
 public:
  explicit PointByPoint(std::shared_ptr<sdf::NeuralSdf> n) : n_(std::move(n)) {}
  template <class T>
  T f(const sdf::Vec3<T>& p, int seed) const { return n_->f<T>(p, seed); }
  std::string type() const override { return "point_by_point"; }
  sdf::Exactness exactness() const override { return sdf::Exactness::kBound; }
  toml::table to_toml() const override { return {}; }
  sdf::Aabb bounds() const override { return n_->bounds(); }

 private:
  std::shared_ptr<sdf::NeuralSdf> n_;
};

// A small random SIREN with solid and fluid sides inside the maps' test box [-0.5, 0.5]^3, evaluated
// in double (the same values as the per-point path up to rounding).
inline std::shared_ptr<sdf::NeuralSdf> small_neural_sdf() {
  sdf::SirenNetwork net = sdf::SirenNetwork::random(16, 2, 4, 5.0, 5.0);
  net.scale = 0.3;
  net.b.back()[0] += 0.05;
  auto neural = std::make_shared<sdf::NeuralSdf>(net);
  neural->set_float_kernels(false);
  return neural;
}

}  // namespace surfsup::sph
