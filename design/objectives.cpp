#include "design/objectives.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <fmt/format.h>

#include "core/error.h"
#include "core/toml_reader.h"

namespace surfsup::design {
namespace {

// Numerically safe logistic function and its derivative s (1 - s).
double sigmoid(double t) {
  if (t >= 0) return 1.0 / (1.0 + std::exp(-t));
  const double e = std::exp(t);
  return e / (1.0 + e);
}

// sigma = s or [s_1, .., s_n], every entry > 0.
Eigen::VectorXd read_sigma(const TomlReader& t, int n) {
  Eigen::VectorXd s(n);
  const toml::node* node = t.table().get("sigma");
  if (node && node->as_array()) {
    const std::vector<double> v = t.numbers("sigma", static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) s[i] = v[static_cast<std::size_t>(i)];
  } else {
    s.setConstant(t.number("sigma"));
  }
  if (!(s.array() > 0).all() || !s.allFinite()) t.fail_at("sigma", "must be positive and finite");
  return s;
}

Eigen::VectorXd read_vec(const TomlReader& t, std::string_view key, int n) {
  const std::vector<double> v = t.numbers(key, static_cast<std::size_t>(n));
  Eigen::VectorXd out(n);
  for (int i = 0; i < n; ++i) out[i] = v[static_cast<std::size_t>(i)];
  if (!out.allFinite()) t.fail_at(key, "values must be finite");
  return out;
}

// Mean log N(p; mean, diag(sigma^2)) over the particles, 3-D.
class Gaussian final : public FrameTerm {
 public:
  Gaussian(Eigen::Vector3d mean, Eigen::Vector3d sigma) : mean_(mean), sigma_(sigma) {
    log_norm_ = -1.5 * std::log(2.0 * std::numbers::pi) - sigma_.array().log().sum();
  }
  std::string type() const override { return "gaussian"; }
  double eval(const Positions& X, Positions* dJ_dX) const override {
    const double n = static_cast<double>(X.rows());
    double sum = 0;
    if (dJ_dX) dJ_dX->resize(X.rows(), 3);
    for (Eigen::Index i = 0; i < X.rows(); ++i) {
      const Eigen::Vector3d z = (X.row(i).transpose() - mean_).cwiseQuotient(sigma_);
      sum += log_norm_ - 0.5 * z.squaredNorm();
      if (dJ_dX) dJ_dX->row(i) = (-z.cwiseQuotient(sigma_) / n).transpose();
    }
    return sum / n;
  }

 private:
  Eigen::Vector3d mean_, sigma_;
  double log_norm_;
};

class GroundGaussian final : public FrameTerm {
 public:
  GroundGaussian(Eigen::Vector2d mean, Eigen::Vector2d sigma, double ground, double band, double softness,
                 std::optional<double> miss)
      : mean_(mean), sigma_(sigma), ground_(ground), band_(band), softness_(softness) {
    log_norm_ = -std::log(2.0 * std::numbers::pi) - sigma_.array().log().sum();
    miss_ = miss ? *miss : log_norm_ - 4.5;
  }
  std::string type() const override { return "ground_gaussian"; }
  double eval(const Positions& X, Positions* dJ_dX) const override {
    const double n = static_cast<double>(X.rows());
    double sum = 0;
    if (dJ_dX) dJ_dX->resize(X.rows(), 3);
    for (Eigen::Index i = 0; i < X.rows(); ++i) {
      const Eigen::Vector2d z = (Eigen::Vector2d(X(i, 0), X(i, 1)) - mean_).cwiseQuotient(sigma_);
      const double l = log_norm_ - 0.5 * z.squaredNorm();
      const double w = sigmoid((ground_ + band_ - X(i, 2)) / softness_);
      sum += w * l + (1.0 - w) * miss_;
      if (dJ_dX) {
        const Eigen::Vector2d dl = -z.cwiseQuotient(sigma_);
        const double dw_dz = -w * (1.0 - w) / softness_;
        dJ_dX->row(i) << w * dl.x() / n, w * dl.y() / n, dw_dz * (l - miss_) / n;
      }
    }
    return sum / n;
  }

 private:
  Eigen::Vector2d mean_, sigma_;
  double ground_, band_, softness_, log_norm_, miss_;
};

class BoxFraction final : public FrameTerm {
 public:
  BoxFraction(Eigen::Vector3d lo, Eigen::Vector3d hi, double softness) : lo_(lo), hi_(hi), s_(softness) {}
  std::string type() const override { return "box_fraction"; }
  double eval(const Positions& X, Positions* dJ_dX) const override {
    const double n = static_cast<double>(X.rows());
    double sum = 0;
    if (dJ_dX) dJ_dX->resize(X.rows(), 3);
    for (Eigen::Index i = 0; i < X.rows(); ++i) {
      double f[3], df[3];
      for (int d = 0; d < 3; ++d) {
        const double a = sigmoid((X(i, d) - lo_[d]) / s_), b = sigmoid((hi_[d] - X(i, d)) / s_);
        f[d] = a * b;
        df[d] = (a * (1 - a) * b - a * b * (1 - b)) / s_;
      }
      sum += f[0] * f[1] * f[2];
      if (dJ_dX) dJ_dX->row(i) << df[0] * f[1] * f[2] / n, f[0] * df[1] * f[2] / n, f[0] * f[1] * df[2] / n;
    }
    return sum / n;
  }

