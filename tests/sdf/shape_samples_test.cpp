#include "sdf/shape_samples.h"

#include <filesystem>
#include <functional>

#include <gtest/gtest.h>

#include "core/error.h"
#include "io/hdf5.h"
#include "sdf/marching_cubes.h"
#include "sdf/mesh_distance.h"
#include "sdf/primitives.h"
#include "sdf/signed_samples.h"

namespace surfsup::sdf {
namespace {
namespace fs = std::filesystem;

// A closed box mesh [lo, hi] (12 triangles, outward); by default [-0.2, 0.2] x [-0.1, 0.1] x [0, 0.3].
io::TriangleMesh box_mesh(const Eigen::Vector3d& lo = {-0.2, -0.1, 0.0}, const Eigen::Vector3d& hi = {0.2, 0.1, 0.3}) {
  io::TriangleMesh m;
  m.vertices.resize(8, 3);
  for (int i = 0; i < 8; ++i) m.vertices.row(i) << (i & 1 ? hi : lo)[0], (i >> 1 & 1 ? hi : lo)[1], (i >> 2 & 1 ? hi : lo)[2];
  m.faces.resize(12, 3);
  m.faces << 0, 2, 3, 0, 3, 1, 4, 5, 7, 4, 7, 6, 0, 1, 5, 0, 5, 4, 2, 6, 7, 2, 7, 3, 0, 4, 6, 0, 6, 2, 1, 3, 7, 1, 7, 5;
  return m;
}

double box_sdf(const Eigen::RowVector3d& p) {
  const Eigen::Array3d q = (p.transpose().array() - Eigen::Array3d(0, 0, 0.15)).abs() - Eigen::Array3d(0.2, 0.1, 0.15);
  return q.max(0.0).matrix().norm() + std::min(q.maxCoeff(), 0.0);
}

ShapeSampleSettings small() {
  ShapeSampleSettings s;
  s.near = 2000;
  s.volume = 1000;
  s.surface = 500;
  s.near_sigma = 0.005;
  s.far_sigma = 0.05;
  s.padding = 0.05;
  return s;
}

TEST(ShapeSamples, ClosedMeshSamplesAreItsSignedDistance) {
  const ShapeSamples s = sample_shape(box_mesh(), small(), "box", "test");
  ASSERT_EQ(s.points.rows(), 3000);
  EXPECT_EQ(s.near, 2000);
  EXPECT_EQ(s.surface.rows(), 500);
  int inside = 0;
  for (Eigen::Index i = 0; i < s.points.rows(); ++i) {
    EXPECT_NEAR(s.sdf[i], box_sdf(s.points.row(i)), 1e-12) << i;
    inside += s.sdf[i] < 0;
  }
  EXPECT_GT(inside, 500);  // near points fall on both sides
  // Volume points lie in the box grown by the padding.
  const Points vol = s.points.bottomRows(1000);
  EXPECT_LE(vol.colwise().maxCoeff()(2), 0.35);
  EXPECT_GE(vol.colwise().minCoeff()(0), -0.25);
  // Surface points are on the surface with the face's outward normal.
  for (Eigen::Index i = 0; i < s.surface.rows(); ++i) {
    EXPECT_NEAR(box_sdf(s.surface.row(i)), 0.0, 1e-12);
    const Eigen::RowVector3d out = s.surface.row(i) + 1e-4 * s.normals.row(i);
    EXPECT_GT(box_sdf(out), 0.0);
  }
}

// The same box with its top face missing and a second box overlapping it: open and multi-part,
// so the sign comes from the winding number, and points well inside either box are inside.
TEST(ShapeSamples, OpenMultiPartMeshTakesItsSignFromWindingNumbers) {
  io::TriangleMesh m = box_mesh();
  io::TriangleMesh two;
  two.vertices.resize(16, 3);
  two.vertices << m.vertices, (m.vertices.rowwise() + Eigen::RowVector3d(0.1, 0, 0.05));
  std::vector<Eigen::RowVector3i> faces;
  for (Eigen::Index f = 0; f < 12; ++f) {
    if (f == 2 || f == 3) continue;  // the first box's top (z = 0.3) is open
    faces.push_back(m.faces.row(f));
  }
  for (Eigen::Index f = 0; f < 12; ++f) faces.push_back(m.faces.row(f).array() + 8);
  two.faces.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (std::size_t f = 0; f < faces.size(); ++f) two.faces.row(static_cast<Eigen::Index>(f)) = faces[f];
  const ShapeSamples s = sample_shape(two, small(), "open", "test");
  int checked = 0;
  for (Eigen::Index i = 0; i < s.points.rows(); ++i) {
    const Eigen::RowVector3d p = s.points.row(i);
    const double a = box_sdf(p), b = box_sdf(p - Eigen::RowVector3d(0.1, 0, 0.05));
    // Deep inside the union, or well outside both (away from the open face), the sign is clear.
    if (std::min(a, b) < -0.02 && p[2] < 0.25) {
      EXPECT_LT(s.sdf[i], 0) << i;
      ++checked;
    } else if (std::min(a, b) > 0.02 && p[2] < 0.3) {
      EXPECT_GT(s.sdf[i], 0) << i;
      ++checked;
    }
  }
  EXPECT_GT(checked, 1000);
}

// Checks the sign of every sample whose side of `sdf` is clear (|sdf| > 0.02); returns how many.
int expect_signs_of(const ShapeSamples& s, const std::function<double(const Eigen::RowVector3d&)>& sdf) {
  int checked = 0;
  for (Eigen::Index i = 0; i < s.points.rows(); ++i) {
    const double truth = sdf(s.points.row(i));
    if (std::abs(truth) < 0.02) continue;
    EXPECT_EQ(s.sdf[i] < 0, truth < 0) << "sample " << i << " at " << s.points.row(i) << ": " << s.sdf[i];
    ++checked;
  }
  return checked;
}

// Two closed boxes that overlap, each consistently oriented (a watertight mesh with intersecting
// parts, as furniture models have): a point inside one box whose nearest face belongs to the
// other is still inside. Pseudo-normals alone read it as outside (their sign comes from the
// nearest face), which put 10-12 % of two chairs' samples on the wrong side.
TEST(ShapeSamples, ClosedPartsThatIntersectAreSolidWhereverEitherIs) {
  const io::TriangleMesh a = box_mesh();
  io::TriangleMesh two;
  two.vertices.resize(16, 3);
  two.vertices << a.vertices, (a.vertices.rowwise() + Eigen::RowVector3d(0.1, 0.05, 0.05));
  two.faces.resize(24, 3);
  two.faces << a.faces, (a.faces.array() + 8).matrix();
  const ShapeSamples s = sample_shape(two, small(), "two", "test");
  const int checked = expect_signs_of(s, [](const Eigen::RowVector3d& p) {
    return std::min(box_sdf(p), box_sdf(p - Eigen::RowVector3d(0.1, 0.05, 0.05)));
  });
  EXPECT_GT(checked, 1000);
}

// A closed box whose faces all turn the wrong way (normals inward; w = -1 inside): still a solid.
TEST(ShapeSamples, InsideOutPartsAreSolid) {
  io::TriangleMesh m = box_mesh();
  m.faces.col(1).swap(m.faces.col(2));
  const ShapeSamples s = sample_shape(m, small(), "inverted", "test");
  EXPECT_GT(expect_signs_of(s, box_sdf), 1000);
}

// A minimum thickness leaves a part thicker than it exactly as it was.
TEST(ShapeSamples, AMinimumThicknessLeavesThickPartsAsTheyAre) {
  EXPECT_EQ(thin_faces(box_mesh(), 0.02).faces.rows(), 0);
  ShapeSampleSettings thick = small();
  thick.min_thickness = 0.02;
  const ShapeSamples a = sample_shape(box_mesh(), small(), "box", "test"), b = sample_shape(box_mesh(), thick, "box", "test");
  EXPECT_EQ(a.sdf, b.sdf);
  EXPECT_NE(a.settings, b.settings);  // samples made with another thickness are not reused
}

// An open square sheet (zero thickness, two triangles at z = 0.1) with t = 1 cm is a plate 1 cm
// thick: inside within 5 mm of the sheet, its distance minus 5 mm outside; a 2 mm closed plate
// beside a thick box is thickened the same way (2 mm + t) while the box keeps its distances.
TEST(ShapeSamples, AMinimumThicknessMakesThinPartsAtLeastThatThick) {
  const double t = 0.01;
  io::TriangleMesh sheet;
  sheet.vertices.resize(4, 3);
  sheet.vertices << -0.1, -0.1, 0.1, 0.1, -0.1, 0.1, 0.1, 0.1, 0.1, -0.1, 0.1, 0.1;
  sheet.faces.resize(2, 3);
  sheet.faces << 0, 1, 2, 0, 2, 3;
  Points p(5, 3);
  p << 0, 0, 0.104, 0.02, -0.03, 0.096, 0, 0, 0.106, 0.05, 0.05, 0.09, 0.13, 0, 0.1;
  const Eigen::VectorXd d0 = signed_distances(MeshDistance(sheet, false), p);
  const Eigen::VectorXd d = signed_distances(MeshDistance(sheet, false), p, t);
  EXPECT_EQ(thin_faces(sheet, t).faces.rows(), 2);
  for (int i = 0; i < 5; ++i) EXPECT_NEAR(d[i], std::abs(d0[i]) - t / 2, 1e-12) << i;
  EXPECT_LT(d[0], 0);
  EXPECT_LT(d[1], 0);
  EXPECT_GT(d[2], 0);

  // A thick box and, apart from it, a closed plate 2 mm thick (top at z = 0.502).
  const io::TriangleMesh box = box_mesh(), plate = box_mesh({-0.1, -0.1, 0.5}, {0.1, 0.1, 0.502});
  io::TriangleMesh both;
  both.vertices.resize(16, 3);
  both.vertices << box.vertices, plate.vertices;
  both.faces.resize(24, 3);
  both.faces << box.faces, (plate.faces.array() + 8).matrix();
  // The plate's top and bottom (4 triangles): behind its rim lies the plate's 20 cm, none of the box's.
  EXPECT_EQ(thin_faces(both, t).faces.rows(), 4);
  Points q(4, 3);
  q << 0, 0, 0.506, 0, 0, 0.508, 0, 0, 0.31, 0.1, 0, 0.15;  // above the plate: 4 and 6 mm; by the box
  const Eigen::VectorXd e0 = signed_distances(MeshDistance(both, false), q);
  const Eigen::VectorXd e = signed_distances(MeshDistance(both, false), q, t);
  EXPECT_LT(e[0], 0);
  EXPECT_NEAR(e[1], 0.006 - t / 2, 1e-12);
  EXPECT_EQ(e[2], e0[2]);
  EXPECT_EQ(e[3], e0[3]);
}

// Domain points are uniform in the family's cube, after the volume points, with the mesh's signed
// distance; the box travels with the samples and is part of their settings.
TEST(ShapeSamples, DomainPointsCoverTheFamilysCubeBeyondTheShapesOwnBox) {
  ShapeSampleSettings set = small();
  set.domain = 2000;
  set.domain_box = family_cube(Eigen::Vector3d(-0.5, -0.5, 0.0), Eigen::Vector3d(0.5, 0.5, 1.2), 0.1).box();
  EXPECT_NEAR(set.domain_box.lo[2], 0.6 - 0.66, 1e-12);
  EXPECT_NEAR(set.domain_box.hi[0], 0.66, 1e-12);
  const ShapeSamples s = sample_shape(box_mesh(), set, "box", "test");
  ASSERT_EQ(s.points.rows(), 5000);
  const ShapeSamples plain = sample_shape(box_mesh(), small(), "box", "test");
  EXPECT_EQ(s.points.topRows(3000), plain.points);  // near and volume points unchanged
  const Points dom = s.points.bottomRows(2000);
  int beyond = 0;  // outside the box's own padded box [-0.25, 0.25] x [-0.15, 0.15] x [-0.05, 0.35]
  for (Eigen::Index i = 0; i < dom.rows(); ++i) {
    const Eigen::Array3d p = dom.row(i).transpose();
    EXPECT_TRUE((p >= set.domain_box.lo.array()).all() && (p <= set.domain_box.hi.array()).all()) << i;
    EXPECT_NEAR(s.sdf[3000 + i], box_sdf(dom.row(i)), 1e-12) << i;
    beyond += (p.abs() > Eigen::Array3d(0.25, 0.15, 10)).any() || p[2] > 0.35 || p[2] < -0.05;
  }
  // The cube is 1.32 m across, the padded box 0.5 x 0.3 x 0.4 m: nearly every point is beyond it.
  EXPECT_GT(beyond, 1900);
  for (int d = 0; d < 3; ++d) {  // uniform: each half of the cube holds about half the points
    const double mid = 0.5 * (set.domain_box.lo[d] + set.domain_box.hi[d]);
    EXPECT_NEAR((dom.col(d).array() < mid).count(), 1000, 120) << d;
  }
  EXPECT_EQ(s.domain.lo, set.domain_box.lo);
  EXPECT_EQ(s.domain.hi, set.domain_box.hi);
  EXPECT_FALSE(plain.domain.bounded());
  EXPECT_NE(set.to_string(), small().to_string());
  ShapeSampleSettings moved = set;
  moved.domain_box.hi[2] += 0.01;
  EXPECT_NE(moved.to_string(), set.to_string());  // a changed family box samples again

  const fs::path dir = fs::temp_directory_path() / "surfsup_shape_samples_domain_test";
  fs::create_directories(dir);
  s.save(dir / "box.h5");
  plain.save(dir / "plain.h5");
  const ShapeSamples r = ShapeSamples::load(dir / "box.h5");
  EXPECT_EQ(r.domain.lo, s.domain.lo);
  EXPECT_EQ(r.domain.hi, s.domain.hi);
  EXPECT_EQ(r.points, s.points);
  EXPECT_FALSE(ShapeSamples::load(dir / "plain.h5").domain.bounded());
  fs::remove_all(dir);
}

TEST(ShapeSamples, SaveLoadRoundTripsAndChecksTheSchema) {
  const fs::path dir = fs::temp_directory_path() / "surfsup_shape_samples_test";
  fs::create_directories(dir);
  const ShapeSamples s = sample_shape(box_mesh(), small(), "box", "lib.sh3f:box.obj");
  s.save(dir / "box.h5");
  const ShapeSamples r = ShapeSamples::load(dir / "box.h5");
  EXPECT_EQ(r.name, "box");
  EXPECT_EQ(r.source, "lib.sh3f:box.obj");
  EXPECT_EQ(r.settings, small().to_string());
  EXPECT_EQ(r.near, s.near);
  EXPECT_EQ(r.points, s.points);
  EXPECT_EQ(r.sdf, s.sdf);
  EXPECT_EQ(r.surface, s.surface);
  EXPECT_EQ(r.normals, s.normals);
  EXPECT_EQ(r.lo, s.lo);
  {
    io::H5File f = io::H5File::create(dir / "other.h5", "surfsup.something_else", 1);
    f.commit();
  }
  EXPECT_THROW(ShapeSamples::load(dir / "other.h5"), Error);
}

TEST(ShapeSamples, SettingsAreValidated) {
  ShapeSampleSettings s = small();
  s.near = 0;
  s.volume = 0;
  EXPECT_THROW(sample_shape(box_mesh(), s, "x", ""), Error);
  s = small();
  s.near_sigma = 0;
  EXPECT_THROW(sample_shape(box_mesh(), s, "x", ""), Error);
  s = small();
  s.padding = -1;
  EXPECT_THROW(sample_shape(box_mesh(), s, "x", ""), Error);
  s = small();
  s.min_thickness = -0.01;
  EXPECT_THROW(sample_shape(box_mesh(), s, "x", ""), Error);
  s = small();
  s.domain = 10;  // without a box
  EXPECT_THROW(sample_shape(box_mesh(), s, "x", ""), Error);
  s.domain_box = {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 0, 1)};  // empty
  EXPECT_THROW(sample_shape(box_mesh(), s, "x", ""), Error);
  s.domain = -1;
  s.domain_box = {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 1, 1)};
  EXPECT_THROW(sample_shape(box_mesh(), s, "x", ""), Error);
  io::TriangleMesh empty;
  EXPECT_THROW(sample_shape(empty, small(), "x", ""), Error);
}

}  // namespace
}  // namespace surfsup::sdf
