#include "sdf/shape_samples.h"

#include <cmath>

#include <fmt/format.h>

#include "core/error.h"
#include "io/hdf5.h"
#include "sdf/mesh_distance.h"
#include "sdf/signed_samples.h"
#include "sdf/surface_sampling.h"

namespace surfsup::sdf {

namespace {
bool has_volume(const Aabb& b) { return b.bounded() && (b.hi.array() > b.lo.array()).all(); }
}  // namespace

void ShapeSampleSettings::validate() const {
  if (near < 0) fail("samples: near = {}: must be >= 0", near);
  if (volume < 0) fail("samples: volume = {}: must be >= 0", volume);
  if (surface < 0) fail("samples: surface = {}: must be >= 0", surface);
  if (near + volume == 0) fail("samples: near + volume must be positive");
  if (!(near_sigma > 0)) fail("samples: near_sigma = {}: must be positive (m)", near_sigma);
  if (!(far_sigma > 0)) fail("samples: far_sigma = {}: must be positive (m)", far_sigma);
  if (!(padding > 0)) fail("samples: padding = {}: must be positive (m)", padding);
  if (!(min_thickness >= 0) || !std::isfinite(min_thickness))
    fail("samples: min_thickness = {}: must be >= 0 and finite (m)", min_thickness);
  if (domain < 0) fail("samples: domain = {}: must be >= 0", domain);
  if (domain > 0 && !has_volume(domain_box))
    fail("samples: domain = {} needs a bounded, non-empty domain box", domain);
}

std::string ShapeSampleSettings::to_string() const {
  // min_thickness and domain only when set, so samples made before they existed keep their
  // settings string; the domain's box is part of it (a changed family box samples again).
  const Aabb& b = domain_box;
  return fmt::format("near={} volume={} surface={} near_sigma={} far_sigma={} padding={}{}{} seed={}", near, volume,
                     surface, near_sigma, far_sigma, padding,
                     min_thickness > 0 ? fmt::format(" min_thickness={}", min_thickness) : std::string(),
                     domain > 0 ? fmt::format(" domain={} in [{:.17g} {:.17g} {:.17g}, {:.17g} {:.17g} {:.17g}]", domain, b.lo[0],
                                              b.lo[1], b.lo[2], b.hi[0], b.hi[1], b.hi[2])
                                : std::string(),
                     seed);
}

FamilyCube family_cube(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, double padding) {
  return {0.5 * (lo + hi), 0.5 * (hi - lo).maxCoeff() * (1.0 + padding)};
}

ShapeSamples sample_shape(const io::TriangleMesh& mesh, const ShapeSampleSettings& settings, std::string name,
                          std::string source) {
  settings.validate();
  const MeshDistance md(mesh, false);  // checks the faces and vertices
  ShapeSamples s;
  s.name = std::move(name);
  s.source = std::move(source);
  s.settings = settings.to_string();
  s.lo = mesh.vertices.colwise().minCoeff().transpose();
  s.hi = mesh.vertices.colwise().maxCoeff().transpose();
  const std::uint64_t seed = settings.seed;
  const Points base = sample_surface(mesh, settings.near, mix_seed(seed, 1));
  const Points near = jitter(base, settings.near_sigma, settings.far_sigma, mix_seed(seed, 2));
  const Eigen::Vector3d pad = Eigen::Vector3d::Constant(settings.padding);
  const Points vol = uniform_box(settings.volume, s.lo - pad, s.hi + pad, mix_seed(seed, 3));
  Points dom(0, 3);
  if (settings.domain > 0) {
    dom = uniform_box(settings.domain, settings.domain_box.lo, settings.domain_box.hi, mix_seed(seed, 5));
    s.domain = settings.domain_box;
  }
  s.near = settings.near;
  s.points.resize(near.rows() + vol.rows() + dom.rows(), 3);
  s.points << near, vol, dom;
  s.sdf = signed_distances(md, s.points, settings.min_thickness);
  const SurfaceSamples surf = sample_surface_with_normals(mesh, settings.surface, mix_seed(seed, 4));
  s.surface = surf.points;
  s.normals = surf.normals;
  return s;
}

namespace {
constexpr const char* kSchema = "surfsup.shape_samples";
constexpr int kVersion = 1;
}  // namespace

void ShapeSamples::save(const std::filesystem::path& path) const {
  io::H5File f = io::H5File::create(path, kSchema, kVersion);
  f.set_attr("name", name);
  f.set_attr("source", source);
  f.set_attr("settings", settings);
  f.set_attr("near", near);
  f.set_attr("bounds_lo", std::vector<double>(lo.data(), lo.data() + 3));
  f.set_attr("bounds_hi", std::vector<double>(hi.data(), hi.data() + 3));
  if (domain.bounded()) {
    f.set_attr("domain_lo", std::vector<double>(domain.lo.data(), domain.lo.data() + 3));
    f.set_attr("domain_hi", std::vector<double>(domain.hi.data(), domain.hi.data() + 3));
  }
  f.write("points", points, io::Compression::kGzip);
  f.write("sdf", sdf, io::Compression::kGzip);
  f.write("surface", surface, io::Compression::kGzip);
  f.write("normals", normals, io::Compression::kGzip);
  f.commit();
}

ShapeSamples ShapeSamples::load(const std::filesystem::path& path) {
  const io::H5File f = io::H5File::open(path, kSchema, kVersion);
  ShapeSamples s;
  s.name = f.get_attr<std::string>("name");
  s.source = f.get_attr<std::string>("source");
  s.settings = f.get_attr<std::string>("settings");
  s.near = f.get_attr<int>("near");
  const std::vector<double> lo = f.get_attr<std::vector<double>>("bounds_lo"), hi = f.get_attr<std::vector<double>>("bounds_hi");
  if (lo.size() != 3 || hi.size() != 3) fail("{}: bounds_lo and bounds_hi must hold 3 numbers", path.string());
  s.lo = Eigen::Vector3d(lo[0], lo[1], lo[2]);
  s.hi = Eigen::Vector3d(hi[0], hi[1], hi[2]);
  if (f.has_attr("domain_lo") || f.has_attr("domain_hi")) {
    const std::vector<double> dl = f.get_attr<std::vector<double>>("domain_lo"), dh = f.get_attr<std::vector<double>>("domain_hi");
    if (dl.size() != 3 || dh.size() != 3) fail("{}: domain_lo and domain_hi must hold 3 numbers", path.string());
    s.domain = {Eigen::Vector3d(dl[0], dl[1], dl[2]), Eigen::Vector3d(dh[0], dh[1], dh[2])};
    if (!has_volume(s.domain))
      fail("{}: domain_lo and domain_hi do not make a non-empty box", path.string());
  }
  s.points = f.read<Points>("points");
  s.sdf = f.read<Eigen::VectorXd>("sdf");
  s.surface = f.read<Points>("surface");
  s.normals = f.read<Points>("normals");
  if (s.sdf.size() != s.points.rows()) fail("{}: {} points but {} signed distances", path.string(), s.points.rows(), s.sdf.size());
  if (s.normals.rows() != s.surface.rows()) fail("{}: {} surface points but {} normals", path.string(), s.surface.rows(), s.normals.rows());
  if (s.near < 0 || s.near > s.points.rows()) fail("{}: near = {} with {} points", path.string(), s.near, s.points.rows());
  if (!s.points.allFinite() || !s.sdf.allFinite() || !s.surface.allFinite() || !s.normals.allFinite())
    fail("{}: non-finite values", path.string());
  return s;
}

}  // namespace surfsup::sdf
