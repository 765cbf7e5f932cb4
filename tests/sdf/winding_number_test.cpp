// Fast winding numbers (sdf/winding_number.h): the tree against the exact brute-force sum on a
// closed and an open mesh, near the surface and far from it; exact when no node may be expanded;
// the error falls as the third power of beta (the expansion to second order); bad input.
#include <cmath>

#include <gtest/gtest.h>

#include "core/error.h"
#include "sdf/marching_cubes.h"
#include "sdf/primitives.h"
#include "sdf/signed_samples.h"
#include "sdf/winding_number.h"

namespace surfsup::sdf {
namespace {

io::TriangleMesh sphere_mesh(double r, bool open) {
  const Sphere s(r);
  io::TriangleMesh m = mesh_sdf(s, Eigen::Vector3d::Constant(-1.3 * r), Eigen::Vector3d::Constant(1.3 * r), 40);
  if (!open) return m;
  // Cut a cap off (faces with a vertex above z = 0.7 r): an open bowl, w fractional near the hole.
  std::vector<Eigen::Index> keep;
  for (Eigen::Index f = 0; f < m.faces.rows(); ++f) {
    bool cut = false;
    for (int k = 0; k < 3; ++k) cut = cut || m.vertices(m.faces(f, k), 2) > 0.7 * r;
    if (!cut) keep.push_back(f);
  }
  io::TriangleMesh o;
  o.vertices = m.vertices;
  o.faces.resize(static_cast<Eigen::Index>(keep.size()), 3);
  for (std::size_t i = 0; i < keep.size(); ++i) o.faces.row(static_cast<Eigen::Index>(i)) = m.faces.row(keep[i]);
  return o;
}

// Points spread from the surface (within 1 % of the radius) out to 4 radii.
Points probes(double r) {
  const Points box = uniform_box(3000, Eigen::Vector3d::Constant(-4 * r), Eigen::Vector3d::Constant(4 * r), 7);
  const Points shell = uniform_box(3000, Eigen::Vector3d::Constant(-1.05 * r), Eigen::Vector3d::Constant(1.05 * r), 8);
  Points p(box.rows() + shell.rows(), 3);
  p << box, shell;
  return p;
}

double max_error(const io::TriangleMesh& m, const Points& p, double beta) {
  Eigen::VectorXd exact, fast;
  winding_numbers(m, p, exact);
  WindingNumberTree(m, beta).evaluate(p, fast);
  return (fast - exact).cwiseAbs().maxCoeff();
}

TEST(WindingNumberTree, MatchesTheExactSumOnAClosedAndAnOpenMesh) {
  for (const bool open : {false, true}) {
    const io::TriangleMesh m = sphere_mesh(0.3, open);
    ASSERT_GT(m.faces.rows(), 2000);
    const Points p = probes(0.3);
    Eigen::VectorXd exact, fast;
    winding_numbers(m, p, exact);
    WindingNumberTree(m).evaluate(p, fast);
    const double err = (fast - exact).cwiseAbs().maxCoeff();
    EXPECT_LT(err, 2e-3) << (open ? "open" : "closed");
    // No point changes side unless it sits within the error of w = 1/2 (near the open mesh's rim).
    int flipped = 0;
    for (Eigen::Index i = 0; i < p.rows(); ++i)
      flipped += std::abs(exact[i] - 0.5) > 1e-2 && (fast[i] > 0.5) != (exact[i] > 0.5);
    EXPECT_EQ(flipped, 0) << (open ? "open" : "closed");
    if (!open) {  // and the closed mesh's winding number is 0 or 1 off the surface
      EXPECT_NEAR(WindingNumberTree(m)(Eigen::Vector3d(0.05, -0.02, 0.1)), 1.0, 1e-3);
      EXPECT_NEAR(WindingNumberTree(m)(Eigen::Vector3d(0.9, 0.0, 0.0)), 0.0, 1e-3);
    }
  }
}

TEST(WindingNumberTree, IsExactWhenNoNodeIsFarEnoughToExpand) {
  const io::TriangleMesh m = sphere_mesh(0.3, true);
  EXPECT_LT(max_error(m, probes(0.3), 1e9), 1e-12);
}

TEST(WindingNumberTree, ErrorFallsAsTheCubeOfBeta) {
  // The expansion to second order leaves a remainder of A r^3 / |d|^5 per node; the nodes expanded
  // at a point have r ~ |d| / beta and number ~ beta^2, so the sum's error goes as beta^-3:
  // doubling beta divides it by about 8 (4 if the S_j terms were wrong or missing, 2 with the
  // dipole alone).
  const io::TriangleMesh m = sphere_mesh(0.3, true);
  const Points p = probes(0.3);
  const double e2 = max_error(m, p, 2.0), e4 = max_error(m, p, 4.0);
  EXPECT_GT(e2, 0.0);
  EXPECT_GT(e2 / e4, 6.0) << e2 << " " << e4;
}

TEST(WindingNumberTree, RejectsBadInputAndTakesAnEmptyMesh) {
  io::TriangleMesh m = sphere_mesh(0.3, false);
  EXPECT_THROW(WindingNumberTree(m, 1.0), Error);
  m.faces(3, 1) = static_cast<int>(m.vertices.rows());
  EXPECT_THROW(WindingNumberTree{m}, Error);
  EXPECT_EQ(WindingNumberTree(io::TriangleMesh{})(Eigen::Vector3d::Zero()), 0.0);
}

}  // namespace
}  // namespace surfsup::sdf
