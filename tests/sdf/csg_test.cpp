// CSG: union = min, intersection = max, difference = max(a, -b); smooth variants bound the hard
// ones by the blend radius and are smooth; parameters of children are addressable; derivatives
// vs finite differences.
#include <gtest/gtest.h>

#include "core/error.h"
#include "sdf/csg.h"
#include "sdf/primitives.h"
#include "sdf/transform.h"
#include "sdf_checks.h"

namespace surfsup::sdf {
namespace {

using testing::random_points;

SdfPtr moved(SdfPtr s, double x) {
  return std::make_shared<Transform>(std::move(s), Eigen::Vector3d(x, 0, 0), Eigen::Vector3d::UnitZ(), 0.0, 1.0);
}

struct Pair {
  SdfPtr a = moved(std::make_shared<Sphere>(0.3), -0.1);
  SdfPtr b = moved(std::make_shared<Box>(Eigen::Vector3d(0.4, 0.5, 0.3)), 0.15);
  Points p = random_points(500, Eigen::Vector3d::Constant(-0.6), Eigen::Vector3d::Constant(0.6), 31);
  Eigen::VectorXd fa, fb;
  Pair() {
    a->values(p, fa);
    b->values(p, fb);
  }
};

TEST(Csg, HardOperationsAreMinMaxAndDifference) {
  Pair s;
  Eigen::VectorXd u, in, d;
  Csg(CsgOp::kUnion, {s.a, s.b}).values(s.p, u);
  Csg(CsgOp::kIntersection, {s.a, s.b}).values(s.p, in);
  Csg(CsgOp::kDifference, {s.a, s.b}).values(s.p, d);
  for (int i = 0; i < s.p.rows(); ++i) {
    EXPECT_EQ(u(i), std::min(s.fa(i), s.fb(i)));
    EXPECT_EQ(in(i), std::max(s.fa(i), s.fb(i)));
    EXPECT_EQ(d(i), std::max(s.fa(i), -s.fb(i)));
  }
}

TEST(Csg, NaryUnionAndDifferenceFoldAllChildren) {
  Pair s;
  SdfPtr c = std::make_shared<Sphere>(0.1);
  Eigen::VectorXd fc, u, d;
  c->values(s.p, fc);
  Csg(CsgOp::kUnion, {s.a, s.b, c}).values(s.p, u);
  Csg(CsgOp::kDifference, {s.a, s.b, c}).values(s.p, d);
  for (int i = 0; i < s.p.rows(); ++i) {
    EXPECT_EQ(u(i), std::min({s.fa(i), s.fb(i), fc(i)}));
    EXPECT_EQ(d(i), std::max({s.fa(i), -s.fb(i), -fc(i)}));
  }
}

TEST(Csg, SmoothUnionIsWithinBlendOfHardUnionAndMatchesFarFromSeam) {
  Pair s;
  const double k = 0.05;
  Eigen::VectorXd su;
  Csg(CsgOp::kUnion, {s.a, s.b}, k).values(s.p, su);
  for (int i = 0; i < s.p.rows(); ++i) {
    const double hard = std::min(s.fa(i), s.fb(i));
    EXPECT_LE(su(i), hard + 1e-15);
    EXPECT_GE(su(i), hard - k / 4 - 1e-15);  // polynomial smin deviates by at most k/4
    if (std::abs(s.fa(i) - s.fb(i)) >= k) {
      EXPECT_NEAR(su(i), hard, 1e-15);
    }
  }
}

TEST(Csg, SmoothIntersectionAndDifferenceMirrorUnion) {
  Pair s;
  const double k = 0.04;
  Eigen::VectorXd si, sd;
  Csg(CsgOp::kIntersection, {s.a, s.b}, k).values(s.p, si);
  Csg(CsgOp::kDifference, {s.a, s.b}, k).values(s.p, sd);
  for (int i = 0; i < s.p.rows(); ++i) {
    const double hi = std::max(s.fa(i), s.fb(i)), hd = std::max(s.fa(i), -s.fb(i));
    EXPECT_GE(si(i), hi - 1e-15);
    EXPECT_LE(si(i), hi + k / 4 + 1e-15);
    EXPECT_GE(sd(i), hd - 1e-15);
    EXPECT_LE(sd(i), hd + k / 4 + 1e-15);
  }
}

TEST(Csg, ParametersOfChildrenAreNamedAndSeeded) {
  Pair s;
  Csg u(CsgOp::kUnion, {s.a, s.b}, 0.05);
  auto names = u.params();
  ASSERT_EQ(u.num_params(), 1 + (1 + 5) + (3 + 5));
  EXPECT_EQ(names[0].name, "k");
  EXPECT_EQ(names[1].name, "children.0.transform.translate_x");
  EXPECT_EQ(names[6].name, "children.0.radius");
  EXPECT_EQ(names[12].name, "children.1.size_x");
  s.b->set_name("block");
  EXPECT_EQ(u.params()[12].name, "block.size_x");
}

TEST(Csg, DerivativesMatchFiniteDifferences) {
  Pair s;
  const Eigen::Vector3d lo = Eigen::Vector3d::Constant(-0.6), hi = Eigen::Vector3d::Constant(0.6);
  testing::expect_derivatives_match_fd(Csg(CsgOp::kDifference, {s.a, s.b}), random_points(50, lo, hi, 32));
  testing::expect_derivatives_match_fd(Csg(CsgOp::kUnion, {s.a, s.b}, 0.08), random_points(50, lo, hi, 33));
  testing::expect_derivatives_match_fd(Csg(CsgOp::kIntersection, {s.a, s.b}, 0.08), random_points(50, lo, hi, 34));
}

TEST(Csg, NeedsTwoChildren) {
  EXPECT_THROW(Csg(CsgOp::kUnion, {std::make_shared<Sphere>(0.1)}), Error);
}

}  // namespace
}  // namespace surfsup::sdf
