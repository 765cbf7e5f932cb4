// Analytic primitives: value vs an independent closed form, sign, unit gradient where exact, and
// every derivative (grad F, H u, dF/dtheta, u . d grad F/dtheta) vs central finite differences.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "core/error.h"
#include "sdf/primitives.h"
#include "sdf_checks.h"

namespace surfsup::sdf {
namespace {

using testing::expect_derivatives_match_fd;
using testing::expect_unit_gradient;
using testing::random_points;

// ---- independent references (distances in the meridian half-plane (rho, z)) -------------------
double seg_dist(double px, double pz, double ax, double az, double bx, double bz) {
  const double dx = bx - ax, dz = bz - az;
  double t = ((px - ax) * dx + (pz - az) * dz) / (dx * dx + dz * dz);
  t = std::clamp(t, 0.0, 1.0);
  return std::hypot(px - ax - t * dx, pz - az - t * dz);
}
double ref_box(const Eigen::Vector3d& p, const Eigen::Vector3d& h) {
  Eigen::Vector3d q = p.cwiseAbs() - h;
  if ((q.array() <= 0).all()) return q.maxCoeff();
  return q.cwiseMax(0.0).norm();
}
double ref_capped_cone(const Eigen::Vector3d& p, double hh, double rb, double rt) {
  const double rho = std::hypot(p.x(), p.y()), z = p.z();
  double d = std::min({seg_dist(rho, z, 0, -hh, rb, -hh), seg_dist(rho, z, rb, -hh, rt, hh),
                       seg_dist(rho, z, rt, hh, 0, hh)});
  const bool inside = std::abs(z) < hh && rho < rb + (rt - rb) * (z + hh) / (2 * hh);
  return inside ? -d : d;
}
// Exact SDF of the funnel's meridian quadrilateral (r2,-H/2) (R,-H/2) (R,H/2) (r1,H/2).
double ref_funnel_exact(const Eigen::Vector3d& p, double R, double H, double r1, double r2) {
  const double rho = std::hypot(p.x(), p.y()), z = p.z(), hh = H / 2;
  double d = std::min({seg_dist(rho, z, r2, -hh, R, -hh), seg_dist(rho, z, R, -hh, R, hh),
                       seg_dist(rho, z, R, hh, r1, hh), seg_dist(rho, z, r1, hh, r2, -hh)});
  const bool inside = std::abs(z) < hh && rho < R && rho > r2 + (r1 - r2) * (z + hh) / H;
  return inside ? -d : d;
}

template <class F>
void expect_values(const Sdf& s, const Points& p, F ref, double tol = 1e-12) {
  Eigen::VectorXd v;
  s.values(p, v);
  int inside = 0;
  for (int i = 0; i < p.rows(); ++i) {
    const double want = ref(Eigen::Vector3d(p.row(i).transpose()));
    EXPECT_NEAR(v(i), want, tol) << s.type() << " at " << p.row(i);
    EXPECT_EQ(v(i) < 0, want < 0) << "sign at " << p.row(i);
    inside += v(i) < 0;
  }
  // The sample must exercise both signs.
  EXPECT_GT(inside, 0);
  EXPECT_LT(inside, p.rows());
}

const Eigen::Vector3d kLo(-0.6, -0.6, -0.6), kHi(0.6, 0.6, 0.6);

TEST(Sphere, ValueSignGradientDerivatives) {
  Sphere s(0.3);
  Points p = random_points(400, kLo, kHi, 1);
  expect_values(s, p, [](const Eigen::Vector3d& x) { return x.norm() - 0.3; });
  expect_unit_gradient(s, p);
  expect_derivatives_match_fd(s, random_points(60, kLo, kHi, 2));
}

TEST(Box, ValueSignGradientDerivatives) {
  Box s(Eigen::Vector3d(0.4, 0.3, 0.6));
  Points p = random_points(400, kLo, kHi, 3);
  expect_values(s, p, [](const Eigen::Vector3d& x) { return ref_box(x, Eigen::Vector3d(0.2, 0.15, 0.3)); });
  expect_unit_gradient(s, p);
  expect_derivatives_match_fd(s, random_points(60, kLo, kHi, 4));
}

TEST(Cylinder, ValueSignGradientDerivatives) {
  Cylinder s(0.25, 0.5);
  Points p = random_points(400, kLo, kHi, 5);
  expect_values(s, p, [](const Eigen::Vector3d& x) { return ref_capped_cone(x, 0.25, 0.25, 0.25); });
  expect_unit_gradient(s, p);
  expect_derivatives_match_fd(s, random_points(60, kLo, kHi, 6));
}

TEST(Cone, ValueSignGradientDerivatives) {
  Cone s(0.3, 0.5);
  Points p = random_points(400, kLo, kHi, 7);
  expect_values(s, p, [](const Eigen::Vector3d& x) { return ref_capped_cone(x, 0.25, 0.3, 0.0); });
  expect_unit_gradient(s, p);
  expect_derivatives_match_fd(s, random_points(60, kLo, kHi, 8));
}

TEST(CappedCone, ValueSignGradientDerivatives) {
  for (auto [rb, rt] : {std::pair{0.1, 0.35}, std::pair{0.4, 0.15}}) {
    CappedCone s(0.6, rb, rt);
    Points p = random_points(400, kLo, kHi, 9);
    expect_values(s, p, [&](const Eigen::Vector3d& x) { return ref_capped_cone(x, 0.3, rb, rt); });
    expect_unit_gradient(s, p);
    expect_derivatives_match_fd(s, random_points(60, kLo, kHi, 10));
  }
}

TEST(Torus, ValueSignGradientDerivatives) {
  Torus s(0.35, 0.1);
  Points p = random_points(400, kLo, kHi, 11);
  expect_values(s, p, [](const Eigen::Vector3d& x) {
    Eigen::Vector3d c(x.x(), x.y(), 0.0);
    c = 0.35 * c.normalized();
    return (x - c).norm() - 0.1;
  });
  expect_unit_gradient(s, p);
  expect_derivatives_match_fd(s, random_points(60, kLo, kHi, 12));
}

TEST(Plane, ValueSignGradientDerivatives) {
  Plane s(Eigen::Vector3d(1.0, -2.0, 2.0), 0.1);
  Points p = random_points(400, kLo, kHi, 13);
  expect_values(s, p, [](const Eigen::Vector3d& x) { return Eigen::Vector3d(1, -2, 2).normalized().dot(x) - 0.1; });
  expect_unit_gradient(s, p);
  expect_derivatives_match_fd(s, random_points(60, kLo, kHi, 14));
}

TEST(Bowl, ValueSignGradientDerivatives) {
  const double r = 0.4, h = 0.1, t = 0.03;
  Bowl s(r, h, t);
  const double w = std::sqrt(r * r - h * h), rim_angle = std::atan2(h, w);
  Points p = random_points(600, kLo, kHi, 15);
  expect_values(s, p, [&](const Eigen::Vector3d& x) {
    const double rho = std::hypot(x.x(), x.y());
    const double d = std::atan2(x.z(), rho) <= rim_angle ? std::abs(x.norm() - r) : std::hypot(rho - w, x.z() - h);
    return d - t;
  });
  expect_unit_gradient(s, p);
  expect_derivatives_match_fd(s, random_points(60, kLo, kHi, 16));
}

TEST(Container, ValueSignGradientDerivatives) {
  Container s(Eigen::Vector3d(-0.5, -0.4, -0.3), Eigen::Vector3d(0.5, 0.4, 0.3));
  Points p = random_points(400, kLo, kHi, 17);
  expect_values(s, p, [](const Eigen::Vector3d& x) { return -ref_box(x, Eigen::Vector3d(0.5, 0.4, 0.3)); });
  expect_unit_gradient(s, p);
  expect_derivatives_match_fd(s, random_points(60, kLo, kHi, 18));
}

TEST(Funnel, IsTheExactDistanceToItsMeridianProfile) {
  const double R = 0.3, H = 0.4, r1 = 0.25, r2 = 0.05;
  Funnel s(R, H, r1, r2);
  expect_values(s, random_points(2000, kLo, kHi, 19), [&](const Eigen::Vector3d& x) { return ref_funnel_exact(x, R, H, r1, r2); });
}

// The opening holds no surface: on and near the axis under and well above the hole, F is the
// distance to the nearer rim circle. (The bound it replaced measured the caps of its cutting cone, extended
// past both faces: 0.023 m instead of 0.055 m 2.25 cm under the hole of problems/funnel.toml's start.)
TEST(Funnel, TheOpeningHasNoPhantomSurface) {
  const double R = 0.3, H = 0.2, r1 = 0.16, r2 = 0.05, hh = H / 2;
  Funnel s(R, H, r1, r2);
  Points p(5, 3);
  p << 0, 0, -hh - 0.0225, 0, 0, -hh - 0.1, 0.01, 0, -hh - 0.02, 0, 0, hh + 0.12, 0, 0.02, hh + 0.12;
  Eigen::VectorXd v;
  s.values(p, v);
  for (int i = 0; i < p.rows(); ++i) {
    const double rho = std::hypot(p(i, 0), p(i, 1)), z = p(i, 2);
    const double to_rims = std::min(std::hypot(r2 - rho, z + hh), std::hypot(r1 - rho, z - hh));
    EXPECT_NEAR(v(i), to_rims, 1e-12) << "at " << p.row(i);
  }
  EXPECT_NEAR(v(0), 0.0548, 1e-4);
}

TEST(Primitives, ParametersHaveNamesBoundsAndRoundTrip) {
  Funnel s(0.3, 0.4, 0.25, 0.05);
  auto ps = s.params();
  ASSERT_EQ(ps.size(), 4u);
  EXPECT_EQ(ps[0].name, "R");
  EXPECT_EQ(ps[3].name, "r2");
  EXPECT_GT(ps[0].lower, 0.0);
  EXPECT_EQ(s.param_index("r1"), 2);
  EXPECT_THROW(s.param_index("nope"), Error);
  Eigen::VectorXd th(4);
  th << 0.35, 0.5, 0.2, 0.1;
  s.set_params(th);
  EXPECT_EQ(s.param_values(), th);
}

TEST(Primitives, ConstraintViolationsThrowNamingTheParameter) {
  auto message = [](auto make) {
    try {
      make();
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message([] { Funnel(0.3, 0.4, 0.1, 0.2); }).find("r2"), std::string::npos);
  EXPECT_NE(message([] { Funnel(0.3, 0.4, 0.35, 0.1); }).find("r1"), std::string::npos);
  EXPECT_NE(message([] { Torus(0.1, 0.2); }).find("minor_radius"), std::string::npos);
  EXPECT_NE(message([] { Sphere(-1.0); }).find("radius"), std::string::npos);
  EXPECT_NE(message([] { Bowl(0.3, 0.3, 0.01); }).find("cut"), std::string::npos);
  // set_params validates and leaves the shape unchanged on error.
  Funnel f(0.3, 0.4, 0.25, 0.05);
  Eigen::VectorXd bad(4);
  bad << 0.3, 0.4, 0.05, 0.25;
  EXPECT_THROW(f.set_params(bad), Error);
  EXPECT_DOUBLE_EQ(f.param_values()(2), 0.25);
}

TEST(Primitives, ExactnessIsDeclared) {
  EXPECT_EQ(Sphere(0.1).exactness(), Exactness::kExact);
  EXPECT_EQ(Funnel(0.3, 0.4, 0.25, 0.05).exactness(), Exactness::kExact);
  EXPECT_EQ(Bowl(0.3, 0.1, 0.01).exactness(), Exactness::kExact);
}

TEST(Primitives, AxisPointsHaveFiniteDerivatives) {
  // Points exactly on the z axis (lattices of particles hit it): |p.xy| has a kink there.
  Points p(3, 3);
  p << 0, 0, 0.1, 0, 0, -0.4, 0, 0, 0.0;
  for (SdfPtr s : std::vector<SdfPtr>{std::make_shared<Cylinder>(0.2, 0.5), std::make_shared<Funnel>(0.3, 0.4, 0.25, 0.05),
                                      std::make_shared<Torus>(0.3, 0.1), std::make_shared<Bowl>(0.3, 0.1, 0.02)}) {
    Eigen::VectorXd F;
    Points G, Hu;
    s->values_and_gradients(p, F, G);
    s->hessian_times(p, Points::Ones(3, 3), Hu);
    Eigen::MatrixXd J;
    s->param_grad_dot(p, Points::Ones(3, 3), J);
    EXPECT_TRUE(F.allFinite() && G.allFinite() && Hu.allFinite() && J.allFinite()) << s->type();
  }
}

}  // namespace
}  // namespace surfsup::sdf

namespace surfsup::sdf {
namespace {

TEST(Primitives, BoundsContainTheSolidAndAreTight) {
  std::vector<SdfPtr> shapes = {std::make_shared<Sphere>(0.3),
                                std::make_shared<Box>(Eigen::Vector3d(0.4, 0.3, 0.6)),
                                std::make_shared<Cylinder>(0.25, 0.5),
                                std::make_shared<Cone>(0.3, 0.5),
                                std::make_shared<CappedCone>(0.6, 0.1, 0.35),
                                std::make_shared<Torus>(0.35, 0.1),
                                std::make_shared<Funnel>(0.3, 0.4, 0.25, 0.05),
                                std::make_shared<Bowl>(0.4, 0.1, 0.03)};
  Points p = testing::random_points(20000, Eigen::Vector3d::Constant(-0.6), Eigen::Vector3d::Constant(0.6), 61);
  for (const auto& s : shapes) {
    const Aabb b = s->bounds();
    ASSERT_TRUE(b.bounded()) << s->type();
    Eigen::VectorXd F;
    s->values(p, F);
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = -lo;
    for (int i = 0; i < p.rows(); ++i) {
      if (F(i) >= 0) continue;
      const Eigen::Vector3d x = p.row(i).transpose();
      EXPECT_TRUE((x.array() >= b.lo.array()).all() && (x.array() <= b.hi.array()).all()) << s->type() << " " << x.transpose();
      lo = lo.cwiseMin(x);
      hi = hi.cwiseMax(x);
    }
    // Tight: the sampled solid reaches within 8 cm of every face of the box (a cone's apex is thin).
    EXPECT_LT((lo - b.lo).maxCoeff(), 0.08) << s->type();
    EXPECT_LT((b.hi - hi).maxCoeff(), 0.08) << s->type();
  }
  EXPECT_FALSE(Plane(Eigen::Vector3d::UnitZ(), 0.0).bounds().bounded());
  EXPECT_FALSE(Container(Eigen::Vector3d::Zero(), Eigen::Vector3d::Ones()).bounds().bounded());
}

}  // namespace
}  // namespace surfsup::sdf
