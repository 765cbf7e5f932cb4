#pragma once
// DFSPH (Bender & Koschier 2015/2017, constants as in SPlisHSPlasH) with volume-map boundaries
// (sph/boundary_map.h).
//
// Per time step (SPlisHSPlasH's order): neighbour search; densities rho_i / rho0 =
// V sum_j W_ij (self included) + sum_b psi_b(x_i) and the DFSPH factors; divergence-free solve
// (dDensity/dt -> 0, warm-started); CFL time step dt = cfl 2r / v_max, capped so that steps land
// exactly on the frame times (a frame is split into equal steps); non-pressure forces: gravity,
// XSPH v_i += xsph sum_j (V / rho_j) (v_j - v_i) W_ij (per step, so its effect grows with the
// step count) and the standard SPH viscosity of SPlisHSPlasH (kinematic viscosity nu, below);
// boundaries are free-slip; constant-density solve (predicted rho / rho0 -> 1, warm-started, only
// compression counts); x += dt v; push-out safety net.
// Particle volume V = 0.8 (2r)^3 (SPlisHSPlasH; the lattice of spacing 2r starts at 0.8 rho0 and
// settles), support h = 4r, tolerances: mean density error 0.01 %, mean divergence error per step
// 0.1 %. In both solvers a stiffness c_i (m^2/s) changes velocities by
//   dv_i = -sum_j V (c_i + c_j) grad W_ij - c_i sum_b grad psi_b,
// and the warm start applies half of last step's accumulated c (scaled by dt / dt_previous) first,
// except for sparse particles (fewer than 20 fluid and boundary neighbours, as the divergence
// solver's clamp): their contacts are impulses, not a standing pressure, and re-applying a bounce's
// stiffness in the next step made a lone particle trapped under a funnel gain energy at every
// bounce (55 m/s in funnels test scene 73; 22.6 m/s without it, particle-frames above 8 m/s
// 231 -> 23).
//
// Standoff (docs/architecture.md, "SPH standoff"): a fluid particle's centre keeps about one
// particle diameter off every solid, container walls and surfaces alike, as in SPlisHSPlasH.
//  - Densities and boundary forces (boundary_model): kSample (default), SPlisHSPlasH's volume map
//    with one boundary sample per particle and solid (sph/sample_volume_map.h): a full first layer
//    rests at about 2r, films and lone particles at 1.6-1.8 r. kIntegral (ground truth v2): psi_b is
//    the integral over the solid grown by boundary_offset = 2r of a cubic kernel with half the
//    fluid's support, boundary_support = 2r (sph/volume_map.h): psi rises from 0 to 1 over F in
//    [4r, 0], a full layer rests at about 2.5 r, a lone particle at about 1.5 r; softer than the
//    sample, it lands a falling block 20 ms late against SPlisHSPlasH (docs/architecture.md).
//  - Push-out: after each step a particle whose exact F is below push_out_standoff = r for some
//    boundary is moved along grad F to F = r and loses its velocity into the solid (counted per
//    frame). With either boundary model it does not fire in the tests; it is the safety net.
// Viscosity: XSPH plus SPlisHSPlasH's standard SPH viscosity
//   dv_i = dt 10 nu sum_j (V / rho_j) (v_ij . x_ij) / (|x_ij|^2 + 0.01 h^2) grad W_ij,
// with nu an artificial (numerical) viscosity that scales with the resolution as Monaghan's does,
// nu = (alpha c) h_s / 10 (3-D), h_s = 2r the smoothing length (support 2 h_s) and alpha c =
// artificial_viscosity (m/s). The default 2 m/s gives nu = 0.01 m^2/s at r = 0.025 m, the value of
// SPlisHSPlasH's example scenes, which damps drop_on_sphere's slosh to SPlisHSPlasH's centre of
// mass at 0.7-1.0 s; at the dam break's r = 5 mm it is 0.002 m^2/s and the front stays within
// 7.3 % of Martin & Moyce (a fixed 0.01 m^2/s, 10^4 times water's, slows it by 14.5 %;
// results/sph/standoff.md). Explicit, so dt <= 0.125 (2r)^2 / nu (Morris et al. 1997).
// Determinism: every parallel loop writes per-particle values only; all reductions are serial in
// particle order, so results are bitwise identical for any OpenMP thread count. Particle i keeps
// index i for the whole run (stable ids).
#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "sdf/sdf.h"
#include "sph/kernel.h"
#include "sph/neighbor_search.h"
#include "sph/boundary_map.h"
#include "sph/volume_map.h"

namespace surfsup::sph {

// How solids enter densities and pressure forces: the kernel integral over the grown solid
// (sph/volume_map.h) or SPlisHSPlasH's single boundary sample (sph/sample_volume_map.h).
enum class BoundaryModel { kIntegral, kSample };
const char* to_string(BoundaryModel m);                                   // "integral", "sample"
std::optional<BoundaryModel> boundary_model_from_string(std::string_view name);  // nullopt if unknown

struct SolverSettings {
  double particle_radius = 0.025;              // r (m)
  double rest_density = 1000.0;                // rho0 (kg/m^3)
  double frame_dt = 0.005;                     // output frame spacing (s); also the largest step
  double cfl = 0.4;                            // dt <= cfl * 2r / v_max
  double min_dt = 1e-6;                        // below this the run stops (status)
  double max_density_error = 1e-4;             // mean relative compression (0.01 %)
  double max_divergence_error = 1e-3;          // mean relative density change per step (0.1 %)
  int min_iterations = 2;
  int max_iterations = 100;
  int min_divergence_iterations = 1;
  int max_divergence_iterations = 100;
  bool divergence_solver = true;
  bool warm_start = true;
  double xsph = 0.01;                          // XSPH viscosity coefficient (dimensionless)
  double artificial_viscosity = 2.0;           // alpha c (m/s): nu = alpha c 2r / 10 (0: off)
  Eigen::Vector3d gravity{0.0, 0.0, -9.81};
  double map_spacing = 0.0;                    // volume-map node spacing (m); 0 = r
  double boundary_offset = 2.0;                // particle centres start at least this many r off every solid;
                                               // kIntegral: solids grown by it for densities and forces
  double push_out_standoff = 1.0;              // push-out: centres with F < this many r are moved to it
  double boundary_support = 2.0;               // kIntegral: kernel support of the boundary integral (r)
  BoundaryModel boundary_model = BoundaryModel::kSample;

