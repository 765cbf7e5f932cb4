#pragma once
// Constructive solid geometry over child SDFs (DESIGN.md, sdf/).
//   union        F = min_i F_i                     intersection  F = max_i F_i
//   difference   F = max(F_0, -F_1, ..., -F_n)     (the first child minus all others)
//   smooth_*     the same with the polynomial smooth minimum of blend radius k (a parameter):
//                smin_k(a, b) = mix(b, a, h) - k h (1 - h),  h = clamp(1/2 + (b - a)/(2k), 0, 1),
//                folded left over the children; smooth max(a, b) = -smin_k(-a, -b).
// All are bounds, not exact SDFs (exact outside a union of exact SDFs, a bound inside).
// Parameters: a smooth node's own "k", then each child's under "children.<i>." (or "<name>.").
#include <vector>

#include "sdf/sdf.h"

namespace surfsup::sdf {

enum class CsgOp { kUnion, kIntersection, kDifference };
const char* to_string(CsgOp op);

class Csg final : public SdfNode<Csg> {
 public:
  // Hard CSG; needs >= 2 children (throws Error otherwise).
  Csg(CsgOp op, std::vector<SdfPtr> children);
  // Smooth CSG with blend radius k > 0 (metres).
  Csg(CsgOp op, std::vector<SdfPtr> children, double k);

  CsgOp op() const { return op_; }
  bool smooth() const { return smooth_; }
  std::string type() const override;  // "union", ..., "smooth_union", ...
  Exactness exactness() const override { return Exactness::kBound; }
  toml::table to_toml() const override;
  // union: the children's boxes joined; intersection: intersected; difference: the first child's;
  // smooth variants grown by the blend radius k.
  Aabb bounds() const override;

  template <class T>
  T f(const Vec3<T>& p, int seed) const;

 private:
  CsgOp op_;
  bool smooth_;
};

}  // namespace surfsup::sdf
