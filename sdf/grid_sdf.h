#pragma once
// GridSdf: a signed distance function stored on a regular grid and interpolated trilinearly
// (DESIGN.md, sdf/: grid SDFs built from a triangle mesh).
//
// Inside the grid box B = [origin, origin + (dims - 1) spacing], F is the trilinear interpolant
// of the node values; the cell is chosen from the plain values of the coordinates (cells are
// closed, the last cell on each axis also takes the upper face). Outside B,
// F(p) = F(clamp(p, B)) + |p - clamp(p, B)|, so F stays continuous, positive and growing away
// from the box (when the boundary nodes are positive). Templated on the scalar, so Jets give the
// exact gradient and Hessian-vector product of this interpolant (piecewise: within a cell the
// Hessian has only mixed terms). No parameters. Exactness::kBound: a trilinear interpolant of
// distances is not itself a distance (|grad F| ~ 1 away from the surface's medial axis).
//
// Files (HDF5, schema "surfsup.grid_sdf" version 1): datasets dims (int32 [3]), origin
// (float64 [3], metres), spacing (float64 [1], metres) and values (float64 [nx ny nz], x fastest:
// index = i + nx (j + ny k), metres). In TOML a grid SDF is { type = "grid", file = "<path>" }.
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <memory>
#include <string>

#include "io/mesh.h"
#include "sdf/scalar_grid.h"
#include "sdf/sdf.h"

namespace surfsup::sdf {

class GridSdf : public SdfNode<GridSdf> {
 public:
  inline static const char* const kSchema = "surfsup.grid_sdf";
  static constexpr int kSchemaVersion = 1;

  // Takes the grid of signed distances (metres). `file`: where it is stored ("" if nowhere yet).
  // Throws Error if the grid is malformed (ScalarGrid::check) or holds a non-finite value.
  explicit GridSdf(ScalarGrid grid, std::string file = "");

  // Signed distances to a closed mesh (MeshDistance; the sign from the winding number, so closed
  // parts that intersect are solid wherever one is, sdf/signed_samples.h) at the nodes of
  // grid_layout(bbox - padding, bbox + padding, spacing), bbox = the vertices' bounding box.
  // Throws Error for a bad mesh (see MeshDistance), spacing <= 0 or padding < 0.
  static std::shared_ptr<GridSdf> from_mesh(const io::TriangleMesh& mesh, double spacing, double padding);
  // The same with spacing = (longest side of the padded bounding box) / resolution.
  static std::shared_ptr<GridSdf> from_mesh_resolution(const io::TriangleMesh& mesh, int resolution, double padding);

  // Writes the grid to `path` (atomically, see io/hdf5.h) and records `path` as this SDF's file.
  void save(const std::filesystem::path& path);
  // Reads a grid written by save(). Throws Error naming the file on a missing file, another
  // schema or version, or inconsistent datasets.
  static std::shared_ptr<GridSdf> load(const std::filesystem::path& path);

  template <class T>
  T f(const Vec3<T>& p, int seed) const;

  std::string type() const override { return "grid"; }
  Exactness exactness() const override { return Exactness::kBound; }
  // The description it was built from if one was set (e.g. { type = "mesh", file, resolution,
  // padding }), else { type = "grid", file = "<path>" } (+ name if set). Throws Error if neither
  // exists (never saved or loaded: it has no file to refer to).
  toml::table to_toml() const override;
  // Records the TOML node this grid was built from, returned by to_toml().
  void set_source(toml::table source) { source_ = std::move(source); }
  // Contains {F < 0}: the cells with a negative corner (the interpolant in a cell is at least its
  // smallest corner value), grown beyond the grid box by -min(boundary node values) where those
  // are negative. An empty box at the origin if no node is negative.
  Aabb bounds() const override { return bounds_; }

  const ScalarGrid& grid() const { return grid_; }
  const std::string& file() const { return file_; }

 private:
  ScalarGrid grid_;
  std::string file_;
  toml::table source_;
  Eigen::Vector3d upper_;  // far corner of the grid box
  Aabb bounds_;
};

// What a picture sphere-traces: `solid` itself, or, where it is costly per point (prefers_batches:
// neural and DeepSDF surfaces, also under transforms and CSG), a GridSdf of its values sampled in
// one batched pass over its bounds within `box` (the whole box if unbounded), `resolution` cells
// along the longest side. Tracing a 4 x 128 sine network ray step by ray step took 2.5 min for a
// 480 x 360 picture (design) and 5.5 min for `surfsup mesh`'s 800 x 600; the grid's trilinear
// interpolant is a picture of the surface at the resolution of its mesh. Returns solid if the
// bounds miss the box.
SdfPtr sampled_if_costly(const SdfPtr& solid, const Aabb& box, int resolution);

template <class T>
T GridSdf::f(const Vec3<T>& p, int /*seed*/) const {
  const ScalarGrid& g = grid_;
  // Clamp into the box; the distance to the box (zero inside, with zero derivatives there).
  T u[3];
  int c[3];
  T out2 = cst<T>(0.0);
  const double inv_h = 1.0 / g.spacing;
  for (int k = 0; k < 3; ++k) {
    const T q = clamp(p(k), g.origin(k), upper_(k));
    const T d = p(k) - q;
    out2 += d * d;
    const T x = (q - cst<T>(g.origin(k))) * cst<T>(inv_h);  // grid coordinate in [0, dims - 1]
    const double xv = val(x);  // NaN (from a NaN point) picks cell 0, and F comes out NaN
    c[k] = xv > 0.0 ? static_cast<int>(std::min(xv, static_cast<double>(g.dims(k) - 2))) : 0;
    u[k] = x - cst<T>(static_cast<double>(c[k]));
  }
  const double* v = g.values.data();
  const Eigen::Index sx = 1, sy = g.dims.x(), sz = static_cast<Eigen::Index>(g.dims.x()) * g.dims.y();
  const Eigen::Index base = g.index(c[0], c[1], c[2]);
  // Along x on the cell's 4 x-edges, then y, then z.
  auto lerp_x = [&](Eigen::Index o) {
    const double a = v[base + o], b = v[base + o + sx];
    return T(cst<T>(a) + cst<T>(b - a) * u[0]);
  };
  const T e00 = lerp_x(0), e10 = lerp_x(sy), e01 = lerp_x(sz), e11 = lerp_x(sy + sz);
  const T f0 = e00 + (e10 - e00) * u[1];
  const T f1 = e01 + (e11 - e01) * u[1];
  return f0 + (f1 - f0) * u[2] + safe_sqrt(out2);
}

}  // namespace surfsup::sdf
