#include "model/metrics.h"

#include <limits>

#include "core/error.h"

namespace surfsup::model {

double mean_nearest_distance(const Positions& a, const Positions& b) {
  if (a.rows() == 0 || b.rows() == 0) fail("mean_nearest_distance: empty cloud ({} and {} points)", a.rows(), b.rows());
  // Column-wise copies of b so the inner loop is a contiguous, vectorised pass.
  const Eigen::VectorXd bx = b.col(0), by = b.col(1), bz = b.col(2);
  double sum = 0.0;
  for (Eigen::Index i = 0; i < a.rows(); ++i) {
    const double d2 = ((bx.array() - a(i, 0)).square() + (by.array() - a(i, 1)).square() +
                       (bz.array() - a(i, 2)).square())
                          .minCoeff();
    sum += std::sqrt(d2);
  }
  return sum / static_cast<double>(a.rows());
}

double chamfer_distance(const Positions& a, const Positions& b) {
  return mean_nearest_distance(a, b) + mean_nearest_distance(b, a);
}

MetricsAccumulator::MetricsAccumulator(const sdf::Sdf* surface, double alpha) : surface_(surface), alpha_(alpha) {
  if (!(alpha > 0)) fail("metrics: alpha = {} must be positive", alpha);
}

namespace {
Positions rows_where_below(const Positions& p, const Eigen::VectorXd& f, double limit) {
  Positions out((f.array() < limit).count(), 3);
  Eigen::Index k = 0;
  for (Eigen::Index i = 0; i < p.rows(); ++i)
    if (f[i] < limit) out.row(k++) = p.row(i);
  return out;
}
}  // namespace

void MetricsAccumulator::add_frame(const Positions& predicted, const Positions& truth) {
  const double chamfer = chamfer_distance(predicted, truth);
  chamfer_sum_ += chamfer;
  ++m_.frames;
  m_.chamfer_by_frame.push_back(chamfer);
  m_.chamfer_surface_by_frame.push_back(std::numeric_limits<double>::quiet_NaN());
  if (!surface_) return;
  surface_->values(predicted, f_pred_);
  surface_->values(truth, f_true_);
  for (Eigen::Index i = 0; i < f_pred_.size(); ++i) {
    if (f_pred_[i] < 0) {
      ++m_.inside;
      f_inside_sum_ += f_pred_[i];
    }
  }
  const Positions near_pred = rows_where_below(predicted, f_pred_, alpha_);
  const Positions near_true = rows_where_below(truth, f_true_, alpha_);
  if (near_pred.rows() == 0 || near_true.rows() == 0) {
    ++m_.chamfer_surface_empty;
    m_.surface_missed += near_pred.rows() == 0 && near_true.rows() > 0;
    m_.surface_extra += near_true.rows() == 0 && near_pred.rows() > 0;
    return;
  }
  const double surface = chamfer_distance(near_pred, near_true);
  m_.chamfer_surface += surface;
  m_.chamfer_surface_by_frame.back() = surface;
}

RolloutMetrics MetricsAccumulator::result() const {
  RolloutMetrics r = m_;
  r.mean_chamfer = m_.frames > 0 ? chamfer_sum_ / m_.frames : 0.0;
  r.mean_f_inside = m_.inside > 0 ? f_inside_sum_ / static_cast<double>(m_.inside) : 0.0;
  return r;
}

}  // namespace surfsup::model
