// GridSdf: accuracy against an analytic sphere, derivatives of the interpolant, outside-box
// extension, TOML form, HDF5 round trip.
#include "sdf/grid_sdf.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <random>
#include <unistd.h>

#include "core/error.h"
#include "io/hdf5.h"
#include "sdf/marching_cubes.h"
#include "sdf/neural_sdf.h"
#include "sdf/transform.h"
#include "tests/sdf/sdf_checks.h"

namespace surfsup::sdf {
namespace {

constexpr double kRadius = 0.3;

struct TestSphere : SdfNode<TestSphere> {
  template <class T>
  T f(const Vec3<T>& p, int) const {
    return norm3(p(0), p(1), p(2)) - cst<T>(kRadius);
  }
  std::string type() const override { return "test_sphere"; }
  Exactness exactness() const override { return Exactness::kExact; }
  toml::table to_toml() const override { return {}; }
};

const io::TriangleMesh& sphere_mesh() {
  static const io::TriangleMesh m =
      mesh_sdf(TestSphere{}, Eigen::Vector3d::Constant(-0.4), Eigen::Vector3d::Constant(0.4), 64);
  return m;
}

std::filesystem::path temp_path(const std::string& name) {
  return std::filesystem::temp_directory_path() / ("surfsup_grid_sdf_test_" + std::to_string(getpid()) + "_" + name);
}

// Two closed spheres that overlap, as one watertight mesh of intersecting parts: the grid is
// negative wherever either sphere is, including where the other sphere's surface is nearer.
TEST(GridSdf, FromAMeshOfIntersectingClosedPartsIsSolidWhereEitherIs) {
  const io::TriangleMesh& a = sphere_mesh();
  io::TriangleMesh two;
  const Eigen::RowVector3d shift(0.35, 0, 0);
  two.vertices.resize(2 * a.vertices.rows(), 3);
  two.vertices << a.vertices, (a.vertices.rowwise() + shift);
  two.faces.resize(2 * a.faces.rows(), 3);
  two.faces << a.faces, (a.faces.array() + static_cast<int>(a.vertices.rows())).matrix();
  const auto g = GridSdf::from_mesh(two, 0.04, 0.1);
  const Points p = testing::random_points(4000, Eigen::Vector3d(-0.4, -0.4, -0.4), Eigen::Vector3d(0.75, 0.4, 0.4), 5);
  Eigen::VectorXd F;
  g->values(p, F);
  int checked = 0;
  for (Eigen::Index i = 0; i < p.rows(); ++i) {
    const Eigen::RowVector3d q = p.row(i);
    const double truth = std::min(q.norm(), (q - shift).norm()) - kRadius;
    if (std::abs(truth) < 0.03) continue;
    EXPECT_EQ(F[i] < 0, truth < 0) << q << ": " << F[i];
    ++checked;
  }
  EXPECT_GT(checked, 3000);
}

TEST(GridSdf, FromMeshMatchesAnalyticSphereWithinACell) {
  for (double h : {0.04, 0.02}) {
    const auto g = GridSdf::from_mesh(sphere_mesh(), h, 0.1);
    EXPECT_EQ(g->num_params(), 0);
    EXPECT_EQ(g->type(), "grid");
    EXPECT_EQ(g->exactness(), Exactness::kBound);
    const ScalarGrid& grid = g->grid();
    EXPECT_DOUBLE_EQ(grid.spacing, h);
    EXPECT_TRUE((grid.origin.array() <= -0.4 + 1e-9).all());
    EXPECT_TRUE((grid.upper().array() >= 0.4 - 1e-9).all());
    const Points p = testing::random_points(20000, grid.origin, grid.upper(), 3);
    Eigen::VectorXd F, exact;
    Points G;
    g->values_and_gradients(p, F, G);
    TestSphere{}.values(p, exact);
    double max_err = 0.0, max_err_shell = 0.0, max_grad_dev = 0.0;
    for (Eigen::Index i = 0; i < p.rows(); ++i) {
      const double e = std::abs(F(i) - exact(i));
      max_err = std::max(max_err, e);
      const double r = p.row(i).norm();
      if (r > 0.1) max_err_shell = std::max(max_err_shell, e);
      // |grad F| ~ 1 away from the centre (the medial axis of the sphere, where the interpolant
      // of |p| flattens out).
      if (r > 0.15) max_grad_dev = std::max(max_grad_dev, std::abs(G.row(i).norm() - 1.0));
    }
    std::printf("grid spacing h = %.3f (%d x %d x %d): max |F - exact| = %.2e (%.3f h) everywhere, %.2e "
                "(%.3f h) for |p| > 0.1; max ||grad F| - 1| = %.3f for |p| > 0.15\n",
                h, grid.dims.x(), grid.dims.y(), grid.dims.z(), max_err, max_err / h, max_err_shell,
                max_err_shell / h, max_grad_dev);
    EXPECT_LT(max_err, h);
    EXPECT_LT(max_grad_dev, 0.15);
  }
}

TEST(GridSdf, NodeValuesAreMeshDistances) {
  const auto g = GridSdf::from_mesh_resolution(sphere_mesh(), 16, 0.05);
  const ScalarGrid& grid = g->grid();
  EXPECT_EQ(grid.dims.maxCoeff(), 17);
  for (int k = 0; k < grid.dims.z(); k += 3)
    for (int j = 0; j < grid.dims.y(); j += 3)
      for (int i = 0; i < grid.dims.x(); i += 3) {
        // At nodes the interpolant is the node value.
        EXPECT_NEAR(g->eval(grid.node(i, j, k), -1), grid.at(i, j, k), 1e-14);
        EXPECT_NEAR(grid.at(i, j, k), grid.node(i, j, k).norm() - kRadius, 2e-3);
      }
}

TEST(GridSdf, JetDerivativesMatchFiniteDifferencesInsideCells) {
  const auto g = GridSdf::from_mesh(sphere_mesh(), 0.04, 0.1);
  const ScalarGrid& grid = g->grid();
  // Points with every grid coordinate at least 0.1 cells from a cell face.
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> u(0.1, 0.9);
  Points p(300, 3);
  for (Eigen::Index i = 0; i < p.rows(); ++i)
    for (int k = 0; k < 3; ++k) {
      const int cell = static_cast<int>(rng() % static_cast<std::uint64_t>(grid.dims(k) - 1));
      p(i, k) = grid.origin(k) + grid.spacing * (cell + u(rng));
    }
  testing::expect_derivatives_match_fd(*g, p, 1e-6, 1e-5);

  // Directly: central differences (step 1e-6, well inside the cell) of the double interpolant.
  Eigen::VectorXd F;
  Points G, Hu;
  const Points dir = testing::random_points(static_cast<int>(p.rows()), -Eigen::Vector3d::Ones(), Eigen::Vector3d::Ones(), 5);
  g->values_and_gradients(p, F, G);
  g->hessian_times(p, dir, Hu);
  double max_g = 0.0, max_h = 0.0;
  const double step = 1e-6;
  for (Eigen::Index i = 0; i < p.rows(); ++i) {
    for (int k = 0; k < 3; ++k) {
      Vec3<double> a = p.row(i).transpose(), b = a;
      a(k) += step;
      b(k) -= step;
      max_g = std::max(max_g, std::abs((g->eval(a, -1) - g->eval(b, -1)) / (2 * step) - G(i, k)));
    }
    Points pa(1, 3), pb(1, 3), Ga, Gb;
    Eigen::VectorXd Fa, Fb;
    pa.row(0) = p.row(i) + step * dir.row(i);
    pb.row(0) = p.row(i) - step * dir.row(i);
    g->values_and_gradients(pa, Fa, Ga);
    g->values_and_gradients(pb, Fb, Gb);
    max_h = std::max(max_h, ((Ga - Gb) / (2 * step) - Hu.row(i)).cwiseAbs().maxCoeff());
  }
  std::printf("max |grad - FD| = %.2e, max |H u - FD of grad| = %.2e\n", max_g, max_h);
  EXPECT_LT(max_g, 1e-7);
  EXPECT_LT(max_h, 1e-5);
}

TEST(GridSdf, OutsideTheBoxAddsTheDistanceToTheBox) {
  const auto g = GridSdf::from_mesh(sphere_mesh(), 0.04, 0.1);
  const ScalarGrid& grid = g->grid();
  const Vec3<double> hi = grid.upper();
  const Vec3<double> at_face(0.1, hi.y(), 0.05);
  const Vec3<double> outside = at_face + Vec3<double>(0.0, 0.5, 0.0);
  EXPECT_NEAR(g->eval(outside, -1), g->eval(at_face, -1) + 0.5, 1e-12);
  const Vec3<double> corner_out(hi.x() + 0.3, hi.y() + 0.4, 0.0);
  EXPECT_NEAR(g->eval(corner_out, -1), g->eval(Vec3<double>(hi.x(), hi.y(), 0.0), -1) + 0.5,
              1e-12);
  // Continuous across the box face, and positive and growing far away.
  EXPECT_NEAR(g->eval(Vec3<double>(0.1, hi.y() + 1e-9, 0.05), -1), g->eval(at_face, -1), 1e-8);
  Points far(1, 3), G;
  far.row(0) << 5.0, -3.0, 2.0;
  Eigen::VectorXd F;
  g->values_and_gradients(far, F, G);
  EXPECT_GT(F(0), 5.0);
  EXPECT_NEAR(G.row(0).norm(), 1.0, 0.1);
  EXPECT_GT(G(0, 0), 0.0);
  EXPECT_LT(G(0, 1), 0.0);
  // Derivatives outside the box (distance term and clamped interpolant) vs finite differences.
  Points p = testing::random_points(200, grid.origin - Vec3<double>::Constant(1.0), grid.upper() + Vec3<double>::Constant(1.0), 9);
  std::vector<Eigen::Index> keep;
  for (Eigen::Index i = 0; i < p.rows(); ++i) {
    const Vec3<double> x = p.row(i).transpose();
    if (((x.array() < grid.origin.array()) || (x.array() > hi.array())).any()) keep.push_back(i);
  }
  Points q(static_cast<Eigen::Index>(keep.size()), 3);
  for (std::size_t r = 0; r < keep.size(); ++r) q.row(static_cast<Eigen::Index>(r)) = p.row(keep[r]);
  testing::expect_derivatives_match_fd(*g, q, 1e-5, 1e-6);
}

TEST(GridSdf, TomlNeedsAFileAndSaveLoadRoundTrips) {
  const auto g = GridSdf::from_mesh(sphere_mesh(), 0.05, 0.1);
  EXPECT_THROW(g->to_toml(), Error);
  const std::filesystem::path path = temp_path("sphere.h5");
  g->save(path);
  EXPECT_EQ(g->file(), path.string());
  const toml::table t = g->to_toml();
  EXPECT_EQ(t["type"].value<std::string>(), "grid");
  EXPECT_EQ(t["file"].value<std::string>(), path.string());

  const auto l = GridSdf::load(path);
  EXPECT_EQ(l->file(), path.string());
  EXPECT_EQ(l->grid().dims, g->grid().dims);
  EXPECT_EQ(l->grid().origin, g->grid().origin);
  EXPECT_EQ(l->grid().spacing, g->grid().spacing);
  EXPECT_TRUE(l->grid().values == g->grid().values);
  const Points p = testing::random_points(1000, g->grid().origin - Vec3<double>::Constant(0.2),
                                          g->grid().upper() + Vec3<double>::Constant(0.2), 4);
  Eigen::VectorXd Fg, Fl;
  g->values(p, Fg);
  l->values(p, Fl);
  EXPECT_TRUE(Fg == Fl);
  std::filesystem::remove(path);

  EXPECT_THROW(GridSdf::load(temp_path("missing.h5")), Error);
  // Another schema is refused.
  const std::filesystem::path other = temp_path("other.h5");
  {
    io::H5File f = io::H5File::create(other, "surfsup.something_else", 1);
    f.commit();
  }
  EXPECT_THROW(GridSdf::load(other), Error);
  std::filesystem::remove(other);
  // Inconsistent datasets are refused, naming the file.
  const std::filesystem::path broken = temp_path("broken.h5");
  {
    io::H5File f = io::H5File::create(broken, GridSdf::kSchema, GridSdf::kSchemaVersion);
    f.write("dims", Eigen::Vector3i(3, 3, 3));
    f.write("origin", Eigen::Vector3d::Zero().eval());
    f.write("spacing", std::vector<double>{0.1});
    f.write("values", Eigen::VectorXd::Zero(26).eval());
    f.commit();
  }
  try {
    GridSdf::load(broken);
    FAIL() << "inconsistent grid accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("broken.h5"), std::string::npos) << e.what();
  }
  std::filesystem::remove(broken);
}

TEST(GridSdf, BoundsContainTheSolid) {
  const auto g = GridSdf::from_mesh(sphere_mesh(), 0.04, 0.1);
  const Aabb b = g->bounds();
  ASSERT_TRUE(b.bounded());
  EXPECT_TRUE((b.lo.array() <= -kRadius).all() && (b.lo.array() >= -kRadius - 0.09).all()) << b.lo.transpose();
  EXPECT_TRUE((b.hi.array() >= kRadius).all() && (b.hi.array() <= kRadius + 0.09).all()) << b.hi.transpose();
  // A grid whose solid touches the grid boundary: the bounds reach beyond the box.
  ScalarGrid grid;
  grid.dims = Eigen::Vector3i(3, 3, 3);
  grid.spacing = 1.0;
  grid.values = Eigen::VectorXd::Ones(27);
  grid.values(grid.index(0, 1, 1)) = -0.5;
  const GridSdf s(grid);
  EXPECT_LT(s.eval(Vec3<double>(-0.4, 1.0, 1.0), -1), 0.0);
  EXPECT_NEAR(s.bounds().lo.x(), -0.5, 1e-15);
  EXPECT_NEAR(s.bounds().hi.x(), 1.5, 1e-15);
  EXPECT_NEAR(s.bounds().lo.y(), -0.5, 1e-15);
}

// A picture's stand-in: an analytic solid is traced as it is; a neural one (also under a
// transform) becomes a grid of its values over its bounds within the box, at the resolution asked.
TEST(GridSdf, CostlySurfacesArePicturedFromAGridOfTheirValues) {
  const SdfPtr sphere = std::make_shared<TestSphere>();
  const Aabb box{Eigen::Vector3d::Constant(-1), Eigen::Vector3d::Constant(1)};
  EXPECT_EQ(sampled_if_costly(sphere, box, 32), sphere);

  SirenNetwork n = SirenNetwork::random(16, 2, 5, 10.0, 10.0);
  n.scale = 0.3;
  const auto net = std::make_shared<NeuralSdf>(std::move(n));
  const SdfPtr moved = std::make_shared<Transform>(net, Eigen::Vector3d(0.1, 0, 0), Eigen::Vector3d::UnitZ(), 0.0, 1.0);
  for (const SdfPtr& f : {SdfPtr(net), moved}) {
    const SdfPtr g = sampled_if_costly(f, box, 24);
    ASSERT_NE(g, f);
    const auto* grid = dynamic_cast<const GridSdf*>(g.get());
    ASSERT_NE(grid, nullptr);
    const ScalarGrid& sg = grid->grid();
    EXPECT_NEAR(sg.spacing, 0.6 / 24, 1e-12);  // 24 cells along the network's box (0.6 m across)
    Points nodes(3, 3);
    nodes << sg.origin.transpose(), (sg.origin + sg.spacing * Eigen::Vector3d(3, 5, 7)).transpose(),
        (sg.origin + sg.spacing * (sg.dims - Eigen::Vector3i::Ones()).cast<double>()).transpose();
    Eigen::VectorXd at_net, at_grid;
    f->values(nodes, at_net);
    g->values(nodes, at_grid);
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(at_grid[i], at_net[i], 1e-5) << i;  // the network's float kernels
  }
  // Bounds that miss the box: nothing to sample, the solid itself.
  const Aabb far{Eigen::Vector3d::Constant(5), Eigen::Vector3d::Constant(6)};
  EXPECT_EQ(sampled_if_costly(net, far, 24), SdfPtr(net));
}

TEST(GridSdf, RejectsBadGrids) {
  ScalarGrid grid;
  grid.dims = Eigen::Vector3i(2, 2, 1);
  grid.spacing = 0.1;
  grid.values = Eigen::VectorXd::Zero(4);
  EXPECT_THROW(GridSdf{grid}, Error);
  grid.dims = Eigen::Vector3i(2, 2, 2);
  grid.values = Eigen::VectorXd::Zero(8);
  grid.values(3) = std::nan("");
  EXPECT_THROW(GridSdf{grid}, Error);
  grid.values(3) = 0.0;
  grid.spacing = 0.0;
  EXPECT_THROW(GridSdf{grid}, Error);
  EXPECT_THROW(GridSdf::from_mesh(sphere_mesh(), -1.0, 0.1), Error);
  EXPECT_THROW(GridSdf::from_mesh(sphere_mesh(), 0.05, -0.1), Error);
  grid.spacing = 0.1;
  const GridSdf s(grid);
  EXPECT_TRUE(std::isnan(s.eval(Vec3<double>(std::nan(""), 0.0, 0.0), -1)));
}

}  // namespace
}  // namespace surfsup::sdf
