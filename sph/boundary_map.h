#pragma once
// A static solid's contribution to the SPH densities and pressure forces of the fluid particles
// near it, precomputed on a grid (sph/volume_map.h: the kernel integral over the solid;
// sph/sample_volume_map.h: SPlisHSPlasH's single boundary sample). The solver (sph/dfsph.h) uses
// psi in the density rho_i / rho0 = V sum_j W_ij + sum_b psi_b(x_i), and grad_psi both to predict
// density changes and as the direction of the boundary's pressure force, so the two agree.
#include <Eigen/Core>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "sdf/sdf.h"

namespace surfsup::sph {

// How a map integrates its nodes: on one fine lattice shared by all nodes' balls (where the node
// spacing allows it; F evaluated once per lattice point) or by evaluating F at every point of every
// ball (the reference).
enum class MapQuadrature { kShared, kDirect };

struct BoundarySample {
  double psi = 0.0;                                    // boundary density contribution (dimensionless)
  Eigen::Vector3d grad_psi = Eigen::Vector3d::Zero();  // its gradient used by the solver (1/m; points into the solid)
};

class BoundaryMap {
 public:
  virtual ~BoundaryMap() = default;
  // Fills `s` and returns true where the solid contributes at x; returns false (psi = 0, `s`
  // unspecified) elsewhere, also outside the grid.
  virtual bool sample(const Eigen::Vector3d& x, BoundarySample& s) const = 0;
  // The solid's exact SDF (the push-out and the solver's checks evaluate it).
  virtual const sdf::Sdf& surface() const = 0;
};

// Maps are built once per (model, surface, domain, numbers) and kept in an in-memory cache
// (thread-safe) of the 16 most recently used: a dataset's container map, looked up by every scene,
// stays. boundary_map_key gives the key, "" where the surface's TOML form cannot be written (an
// unsaved grid); cached_boundary_map returns the cached map for `key` or the one `build` makes
// (kept unless `key` is "").
std::string boundary_map_key(const char* model, const sdf::Sdf& surface, const sdf::Aabb& domain, const std::vector<double>& numbers);
std::shared_ptr<const BoundaryMap> cached_boundary_map(const std::string& key,
                                                       const std::function<std::shared_ptr<const BoundaryMap>()>& build);

}  // namespace surfsup::sph
