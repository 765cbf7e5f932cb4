#pragma once
// One shape's training samples for a neural SDF family (DeepSDF, Park et al. 2019, sec. 5): points
// near the surface and in a box around it, each with its signed distance, and points on the
// surface with their normals. The sign comes from sdf/signed_samples.h (winding numbers for open
// or multi-part meshes, which furniture models are).
//
// Near points are surface points moved by N(0, sigma^2) per axis, half with sigma = near_sigma
// and half with far_sigma (DeepSDF: 0.0025 and 0.025 of a unit sphere); volume points are uniform
// in the mesh's bounding box grown by `padding` on every side; domain points are uniform in the
// family's cube (family_cube below: the box every shape of the family is decoded in, which a
// stool fills only a corner of). With min_thickness > 0 the signed
// distances are those of the mesh with its thin parts thickened (sdf/signed_samples.h); the
// surface points and normals stay those of the mesh.
//
// Files (HDF5, schema "surfsup.shape_samples" version 1): datasets points (N x 3, float64, m),
// sdf (N), surface (S x 3), normals (S x 3); root attributes name, source (where the mesh came
// from), settings (the sampling settings as text: a file sampled differently is not reused),
// near (the count of near points, which come first), bounds_lo / bounds_hi (the mesh's box, m),
// and, when domain points were drawn, domain_lo / domain_hi (the family's cube, m; absent in
// files sampled without them).
#include <cstdint>
#include <filesystem>
#include <string>

#include <Eigen/Core>

#include "io/mesh.h"
#include "sdf/sdf.h"

namespace surfsup::sdf {

struct ShapeSampleSettings {
  int near = 40000, volume = 10000, surface = 10000;
  double near_sigma = 0.005, far_sigma = 0.05;  // m
  double padding = 0.05;                        // m
  // Parts thinner than this are thickened to it (sdf/signed_samples.h); 0: the mesh as it is. m.
  double min_thickness = 0.0;
  // Points uniform in domain_box, after the volume points. Without them a decoder is unconstrained
  // wherever a shape's own padded box does not reach, and grows floaters there
  // (results/sdf/chairs_v3/NOTES.md). domain_box must be bounded when domain > 0; the
  // sdf-samples command sets it to the family's cube.
  int domain = 0;
  Aabb domain_box;
  std::uint64_t seed = 1;
  // Throws Error naming the field (counts >= 0 and near + volume > 0, sigmas and padding > 0,
  // min_thickness >= 0, a bounded non-empty domain_box when domain > 0).
  void validate() const;
  // The settings as one line of text (what ShapeSamples::settings records).
  std::string to_string() const;
};

struct ShapeSamples {
  std::string name, source, settings;
  Points points;          // near points first, then volume points, then domain points
  Eigen::VectorXd sdf;    // signed distance of each, m (negative inside)
  int near = 0;
  Points surface, normals;
  Eigen::Vector3d lo = Eigen::Vector3d::Zero(), hi = Eigen::Vector3d::Zero();  // the mesh's box
  // The family's cube the domain points were drawn in; unbounded (Aabb's default) without them.
  Aabb domain;

  void save(const std::filesystem::path& path) const;
  // Throws Error naming the file for another schema, inconsistent shapes or non-finite values.
  static ShapeSamples load(const std::filesystem::path& path);
};

// The cube a family of shapes whose boxes' union is [lo, hi] is decoded in: centred on the union,
// its half side half the union's longest side times (1 + padding). m.
struct FamilyCube {
  Eigen::Vector3d centre;
  double half = 0;
  Aabb box() const { return {centre.array() - half, centre.array() + half}; }
};
FamilyCube family_cube(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, double padding);

// Samples `mesh` (metres). Throws Error for a mesh without faces of positive area, non-finite
// vertices or face indices out of range, or bad settings.
ShapeSamples sample_shape(const io::TriangleMesh& mesh, const ShapeSampleSettings& settings, std::string name,
                          std::string source);

}  // namespace surfsup::sdf
