#pragma once
// Volume maps: the boundary's contribution to SPH densities, precomputed on a grid per solid
// (after Bender, Kugelstadt, Weiler & Koschier 2019, "Volume maps: an implicit boundary
// representation for SPH", and the density maps of Koschier & Bender 2017).
//
// A static solid S = {F < 0} (any Sdf: exact or a bound, meshes included) adds to the normalised
// density of a particle at x the kernel-weighted volume of the solid around it,
//   psi(x) = integral over S of W(x - y) dy          (in [0, 1]; 1/2 on a flat wall),
// which is what the solid would contribute if it were filled with fluid at rest density; its
// gradient gives the boundary's pressure force. psi is a convolution of the solid's indicator
// with the C2 kernel, hence smooth even at concave corners and edges (container corners, the
// axis of a funnel's opening) where F itself has kinks. It is integrated numerically at the nodes
// of a grid and interpolated with tricubic Catmull-Rom splines (C1), whose exact gradient is
// used, so that the density predicted by the solver and the force it applies agree.
// (The paper's single boundary sample V(x) W(x - x_b) approximates the same integral; storing the
// integral itself avoids its closest-point heuristics.)
//
// Node values: psi_plane(F(x)), the exact integral for the tangent plane at x (PlaneIntegral),
// plus the difference between the solid and that plane by quadrature — points s on a lattice of
// spacing d = h / 8 inside the kernel ball, weights W(s) normalised to sum to one, times the
// smoothed indicators clamp(1/2 - F(x+s) / d, 0, 1) and clamp(1/2 - (F(x) + n . s) / d, 0, 1). The
// lattice error cancels where the wall is locally flat, so nodes are exact for planes and the
// spline's interpolation error is all that remains there. Nodes with F > h + 2 spacing get psi = 0
// and nodes with F < -(h + 2 spacing) get psi = 1 without quadrature.
//
// Where the node spacing is a whole multiple of d (the solver's set-up: spacing r, d = h / 8 =
// r / 4 with the boundary kernel's h = 2r), the balls of all nodes sample one fine lattice. Quadrature::kShared tabulates F on it
// once and evaluates F(x + s) itself only where the tabulated value lies within d / 2 (plus a
// margin of 1e-4 d) of the indicator's ramp; elsewhere clamp(1/2 - F / d, 0, 1) is exactly 0 or 1,
// as the direct evaluation gives, so the map is bitwise that of Quadrature::kDirect, which
// evaluates F at every point of every ball (the reference, and the fallback for other spacings).
// This assumes only that F is continuous over the rounding error of a coordinate (~1e-16 m).
#include <Eigen/Core>
#include <memory>
#include <vector>

#include "sdf/sdf.h"
#include "sph/boundary_map.h"
#include "sph/grid_spline.h"
#include "sph/kernel.h"

namespace surfsup::sph {

// psi_plane(d) = integral of W over the half-space beyond a wall at signed distance d from x
// (d < 0: x inside the solid), and its derivative; tabulated on [-h, h].
class PlaneIntegral {
 public:
  explicit PlaneIntegral(const CubicKernel& kernel);
  double psi(double d) const;
  double dpsi(double d) const;  // = -A(|d|), A(z) the kernel integrated over a plane at distance z

 private:
  double h_, step_;
  std::vector<double> psi_, area_;  // at d_k = -h + k step
};

class VolumeMap : public BoundaryMap {
 public:
  using Quadrature = MapQuadrature;

  // Map of `surface` for particles inside `domain` (bounded: the container box). `kernel`: the
  // kernel of the integral (the solver passes one of half the fluid's support, sph/dfsph.h).
  // `spacing`: node spacing of the grid (m). `offset` (m, in [0, 2 h)): the solid is grown by it
  // for the density (F is replaced by F - offset), which keeps particle centres off the true
  // surface: a particle at the wall sees more than half a kernel of solid and is pushed back before
  // it reaches F = 0.
  // Throws Error for an unbounded domain or invalid sizes.
  VolumeMap(sdf::SdfPtr surface, const sdf::Aabb& domain, const CubicKernel& kernel, double spacing,
            double offset = 0.0, Quadrature quadrature = Quadrature::kShared);

  using Sample = BoundarySample;  // grad_psi: the exact gradient of the interpolated psi
  // True if the solid contributes at x (psi > 0 at some interpolation node); false (psi = 0)
  // otherwise, also outside the grid (farther than h from the solid).
  bool sample(const Eigen::Vector3d& x, Sample& s) const override;

  const sdf::Sdf& surface() const override { return *surface_; }
  double support() const { return h_; }
  int integrated_nodes() const { return integrated_; }
  // Whether the shared fine lattice was used (kShared with a spacing that allows it), and how many
  // quadrature points had F evaluated at them (kDirect: every point of every integrated node's ball;
  // the fine lattice's own points not counted).
  bool shared_lattice() const { return shared_; }
  long long quadrature_evaluations() const { return evaluations_; }
  const std::vector<double>& node_values() const { return psi_; }  // psi per node, x fastest

 private:
  sdf::SdfPtr surface_;
  double h_;
  GridSpline grid_;
  std::vector<double> psi_;  // per node, x fastest
  int integrated_ = 0;
  bool shared_ = false;
  long long evaluations_ = 0;
};

// The map for (surface, domain, kernel support, spacing, offset), built once and cached
// (cached_boundary_map, sph/boundary_map.h).
std::shared_ptr<const VolumeMap> cached_volume_map(const sdf::SdfPtr& surface, const sdf::Aabb& domain,
                                                   const CubicKernel& kernel, double spacing, double offset);

}  // namespace surfsup::sph
