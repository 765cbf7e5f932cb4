#pragma once
// SPlisHSPlasH's volume-map boundary (Bender, Kugelstadt, Weiler & Koschier 2019, "Volume maps: an
// implicit boundary representation for SPH"; SPlisHSPlasH 2.x, SimulatorBase::initVolumeMap and
// TimeStep::computeVolumeAndBoundaryX): one boundary sample per particle and solid.
//
// With h the fluid kernel's support (4r) and F the solid's SDF:
//   gamma(y) = 1 where F(y) <= 0, W(F(y)) / W(0) where 0 < F(y) < h, 0 beyond (a kernel-shaped
//              layer of thickness h over the solid, continuous and C1 at F = 0);
//   V(x)     = 0.8 integral over |s| < h of gamma(x + s) ds     (m^3; 0.8 as the particle volume);
//   for 0 < F(x) < h: a boundary sample of volume V(x) at x_b = x - d n, n = grad F / |grad F|,
//              d = max(F + r / 2, 2r), so that
//   psi(x) = V(x) W(d),   grad_psi(x) = V(x) W'(d) n   (the force direction the solver uses; it
//              omits the variation of V and of d, as SPlisHSPlasH does);
//   psi = 0 where F <= 0 (the solver's push-out returns such particles) or F >= h.
// On a flat wall psi rises from 0 at F = 3.5r to 0.5 at F = 1.87r and 1.06 at 1.5r: a particle
// of a full first layer (half its support filled with fluid) rests at about 1.9r.
//
// F and V are stored at the nodes of a grid over the domain grown by h (+ 2 nodes for the
// spline stencil) and interpolated with tricubic Catmull-Rom splines (sph/grid_spline.h), as
// SPlisHSPlasH interpolates its own grids; n is the spline's gradient, normalised. V at a node is
// the exact value for the tangent plane at the node (a tabulated 1-D integral) plus the difference
// between the solid and that plane by quadrature on a lattice of spacing h / 8 inside the ball, so
// nodes are exact for planes; where the node spacing is a multiple of h / 8 (the solver's r = h / 4
// is) all balls sample one fine lattice and F is evaluated once per lattice point. Nodes a sample
// cannot reach hold the plane value.
#include <Eigen/Core>
#include <memory>
#include <vector>

#include "sdf/sdf.h"
#include "sph/boundary_map.h"
#include "sph/grid_spline.h"
#include "sph/kernel.h"

namespace surfsup::sph {

class SampleVolumeMap : public BoundaryMap {
 public:
  // Map of `surface` for particles of radius `particle_radius` (m) inside `domain` (bounded: the
  // container box), fluid kernel support h = 4 particle_radius, node spacing `spacing` (m).
  // Throws Error for an unbounded domain or invalid sizes.
  SampleVolumeMap(sdf::SdfPtr surface, const sdf::Aabb& domain, double particle_radius, double spacing,
                  MapQuadrature quadrature = MapQuadrature::kShared);

  bool sample(const Eigen::Vector3d& x, BoundarySample& s) const override;
  const sdf::Sdf& surface() const override { return *surface_; }

  // V(x) (m^3) of the map's nodes interpolated at x, and the plane value V for a wall at signed
  // distance phi (for checks).
  double volume(const Eigen::Vector3d& x) const;
  double plane_volume(double phi) const;
  int integrated_nodes() const { return integrated_; }
  bool shared_lattice() const { return shared_; }  // gamma tabulated on one fine lattice (spacing a multiple of h / 8)

 private:
  sdf::SdfPtr surface_;
  double r_;
  CubicKernel kernel_;
  GridSpline grid_;
  std::vector<double> F_, V_;          // per node, x fastest
  double table_step_ = 0.0;
  std::vector<double> plane_;          // plane_volume at phi_k = -h + k table_step_, k over [-h, 2h]
  int integrated_ = 0;
  bool shared_ = false;
};

// The map for (surface, domain, particle radius, spacing), built once and cached
// (cached_boundary_map, sph/boundary_map.h).
std::shared_ptr<const SampleVolumeMap> cached_sample_volume_map(const sdf::SdfPtr& surface, const sdf::Aabb& domain,
                                                                double particle_radius, double spacing);

}  // namespace surfsup::sph