  double support() const { return 4.0 * particle_radius; }
  double particle_volume() const { return 0.8 * 8.0 * particle_radius * particle_radius * particle_radius; }
  // nu (m^2/s) of the standard viscosity.
  double kinematic_viscosity() const { return artificial_viscosity * 2.0 * particle_radius / 10.0; }
  // Throws Error naming the first invalid setting.
  void validate() const;
};

// Particle centres filling the box [lo, hi] on a cubic lattice of spacing 2r:
// n = round(extent / 2r) - 1 per axis (at least 1), centred in the box (as SPlisHSPlasH's regular
// fluid blocks). Error if the box is inverted or smaller than 2r.
Positions block_particles(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, double r);
// The number of particles block_particles gives, as a double (no overflow for any finite box; 0 if
// the box is smaller than 2r on an axis).
double block_particle_count(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, double r);

enum class RunStatus { kOk, kNonFinite, kTimeStepTooSmall };
const char* to_string(RunStatus s);

struct FrameDiagnostics {
  int frame = 0;                        // index of the frame reached (time = frame * frame_dt)
  double time = 0.0;
  int steps = 0;                        // time steps in this frame
  int pressure_iterations = 0;          // summed over the frame's steps
  int divergence_iterations = 0;
  double avg_density_error = 0.0;       // mean of max(rho / rho0 - 1, 0) at the frame's positions
  double max_density_error = 0.0;       // max of the same
  double max_speed = 0.0;               // m/s
  int pushed_out = 0;                   // push-out corrections in this frame
  RunStatus status = RunStatus::kOk;
};

class Solver {
 public:
  // `container`: the fluid box (walls on all sides). `surfaces`: rigid solids (may be empty).
  // x0, v0: N x 3 initial positions and velocities. Error on invalid settings, sizes, or
  // particles outside the container or closer to a solid than the boundary offset (inside the
  // grown solid, where the first pressure solve would blow the particle away).
  Solver(const SolverSettings& settings, const sdf::Aabb& container, std::vector<sdf::SdfPtr> surfaces,
         Positions x0, Positions v0);

  // Advances exactly one frame (to (frame + 1) * frame_dt). After a non-Ok status the state is
  // frozen and further calls return that status without stepping.
  FrameDiagnostics step_frame();

  const Positions& positions() const { return x_; }
  const Positions& velocities() const { return v_; }
  // rho / rho0 per particle at the current positions.
  const std::vector<double>& densities() const { return rho_; }
  int num_particles() const { return static_cast<int>(x_.rows()); }
  int frame() const { return frame_; }
  double time() const { return frame_ * settings_.frame_dt; }
  std::int64_t total_steps() const { return total_steps_; }
  RunStatus status() const { return status_; }
  const SolverSettings& settings() const { return settings_; }
  // Volume maps: [0] the container walls, then the surfaces in order.
  const std::vector<std::shared_ptr<const BoundaryMap>>& boundaries() const { return maps_; }
  // Smallest exact F over all particles for boundary b (for checks).
  double min_sdf(std::size_t b) const;

 private:
  void prepare();  // neighbours, kernel pairs, boundary samples, densities, factors at x_
  void compute_density_change(std::vector<double>& out) const;
  void apply_stiffness(const std::vector<double>& c);
  // Applies half of last step's accumulated stiffness `acc`, scaled to dt, and restarts `acc`
  // from it (or zeroes it when warm starts are off or there was no previous step).
  void warm_start(double dt, std::vector<double>& acc);
  int divergence_solve(double dt);
  int pressure_solve(double dt);
  int push_out();
  void step(double dt);
  double cfl_dt() const;

  SolverSettings settings_;
  CubicKernel kernel_;
  sdf::Aabb container_;
  std::vector<std::shared_ptr<const BoundaryMap>> maps_;
  NeighborSearch search_;
  Positions x_, v_;
  bool prepared_ = false;
  std::vector<double> pair_w_;     // per neighbour pair
  std::vector<double> pair_grad_;  // 3 per neighbour pair (grad W_ij)
  std::vector<double> bnd_w_;      // sum_b V_b W_ib per particle
  std::vector<double> bnd_grad_;   // 3 per particle: sum_b V_b grad W_ib
  std::vector<int> bnd_count_;     // boundaries within the support
  std::vector<double> rho_, alpha_, adv_, c_, cv_acc_, cp_acc_, tmp_;
  double last_dt_ = 0.0;
  int frame_ = 0;
  std::int64_t total_steps_ = 0;
  RunStatus status_ = RunStatus::kOk;
  int frame_pressure_iterations_ = 0, frame_divergence_iterations_ = 0, frame_pushed_ = 0;
};

}  // namespace surfsup::sph
