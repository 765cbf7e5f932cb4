#pragma once
// Test helper: a neural SDF seen point by point, the same function without prefers_batches(), to
// compare the volume maps' batched paths with their point-wise ones.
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

}  // namespace surfsup::sph
