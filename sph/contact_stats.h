#pragma once
// Contact statistics of a trajectory: how close particle centres come to each solid, where the
// water's centre of mass is, and how much of it is up high — the figures by which issue 20 compares
// the ground truth with SPlisHSPlasH (`surfsup contact`, results/sph/standoff.md).
//
// Per frame k (time k dt), over all particles:
//   floor_min, floor_p01   smallest and 1st-percentile height z - container.lo.z (m)
//   wall_min               smallest distance to the four side walls (m)
//   max_x                  largest x (m; the table's "largest x in the container")
//   surface_min            smallest F of the rigid surfaces' union (m; +inf without surfaces)
//   com_z                  mean z (m)
//   above                  share of particles with z > `above_height`
//   kinetic                mean 1/2 |v|^2 (J/kg), v from central frame differences (one-sided at
//                          the ends; 0 for a single frame)
#include <limits>
#include <vector>

#include "sph/trajectory.h"

namespace surfsup::sph {

struct ContactFrame {
  double time = 0.0;
  double floor_min = 0.0, floor_p01 = 0.0, wall_min = 0.0, max_x = 0.0;
  double surface_min = std::numeric_limits<double>::infinity();
  double com_z = 0.0, above = 0.0, kinetic = 0.0;
};

// Error if the trajectory has no frames or its surface TOML does not parse.
std::vector<ContactFrame> contact_series(const Trajectory& t, double above_height);

// Smallest value of `field` over the frames with time >= t0 - 1e-9 (+inf if none).
double min_after(const std::vector<ContactFrame>& s, double t0, double ContactFrame::*field);
// Largest value likewise (-inf if none).
double max_after(const std::vector<ContactFrame>& s, double t0, double ContactFrame::*field);
// The frame nearest to time t. Error if the series is empty.
const ContactFrame& at_time(const std::vector<ContactFrame>& s, double t);

}  // namespace surfsup::sph
