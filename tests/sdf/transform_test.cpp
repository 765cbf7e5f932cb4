// Transforms: the transformed SDF at a transformed point equals the child's SDF at the original
// point (times the scale); exactness is preserved; derivatives (incl. transform parameters) vs
// finite differences.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <numbers>

#include "core/error.h"
#include "sdf/primitives.h"
#include "sdf/transform.h"
#include "sdf_checks.h"

namespace surfsup::sdf {
namespace {

using testing::random_points;

TEST(Transform, TransformedSdfOfTransformedPoint) {
  auto child = std::make_shared<Box>(Eigen::Vector3d(0.3, 0.2, 0.1));
  const Eigen::Vector3d t(0.5, -0.2, 0.3), axis = Eigen::Vector3d(1, 2, 3).normalized();
  const double angle = 0.7, s = 1.6;
  Transform tr(child, t, axis, angle, s);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(angle, axis).toRotationMatrix();
  Points x = random_points(300, Eigen::Vector3d::Constant(-0.4), Eigen::Vector3d::Constant(0.4), 41);
  Points y(x.rows(), 3);
  for (int i = 0; i < x.rows(); ++i) y.row(i) = (R * (s * x.row(i).transpose()) + t).transpose();
  Eigen::VectorXd fx, fy;
  child->values(x, fx);
  tr.values(y, fy);
  for (int i = 0; i < x.rows(); ++i) EXPECT_NEAR(fy(i), s * fx(i), 1e-12);
}

TEST(Transform, PreservesExactnessAndUnitGradient) {
  Transform tr(std::make_shared<Torus>(0.3, 0.1), Eigen::Vector3d(0.1, 0.2, 0.3), Eigen::Vector3d(0, 1, 1), 1.1, 0.7);
  EXPECT_EQ(tr.exactness(), Exactness::kExact);
  testing::expect_unit_gradient(tr, random_points(300, Eigen::Vector3d::Constant(-0.5), Eigen::Vector3d::Constant(0.8), 42));
}

TEST(Transform, DerivativesIncludingTransformParametersMatchFiniteDifferences) {
  Transform tr(std::make_shared<CappedCone>(0.4, 0.2, 0.05), Eigen::Vector3d(0.1, -0.1, 0.2), Eigen::Vector3d(1, 0, 1),
               0.4, 1.3);
  EXPECT_EQ(tr.num_params(), 5 + 3);
  EXPECT_EQ(tr.params()[4].name, "transform.scale");
  EXPECT_EQ(tr.params()[5].name, "height");
  testing::expect_derivatives_match_fd(tr, random_points(60, Eigen::Vector3d::Constant(-0.5), Eigen::Vector3d::Constant(0.7), 43));
}

TEST(Transform, RejectsZeroAxisAndNonPositiveScale) {
  auto c = std::make_shared<Sphere>(0.1);
  EXPECT_THROW(Transform(c, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), 0.0, 1.0), Error);
  EXPECT_THROW(Transform(c, Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ(), 0.0, -1.0), Error);
}

}  // namespace
}  // namespace surfsup::sdf

namespace surfsup::sdf {
namespace {

TEST(Transform, BoundsContainTheTransformedSolid) {
  Transform tr(std::make_shared<Box>(Eigen::Vector3d(0.3, 0.2, 0.1)), Eigen::Vector3d(0.2, 0.1, -0.1),
               Eigen::Vector3d(1, 1, 0), 0.8, 1.5);
  const Aabb b = tr.bounds();
  Points p = testing::random_points(20000, Eigen::Vector3d::Constant(-0.6), Eigen::Vector3d::Constant(0.6), 44);
  Eigen::VectorXd F;
  tr.values(p, F);
  int inside = 0;
  for (int i = 0; i < p.rows(); ++i)
    if (F(i) < 0) {
      ++inside;
      const Eigen::Vector3d x = p.row(i).transpose();
      EXPECT_TRUE((x.array() >= b.lo.array()).all() && (x.array() <= b.hi.array()).all()) << x.transpose();
    }
  EXPECT_GT(inside, 50);
}

}  // namespace
}  // namespace surfsup::sdf
