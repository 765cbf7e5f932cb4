#pragma once
// Trajectory objectives: smooth functions of the particle positions of chosen rollout frames,
// with analytic gradients dJ/d(frame positions) for the adjoint rollout (DESIGN.md, design/).
//
// A FrameTerm is a function of one frame's positions X (N x 3, metres). A TrajectoryTerm applies
// it to a list of frames and takes the mean; a TrajectoryObjective is a weighted sum of those:
//   J = sum_k weight_k * (1 / |F_k|) sum_{t in F_k} term_k(X_t).
// Frames are indices into the rollout: 0 the initial state, steps the last; negative indices
// count from the end (-1 = steps). Duplicates are errors.
//
// Terms (TOML keys besides type / weight / frames):
//   gaussian         mean Gaussian log-likelihood of the particles (3-D, diagonal covariance):
//                      term = (1/N) sum_i log N(p_i; mean, diag(sigma^2))
//                    keys: mean = [x, y, z], sigma = s or [sx, sy, sz] (> 0)
//   ground_gaussian  2-D Gaussian log-likelihood on the ground for the particles that reached it:
//                      w_i = sigmoid((ground + band - z_i) / softness)   (smooth "has landed")
//                      l_i = log N((x_i, y_i); mean, diag(sigma^2))
//                      term = (1/N) sum_i [w_i l_i + (1 - w_i) miss]
//                    A particle still in the air counts as `miss` (default: the log-likelihood
//                    at 3 sigma, l(3 sigma) = -4.5 - log(2 pi sx sy)), so landing near the target
//                    beats staying up, and every particle has a gradient.
//                    keys: mean = [x, y], sigma = s or [sx, sy], ground = 0.0 (z of the floor),
//                    band = 0.05 (m above it that count as landed), softness = 0.01 (m), miss
//   box_fraction     smooth fraction of particles inside an axis-aligned box:
//                      term = (1/N) sum_i prod_d sigmoid((p_id - lo_d)/s) sigmoid((hi_d - p_id)/s)
//                    keys: min = [..], max = [..], softness = s (m, default 0.01)
// Every term is smooth in the positions (C-infinity), so central differences check gradients.
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "design/problem.h"

namespace surfsup::design {

using Positions = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;

class FrameTerm {
 public:
  virtual ~FrameTerm() = default;
  virtual std::string type() const = 0;
  // Value at X (N x 3, N >= 1). If dJ_dX is not null it is overwritten with dterm/dX (N x 3).
  virtual double eval(const Positions& X, Positions* dJ_dX) const = 0;
};

// Builds the FrameTerm of a spec, reading the term's own keys; keys other than type, weight,
// frames, the term's and `extra_allowed` are errors. Throws Error located at the key.
std::unique_ptr<FrameTerm> make_frame_term(const TermSpec& spec, const std::vector<std::string>& extra_allowed = {});
// The term types make_frame_term knows.
std::vector<std::string> term_types();

struct TrajectoryTerm {
  std::shared_ptr<const FrameTerm> term;
  double weight = 1.0;
  std::vector<int> frames;  // resolved: 0..steps, ascending
};

class TrajectoryObjective {
 public:
  TrajectoryObjective() = default;
  // Builds every term and resolves its frames against `steps`; Error (located) on a frame
  // outside [-(steps + 1), steps] or a duplicate.
  TrajectoryObjective(const std::vector<TermSpec>& specs, int steps);
  explicit TrajectoryObjective(std::vector<TrajectoryTerm> terms) : terms_(std::move(terms)) {}

  const std::vector<TrajectoryTerm>& terms() const { return terms_; }
  // Every frame some term reads, ascending.
  std::vector<int> frames() const;
  // The contribution of frame t to J (0 if no term reads t); dJ_dX (if not null) is overwritten
  // with its gradient (zeros if no term reads t).
  double eval_frame(int t, const Positions& X, Positions* dJ_dX) const;
  // J over a whole trajectory (frames[t] = X_t, t = 0..steps); dJ_dframes, if not null, is
  // resized to frames.size() and overwritten (zero matrices for frames no term reads).
  double eval(const std::vector<Positions>& frames, std::vector<Positions>* dJ_dframes) const;

 private:
  std::vector<TrajectoryTerm> terms_;
};

// Resolves written frame indices against `steps` (see above); Error(plain message) if invalid.
std::vector<int> resolve_frames(const std::vector<int>& frames, int steps);

}  // namespace surfsup::design
