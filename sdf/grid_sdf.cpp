#include "sdf/grid_sdf.h"

#include <algorithm>
#include <memory>

#include "core/error.h"
#include "io/hdf5.h"
#include "sdf/mesh_distance.h"
#include "sdf/signed_samples.h"

namespace surfsup::sdf {

GridSdf::GridSdf(ScalarGrid grid, std::string file) : grid_(std::move(grid)), file_(std::move(file)) {
  grid_.check("grid SDF");
  if (!grid_.values.allFinite()) fail("grid SDF: the grid holds non-finite values");
  upper_ = grid_.upper();
  const Eigen::Vector3i& n = grid_.dims;
  Eigen::Vector3i lo = n, hi = -Eigen::Vector3i::Ones();
  double boundary_min = 0.0;
  for (int k = 0; k < n.z(); ++k)
    for (int j = 0; j < n.y(); ++j)
      for (int i = 0; i < n.x(); ++i) {
        const double v = grid_.at(i, j, k);
        if (v >= 0.0) continue;
        const Eigen::Vector3i ijk(i, j, k);
        lo = lo.cwiseMin(ijk);
        hi = hi.cwiseMax(ijk);
        if (i == 0 || j == 0 || k == 0 || i == n.x() - 1 || j == n.y() - 1 || k == n.z() - 1)
          boundary_min = std::min(boundary_min, v);
      }
  if (hi.x() < 0) {
    bounds_ = {grid_.origin, grid_.origin};
  } else {
    lo = (lo - Eigen::Vector3i::Ones()).cwiseMax(0);
    hi = (hi + Eigen::Vector3i::Ones()).cwiseMin(n - Eigen::Vector3i::Ones());
    const Eigen::Vector3d margin = Eigen::Vector3d::Constant(-boundary_min);
    bounds_ = {grid_.node(lo.x(), lo.y(), lo.z()) - margin, grid_.node(hi.x(), hi.y(), hi.z()) + margin};
  }
}

std::shared_ptr<GridSdf> GridSdf::from_mesh(const io::TriangleMesh& mesh, double spacing, double padding) {
  if (!(padding >= 0.0) || !std::isfinite(padding)) fail("grid SDF from mesh: padding {} must be >= 0", padding);
  MeshDistance md(mesh);  // validates the mesh
  const Eigen::Vector3d lo = mesh.vertices.colwise().minCoeff().transpose();
  const Eigen::Vector3d hi = mesh.vertices.colwise().maxCoeff().transpose();
  const Eigen::Vector3d pad = Eigen::Vector3d::Constant(padding);
  ScalarGrid g = grid_layout(lo - pad, hi + pad, spacing);
  // The winding number's sign (sdf/signed_samples.h): a closed mesh of intersecting parts is solid wherever one is.
  sample_values([&md](const Points& p, Eigen::VectorXd& d) { d = signed_distances(md, p); }, g);
  return std::make_shared<GridSdf>(std::move(g));
}

std::shared_ptr<GridSdf> GridSdf::from_mesh_resolution(const io::TriangleMesh& mesh, int resolution, double padding) {
  if (resolution < 1) fail("grid SDF from mesh: resolution {} must be at least 1", resolution);
  if (mesh.vertices.rows() == 0) fail("grid SDF from mesh: the mesh has no vertices");
  const double longest = (mesh.vertices.colwise().maxCoeff() - mesh.vertices.colwise().minCoeff()).maxCoeff();
  return from_mesh(mesh, (longest + 2.0 * padding) / resolution, padding);
}

void GridSdf::save(const std::filesystem::path& path) {
  io::H5File file = io::H5File::create(path, kSchema, kSchemaVersion);
  file.write("dims", grid_.dims);
  file.write("origin", grid_.origin);
  file.write("spacing", std::vector<double>{grid_.spacing});
  io::Dataset values = file.write("values", grid_.values, io::Compression::kGzip);
  values.set_attr("layout", std::string("x fastest: index = i + nx * (j + ny * k)"));
  file.set_attr("units", std::string("metres"));
  file.commit();
  file_ = path.string();
}

std::shared_ptr<GridSdf> GridSdf::load(const std::filesystem::path& path) {
  const io::H5File file = io::H5File::open(path, kSchema, kSchemaVersion);
  ScalarGrid g;
  g.dims = file.read<Eigen::Vector3i>("dims");
  g.origin = file.read<Eigen::Vector3d>("origin");
  const auto spacing = file.read<std::vector<double>>("spacing");
  if (spacing.size() != 1) fail("{}: dataset spacing has {} elements, expected 1", file.where(), spacing.size());
  g.spacing = spacing[0];
  g.values = file.read<Eigen::VectorXd>("values");
  try {
    return std::make_shared<GridSdf>(std::move(g), path.string());
  } catch (const std::exception& e) {
    rethrow_with_context(file.where(), e);
  }
}

toml::table GridSdf::to_toml() const {
  if (!source_.empty()) {
    toml::table t = source_;
    if (!name().empty()) t.insert_or_assign("name", name());
    return t;
  }
  if (file_.empty())
    fail("grid SDF: save the grid to a file first (GridSdf::save); its TOML form refers to the file");
  toml::table t;
  t.insert("type", "grid");
  if (!name().empty()) t.insert("name", name());
  t.insert("file", file_);
  return t;
}

SdfPtr sampled_if_costly(const SdfPtr& solid, const Aabb& box, int resolution) {
  if (!solid->prefers_batches()) return solid;
  Aabb b = solid->bounds();
  if (!b.bounded()) b = box;
  b.lo = b.lo.cwiseMax(box.lo);
  b.hi = b.hi.cwiseMin(box.hi);
  if ((b.hi.array() <= b.lo.array()).any()) return solid;
  return std::make_shared<GridSdf>(sample_grid(*solid, b.lo, b.hi, resolution));
}

}  // namespace surfsup::sdf
