// Fitting a SIREN to a mesh (sdf/siren_fit.h) and its helpers: winding numbers of closed and open
// meshes, unsigned distances to an open mesh, the loss gradient against central differences in
// double, a short fit of a sphere, and a resumed fit equal to an uninterrupted one.
#include <cmath>
#include <filesystem>

#include <gtest/gtest.h>
#include <unistd.h>

#include <fmt/format.h>

#include "core/error.h"
#include "sdf/marching_cubes.h"
#include "sdf/mesh_distance.h"
#include "sdf/primitives.h"
#include "sdf/siren_fit.h"
#include "sdf/winding_number.h"
#include "sdf_checks.h"

namespace surfsup::sdf {
namespace {

// The unit cube [0, 1]^3, faces counter-clockwise seen from outside; without its top (z = 1)
// when `open`.
io::TriangleMesh cube(bool open = false) {
  io::TriangleMesh m;
  m.vertices.resize(8, 3);
  for (int i = 0; i < 8; ++i) m.vertices.row(i) << (i & 1), (i >> 1) & 1, (i >> 2) & 1;
  std::vector<std::array<int, 3>> f = {{0, 2, 1}, {1, 2, 3},   // z = 0
                                       {0, 1, 4}, {1, 5, 4},   // y = 0
                                       {2, 6, 3}, {3, 6, 7},   // y = 1
                                       {0, 4, 2}, {2, 4, 6},   // x = 0
                                       {1, 3, 5}, {3, 7, 5}};  // x = 1
  if (!open) {
    f.push_back({4, 5, 6});  // z = 1
    f.push_back({5, 7, 6});
  }
  m.faces.resize(static_cast<Eigen::Index>(f.size()), 3);
  for (std::size_t k = 0; k < f.size(); ++k) m.faces.row(static_cast<Eigen::Index>(k)) << f[k][0], f[k][1], f[k][2];
  return m;
}

TEST(WindingNumber, OneInsideZeroOutsideAndAFractionForAnOpenMesh) {
  Points p(3, 3);
  p << 0.5, 0.5, 0.5, 1.5, 0.5, 0.5, 0.2, 0.7, 0.1;
  Eigen::VectorXd w;
  winding_numbers(cube(), p, w);
  EXPECT_NEAR(w[0], 1.0, 1e-12);
  EXPECT_NEAR(w[1], 0.0, 1e-12);
  EXPECT_NEAR(w[2], 1.0, 1e-12);
  // Without the top face the centre sees 5 of the 6 faces' solid angles (4 pi / 6 each).
  winding_numbers(cube(true), p, w);
  EXPECT_NEAR(w[0], 5.0 / 6.0, 1e-12);
  EXPECT_GT(w[2], 0.5);
  EXPECT_LT(w[1], 0.5);
}

TEST(MeshDistance, OpenMeshesGiveUnsignedDistancesOnRequest) {
  EXPECT_THROW(MeshDistance(cube(true)), Error);
  const MeshDistance md(cube(true), false);
  EXPECT_FALSE(md.closed());
  EXPECT_NEAR(md.signed_distance(Eigen::Vector3d(0.5, 0.5, 0.3)), 0.3, 1e-12);  // inside, unsigned
  EXPECT_NEAR(md.signed_distance(Eigen::Vector3d(0.5, 0.5, -0.2)), 0.2, 1e-12);
  EXPECT_TRUE(MeshDistance(cube(), false).closed());
  EXPECT_NEAR(MeshDistance(cube(), false).signed_distance(Eigen::Vector3d(0.5, 0.5, 0.3)), -0.3, 1e-12);
}

io::TriangleMesh sphere_mesh(double r) {
  const Sphere s(r);
  return mesh_sdf(s, Eigen::Vector3d::Constant(-1.3 * r), Eigen::Vector3d::Constant(1.3 * r), 32);
}

SirenFitSettings small_settings() {
  SirenFitSettings s;
  s.width = 8;
  s.depth = 2;
  s.first_omega = 5;
  s.hidden_omega = 5;
  s.surface_samples = 200;
  s.near_samples = 400;
  s.volume_samples = 200;
  s.batch = 64;
  s.steps = 20;
  return s;
}

TEST(SirenFit, LossGradientMatchesCentralDifferences) {
  const SirenFitter fit(sphere_mesh(0.2), small_settings());
  const Points near = testing::random_points(12, {-0.25, -0.25, -0.25}, {0.25, 0.25, 0.25}, 3);
  Eigen::VectorXd d(12);
  for (int i = 0; i < 12; ++i) d[i] = near.row(i).norm() - 0.2;
  Points surf = testing::random_points(6, {-1, -1, -1}, {1, 1, 1}, 4), normals(6, 3);
  for (int i = 0; i < 6; ++i) {
    normals.row(i) = surf.row(i).normalized();
    surf.row(i) = 0.2 * normals.row(i);
  }
  const Eigen::VectorXd theta = fit.flat_params();
  Eigen::VectorXd g;
  fit.loss_and_gradient(theta, near, d, surf, normals, &g);
  ASSERT_EQ(g.size(), theta.size());
  const auto loss = [&](const Eigen::VectorXd& t) { return fit.loss_and_gradient(t, near, d, surf, normals, nullptr); };
  const auto central = [&](Eigen::Index k, double h) {
    Eigen::VectorXd a = theta, b = theta;
    a[k] += h;
    b[k] -= h;
    return (loss(a) - loss(b)) / (2 * h);
  };
  int checked = 0;
  for (Eigen::Index k = 0; k < theta.size(); ++k) {
    const double h = 1e-6, fd = central(k, h), fd4 = central(k, h / 4);
    // |f - d| and |f| have kinks: skip a parameter whose stencil crosses one (two steps disagree).
    if (std::abs(fd - fd4) > 1e-6 * std::max(1.0, std::abs(fd))) continue;
    EXPECT_NEAR(g[k], fd, 1e-6 * std::max(1.0, std::abs(fd))) << "parameter " << k;
    ++checked;
  }
  EXPECT_GE(checked, static_cast<int>(0.9 * static_cast<double>(theta.size())));
}

TEST(SirenFit, FitsASphereAndResumesBitwise) {
  SirenFitSettings s = small_settings();
  s.width = 32;
  s.depth = 2;
  s.first_omega = 10;
  s.hidden_omega = 10;
  s.surface_samples = 4000;
  s.near_samples = 8000;
  s.volume_samples = 2000;
  s.batch = 1024;
  s.steps = 300;
  s.lr_initial = 1e-3;
  s.lr_final = 1e-4;
  const io::TriangleMesh mesh = sphere_mesh(0.2);
  SirenFitter a(mesh, s);
  const SirenFitReport before = a.report(2000, 0.05);
  for (int i = 0; i < s.steps; ++i) a.step();
  const SirenFitReport after = a.report(2000, 0.05);
  EXPECT_TRUE(after.closed);
  EXPECT_GT(after.points, 1000);
  EXPECT_LT(after.mean_abs_error, 0.1 * before.mean_abs_error);
  EXPECT_LT(after.mean_abs_error, 3e-3);  // m, on a sphere of radius 0.2 m
  EXPECT_LT(after.mean_normal_deg, 5.0);
  EXPECT_LT(after.mean_grad_norm_error, 0.05);

  // 150 steps, saved, resumed in a new fitter, 150 more: the same weights as 300 straight.
  const std::filesystem::path file = std::filesystem::temp_directory_path() / fmt::format("surfsup_siren_fit_{}.h5", ::getpid());
  SirenFitter b(mesh, s);
  for (int i = 0; i < 150; ++i) b.step();
  b.save(file);
  SirenFitter c(mesh, s);
  c.resume(file);
  EXPECT_EQ(c.steps_done(), 150);
  for (int i = 0; i < 150; ++i) c.step();
  EXPECT_EQ(c.flat_params(), a.flat_params());
  // The saved file is a neural SDF too.
  EXPECT_NO_THROW(NeuralSdf::load(file));
  // Other settings refuse to resume.
  SirenFitSettings other = s;
  other.width = 16;
  SirenFitter d(mesh, other);
  EXPECT_THROW(d.resume(file), Error);
  std::filesystem::remove(file);
}

}  // namespace
}  // namespace surfsup::sdf