 private:
  Eigen::Vector3d lo_, hi_;
  double s_;
};

std::vector<std::string> with(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

}  // namespace

std::vector<std::string> term_types() { return {"gaussian", "ground_gaussian", "box_fraction"}; }

std::unique_ptr<FrameTerm> make_frame_term(const TermSpec& spec, const std::vector<std::string>& extra_allowed) {
  const TomlReader t(spec.table, spec.file, spec.path);
  const std::vector<std::string> common = with({"type", "weight", "frames"}, extra_allowed);
  if (spec.type == "gaussian") {
    t.allow_only(with(common, {"mean", "sigma"}));
    const Eigen::VectorXd m = read_vec(t, "mean", 3), s = read_sigma(t, 3);
    return std::make_unique<Gaussian>(Eigen::Vector3d(m), Eigen::Vector3d(s));
  }
  if (spec.type == "ground_gaussian") {
    t.allow_only(with(common, {"mean", "sigma", "ground", "band", "softness", "miss"}));
    const Eigen::VectorXd m = read_vec(t, "mean", 2), s = read_sigma(t, 2);
    const double ground = t.number_or("ground", 0.0);
    const double band = t.number_or("band", 0.05);
    const double soft = t.number_or("softness", 0.01);
    if (!std::isfinite(ground)) t.fail_at("ground", "must be finite");
    if (!(band >= 0) || !std::isfinite(band)) t.fail_at("band", "must be >= 0 and finite");
    if (!(soft > 0) || !std::isfinite(soft)) t.fail_at("softness", "must be positive and finite");
    std::optional<double> miss;
    if (t.has("miss")) {
      miss = t.number("miss");
      if (!std::isfinite(*miss)) t.fail_at("miss", "must be finite");
    }
    return std::make_unique<GroundGaussian>(Eigen::Vector2d(m), Eigen::Vector2d(s), ground, band, soft, miss);
  }
  if (spec.type == "box_fraction") {
    t.allow_only(with(common, {"min", "max", "softness"}));
    const Eigen::VectorXd lo = read_vec(t, "min", 3), hi = read_vec(t, "max", 3);
    if (!((hi - lo).array() > 0).all()) t.fail_at("max", "must exceed min on every axis");
    const double soft = t.number_or("softness", 0.01);
    if (!(soft > 0) || !std::isfinite(soft)) t.fail_at("softness", "must be positive and finite");
    return std::make_unique<BoxFraction>(Eigen::Vector3d(lo), Eigen::Vector3d(hi), soft);
  }
  std::string list;
  for (const auto& n : term_types()) list += (list.empty() ? "" : ", ") + n;
  t.fail_at("type", fmt::format("unknown term type '{}' (allowed: {})", spec.type, list));
}

std::vector<int> resolve_frames(const std::vector<int>& frames, int steps) {
  std::vector<int> out;
  for (int f : frames) {
    if (f < -(steps + 1) || f > steps)
      fail("frame {} is outside the rollout (frames 0..{}, or -1..-{} from the end)", f, steps, steps + 1);
    const int r = f < 0 ? steps + 1 + f : f;
    if (std::find(out.begin(), out.end(), r) != out.end()) fail("frame {} is listed twice", r);
    out.push_back(r);
  }
  std::sort(out.begin(), out.end());
  return out;
}

TrajectoryObjective::TrajectoryObjective(const std::vector<TermSpec>& specs, int steps) {
  for (const TermSpec& s : specs) {
    TrajectoryTerm t;
    t.term = make_frame_term(s, {"lower", "upper", "name", "sense"});  // constraints' and metrics' own keys
    t.weight = s.weight;
    try {
      t.frames = resolve_frames(s.frames, steps);
    } catch (const Error& e) {
      TomlReader(s.table, s.file, s.path).fail_at("frames", e.what());
    }
    terms_.push_back(std::move(t));
  }
}

std::vector<int> TrajectoryObjective::frames() const {
  std::vector<int> out;
  for (const auto& t : terms_) out.insert(out.end(), t.frames.begin(), t.frames.end());
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

double TrajectoryObjective::eval_frame(int t, const Positions& X, Positions* dJ_dX) const {
  double J = 0;
  if (dJ_dX) dJ_dX->setZero(X.rows(), 3);
  Positions g;
  for (const auto& term : terms_) {
    if (std::find(term.frames.begin(), term.frames.end(), t) == term.frames.end()) continue;
    const double c = term.weight / static_cast<double>(term.frames.size());
    J += c * term.term->eval(X, dJ_dX ? &g : nullptr);
    if (dJ_dX) *dJ_dX += c * g;
  }
  return J;
}

double TrajectoryObjective::eval(const std::vector<Positions>& frames, std::vector<Positions>* dJ_dframes) const {
  double J = 0;
  if (dJ_dframes) dJ_dframes->resize(frames.size());
  for (std::size_t t = 0; t < frames.size(); ++t)
    J += eval_frame(static_cast<int>(t), frames[t], dJ_dframes ? &(*dJ_dframes)[t] : nullptr);
  return J;
}

}  // namespace surfsup::design
