#include "sdf/sdf.h"

#include <algorithm>

#include <fmt/format.h>

#include "core/error.h"

namespace surfsup::sdf {

const char* to_string(Exactness e) { return e == Exactness::kExact ? "exact" : "bound"; }

// ---- parameters ------------------------------------------------------------------------------

int Sdf::num_params() const {
  int n = static_cast<int>(params_.size());
  for (const auto& c : children_) n += c->num_params();
  return n;
}

int Sdf::child_seed(std::size_t c, int seed) const {
  if (seed < 0) return -1;
  int offset = static_cast<int>(params_.size());
  for (std::size_t i = 0; i < c; ++i) offset += children_[i]->num_params();
  int local = seed - offset;
  return (local >= 0 && local < children_[c]->num_params()) ? local : -1;
}

std::string Sdf::child_prefix(std::size_t c) const {
  const std::string& n = children_[c]->name();
  return n.empty() ? fmt::format("children.{}.", c) : n + ".";
}

void Sdf::add_param(std::string name, double value, double lower, double upper) {
  params_.push_back({std::move(name), value, lower, upper});
}

void Sdf::collect(const std::string& prefix, std::vector<ParamInfo>& out) const {
  for (const auto& p : params_) out.push_back({prefix + own_prefix() + p.name, p.value, p.lower, p.upper});
  for (std::size_t c = 0; c < children_.size(); ++c) children_[c]->collect(prefix + child_prefix(c), out);
}

std::vector<ParamInfo> Sdf::params() const {
  std::vector<ParamInfo> out;
  collect("", out);
  return out;
}

Eigen::VectorXd Sdf::param_values() const {
  auto ps = params();
  Eigen::VectorXd v(static_cast<Eigen::Index>(ps.size()));
  for (std::size_t i = 0; i < ps.size(); ++i) v(static_cast<Eigen::Index>(i)) = ps[i].value;
  return v;
}

int Sdf::param_index(const std::string& name) const {
  auto ps = params();
  std::string names;
  for (std::size_t i = 0; i < ps.size(); ++i) {
    if (ps[i].name == name) return static_cast<int>(i);
    names += (i ? ", " : "") + ps[i].name;
  }
  fail("surface has no parameter '{}' (parameters: {})", name, names.empty() ? "none" : names);
}

void Sdf::check_own(const std::vector<double>& values) const {
  for (std::size_t i = 0; i < params_.size(); ++i) {
    const Param& p = params_[i];
    double v = values[i];
    if (!(v >= p.lower && v <= p.upper))
      fail("{} '{}{}' = {} is outside [{}, {}]", type(), own_prefix(), p.name, v, p.lower, p.upper);
  }
  validate(values);
}

void Sdf::check_params(const double* theta) const {
  std::vector<double> own(theta, theta + params_.size());
  check_own(own);
  const double* t = theta + params_.size();
  for (const auto& c : children_) {
    c->check_params(t);
    t += c->num_params();
  }
}

void Sdf::set_params_unchecked(const double* theta) {
  for (auto& p : params_) p.value = *theta++;
  for (auto& c : children_) {
    c->set_params_unchecked(theta);
    theta += c->num_params();
  }
}

void Sdf::set_params(const Eigen::VectorXd& theta) {
  if (theta.size() != num_params())
    fail("{}: set_params got {} values, the surface has {} parameters", type(), theta.size(), num_params());
  check_params(theta.data());
  set_params_unchecked(theta.data());
}

// ---- batched evaluation ----------------------------------------------------------------------
namespace {

Vec3<double> row(const Points& p, Eigen::Index i) { return p.row(i).transpose(); }

// Point i as Jet13 with outer derivatives seeded on p and inner derivative u (or 0).
Vec3<Jet13> seed_point(const Points& p, Eigen::Index i, const double* u) {
  Vec3<Jet13> q;
  for (int k = 0; k < 3; ++k) {
    q(k) = Jet13(Jet1(p(i, k)), k);  // outer: d/dp_k = 1 (as a Jet1 constant)
    if (u) q(k).a.v[0] = u[k];
  }
  return q;
}

std::vector<int> all_or(const std::vector<int>& which, int n) {
  if (!which.empty()) {
    for (int j : which)
      if (j < 0 || j >= n) fail("parameter index {} out of range [0, {})", j, n);
    return which;
  }
  std::vector<int> all(static_cast<std::size_t>(n));
  for (int j = 0; j < n; ++j) all[static_cast<std::size_t>(j)] = j;
  return all;
}

void check_rows(const char* what, Eigen::Index got, Eigen::Index want) {
  if (got != want) fail("Sdf: {} has {} rows, expected {}", what, got, want);
}

}  // namespace

bool Sdf::prefers_batches() const {
  return std::any_of(children_.begin(), children_.end(), [](const SdfPtr& c) { return c->prefers_batches(); });
}

void Sdf::values(const Points& p, Eigen::VectorXd& F) const {
  const Eigen::Index n = p.rows();
  F.resize(n);
#pragma omp parallel for schedule(static) if (n > 512)
  for (Eigen::Index i = 0; i < n; ++i) F(i) = eval(row(p, i), -1);
}

void Sdf::values_and_gradients(const Points& p, Eigen::VectorXd& F, Points& grad) const {
  const Eigen::Index n = p.rows();
  F.resize(n);
  grad.resize(n, 3);
#pragma omp parallel for schedule(static) if (n > 256)
  for (Eigen::Index i = 0; i < n; ++i) {
    Vec3<Jet3> q;
    for (int k = 0; k < 3; ++k) q(k) = Jet3(p(i, k), k);
    Jet3 r = eval(q, -1);
    F(i) = r.a;
    for (int k = 0; k < 3; ++k) grad(i, k) = r.v[k];
  }
}

void Sdf::hessian_times(const Points& p, const Points& u, Points& Hu) const {
  const Eigen::Index n = p.rows();
  check_rows("u", u.rows(), n);
  Hu.resize(n, 3);
#pragma omp parallel for schedule(static) if (n > 128)
  for (Eigen::Index i = 0; i < n; ++i) {
    Jet13 r = eval(seed_point(p, i, u.row(i).data()), -1);
    for (int k = 0; k < 3; ++k) Hu(i, k) = r.v[k].v[0];
  }
}

void Sdf::param_jacobian(const Points& p, Eigen::MatrixXd& dF_dtheta, const std::vector<int>& which) const {
  const auto cols = all_or(which, num_params());
  const Eigen::Index n = p.rows();
  dF_dtheta.resize(n, static_cast<Eigen::Index>(cols.size()));
#pragma omp parallel for schedule(static) if (n > 128)
  for (Eigen::Index i = 0; i < n; ++i) {
    Vec3<Jet13> q;
    for (int k = 0; k < 3; ++k) q(k) = Jet13(Jet1(p(i, k)));
    for (std::size_t c = 0; c < cols.size(); ++c) dF_dtheta(i, static_cast<Eigen::Index>(c)) = eval(q, cols[c]).a.v[0];
  }
}

void Sdf::param_grad_dot(const Points& p, const Points& u, Eigen::MatrixXd& out, const std::vector<int>& which) const {
  const auto cols = all_or(which, num_params());
  const Eigen::Index n = p.rows();
  check_rows("u", u.rows(), n);
  out.resize(n, static_cast<Eigen::Index>(cols.size()));
#pragma omp parallel for schedule(static) if (n > 128)
  for (Eigen::Index i = 0; i < n; ++i) {
    Vec3<Jet13> q = seed_point(p, i, nullptr);
    for (std::size_t c = 0; c < cols.size(); ++c) {
      Jet13 r = eval(q, cols[c]);
      out(i, static_cast<Eigen::Index>(c)) = u(i, 0) * r.v[0].v[0] + u(i, 1) * r.v[1].v[0] + u(i, 2) * r.v[2].v[0];
    }
  }
}

void Sdf::vjp(const Points& p, const Eigen::VectorXd& dL_dF, const Points& dL_dgrad, Points* dL_dp,
              Eigen::VectorXd* dL_dtheta, const std::vector<int>& which) const {
  const Eigen::Index n = p.rows();
  check_rows("dL_dF", dL_dF.size(), n);
  check_rows("dL_dgrad", dL_dgrad.rows(), n);
  if (dL_dp) check_rows("dL_dp", dL_dp->rows(), n);
  std::vector<int> cols;
  Eigen::MatrixXd per_point;  // N x K contributions, summed serially below (thread-count independent)
  if (dL_dtheta) {
    cols = all_or(which, num_params());
    if (dL_dtheta->size() != static_cast<Eigen::Index>(cols.size()))
      fail("Sdf::vjp: dL_dtheta has size {}, expected {}", dL_dtheta->size(), cols.size());
    per_point.resize(n, static_cast<Eigen::Index>(cols.size()));
  }
  if (is_zero(dL_dgrad)) {  // first order only: grad F by Jet3, dF/dtheta
    if (dL_dp) {
      Eigen::VectorXd F;
      Points g;
      values_and_gradients(p, F, g);
      dL_dp->array() += g.array().colwise() * dL_dF.array();
    }
    if (dL_dtheta) {
      param_jacobian(p, per_point, cols);
      per_point.array().colwise() *= dL_dF.array();
    }
  } else {
#pragma omp parallel for schedule(static) if (n > 128)
    for (Eigen::Index i = 0; i < n; ++i) {
      const double w = dL_dF(i);
      if (dL_dp) {
        Jet13 r = eval(seed_point(p, i, dL_dgrad.row(i).data()), -1);
        for (int k = 0; k < 3; ++k) (*dL_dp)(i, k) += w * r.v[k].a + r.v[k].v[0];
      }
      if (dL_dtheta) {
        Vec3<Jet13> q = seed_point(p, i, nullptr);
        for (std::size_t c = 0; c < cols.size(); ++c) {
          Jet13 r = eval(q, cols[c]);
          double g = w * r.a.v[0];
          for (int k = 0; k < 3; ++k) g += dL_dgrad(i, k) * r.v[k].v[0];
          per_point(i, static_cast<Eigen::Index>(c)) = g;
        }
      }
    }
  }
  if (dL_dtheta)  // serial, in point order
    for (Eigen::Index i = 0; i < n; ++i)
      for (Eigen::Index c = 0; c < per_point.cols(); ++c) (*dL_dtheta)(c) += per_point(i, c);
}

}  // namespace surfsup::sdf
