#pragma once
// Sdf — a signed distance function F: R^3 -> R, negative inside the solid, and its derivatives.
//
// Contract (DESIGN.md, sdf/):
//   * Per point, three scalar types (see sdf/scalar.h): eval(Vec3<double>), eval(Vec3<Jet3>),
//     eval(Vec3<Jet13>). `seed` is the index of one parameter of this node's flat parameter list
//     whose derivative rides in the inner part of a Jet13, or -1 for none (always -1 for double
//     and Jet3).
//   * Parameters: a flat list in tree order (a node's own parameters, then each child's), each
//     with a name, value and bounds. Names are paths ("children.0.radius", "transform.scale").
//   * Batched methods over N points (Points is N x 3 row-major, metres) run in parallel with
//     OpenMP. Every output is overwritten (resized by the call) unless it says "adds".
//     Results are identical for any thread count (no cross-point reductions in parallel).
//
// Subclasses implement the three eval overloads — normally through SdfNode<Derived> (below), which
// forwards them to one templated `Derived::f<T>(p, seed)`. Neural SDFs may override the batched
// methods with faster ones.
#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include <toml++/toml.h>

#include "sdf/scalar.h"

namespace surfsup::sdf {

using Points = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;

struct ParamInfo {
  std::string name;
  double value = 0.0;
  double lower = -std::numeric_limits<double>::infinity();
  double upper = std::numeric_limits<double>::infinity();
};

// Axis-aligned box; infinite components for unbounded solids (a half-space, the container walls).
struct Aabb {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  bool bounded() const { return lo.allFinite() && hi.allFinite(); }
  static Aabb centred(const Eigen::Vector3d& half) { return {-half, half}; }
};

// Whether F is the exact Euclidean distance (|grad F| = 1 away from the medial axis) or only a
// bound (|F| <= distance, sign correct), as CSG and approximations give.
enum class Exactness { kExact, kBound };
const char* to_string(Exactness e);

class Sdf;
using SdfPtr = std::shared_ptr<Sdf>;

// Whether every entry of m is exactly 0 (vjp's first-order fast path).
inline bool is_zero(const Points& m) { return (m.array() == 0.0).all(); }

class Sdf {
 public:
  virtual ~Sdf() = default;

  // ---- per point -------------------------------------------------------------------------
  virtual double eval(const Vec3<double>& p, int seed) const = 0;
  virtual Jet3 eval(const Vec3<Jet3>& p, int seed) const = 0;
  virtual Jet13 eval(const Vec3<Jet13>& p, int seed) const = 0;

  // ---- description -----------------------------------------------------------------------
  virtual std::string type() const = 0;     // TOML type name, e.g. "sphere"
  virtual Exactness exactness() const = 0;
  // The TOML tree form of this node (DESIGN.md), exact enough to rebuild the same SDF.
  virtual toml::table to_toml() const = 0;
  // A box containing the solid {F < 0} at the current parameters (unbounded by default).
  virtual Aabb bounds() const { return {}; }
  const std::string& name() const { return name_; }
  void set_name(std::string n) { name_ = std::move(n); }

  // ---- parameters (flat, tree order) -------------------------------------------------------
  int num_params() const;
  std::vector<ParamInfo> params() const;  // full path names
  Eigen::VectorXd param_values() const;
  // Sets all parameters (size num_params()). Throws Error if a value is outside its bounds or
  // violates a shape constraint (e.g. funnel r1 > r2); then nothing is changed.
  void set_params(const Eigen::VectorXd& theta);
  // Index of a parameter by full name; throws Error listing the names if there is none.
  int param_index(const std::string& name) const;

  // Whether the batched methods are much faster than a point at a time (a neural SDF's GEMMs), so
  // that callers with many points should gather them: true if this node or any child says so.
  virtual bool prefers_batches() const;

  // ---- batched evaluation ------------------------------------------------------------------
  // F: N.
  virtual void values(const Points& p, Eigen::VectorXd& F) const;
  // F: N, grad: N x 3.
  virtual void values_and_gradients(const Points& p, Eigen::VectorXd& F, Points& grad) const;
  // Hu: N x 3, row i = H(p_i) u_i. u: N x 3.
  virtual void hessian_times(const Points& p, const Points& u, Points& Hu) const;
  // dF_dtheta: N x K, column k = dF/dtheta_{which[k]}; `which` empty = all parameters (K = P).
  virtual void param_jacobian(const Points& p, Eigen::MatrixXd& dF_dtheta,
                              const std::vector<int>& which = {}) const;
  // out: N x K, (i, k) = u_i . d(grad_p F(p_i))/dtheta_{which[k]}.
  virtual void param_grad_dot(const Points& p, const Points& u, Eigen::MatrixXd& out,
                              const std::vector<int>& which = {}) const;
  // Adjoint of (F, grad F) at N points. Given dL_dF (N) and dL_dgrad (N x 3), ADDS
  //   dL_dp(i)     += dL_dF(i) grad F(p_i) + H(p_i) dL_dgrad(i)            (N x 3, may be null)
  //   dL_dtheta(k) += sum_i dL_dF(i) dF_i/dtheta_k + dL_dgrad(i) . dgradF_i/dtheta_k
  //                   (size K = which.size() or P, may be null).
  // Where dL_dgrad is exactly 0 everywhere (a caller that reads F alone, e.g. the gradient
  // stencil of model/sdf_features.h), implementations skip the second-order part: no Hessian
  // products, no forward tangents (is_zero above).
  virtual void vjp(const Points& p, const Eigen::VectorXd& dL_dF, const Points& dL_dgrad, Points* dL_dp,
                   Eigen::VectorXd* dL_dtheta, const std::vector<int>& which = {}) const;

  // ---- tree structure ----------------------------------------------------------------------
  const std::vector<SdfPtr>& children() const { return children_; }

 protected:
  struct Param {
    std::string name;  // local name, e.g. "radius"
    double value;
    double lower;
    double upper;
  };
  // Own parameter i as scalar T, seeded if `seed == i`.
  template <class T>
  T param(int i, int seed) const {
    return make_param<T>(params_[static_cast<std::size_t>(i)].value, seed == i);
  }
  // Maps this node's seed to child c's local seed (-1 if the seed is not in child c).
  int child_seed(std::size_t c, int seed) const;
  // Shape constraints beyond per-parameter bounds; throws Error naming the parameter.
  // Called by set_params() (on a candidate copy of the values) and by constructors.
  virtual void validate(const std::vector<double>& own_values) const { (void)own_values; }
  // Prefix for the full names of child c's parameters ("children.<c>." or "<name>.").
  virtual std::string child_prefix(std::size_t c) const;
  // Prefix for this node's own parameters in full names ("" for shapes, "transform." for transforms).
  virtual std::string own_prefix() const { return ""; }
  void add_param(std::string name, double value, double lower, double upper);
  // Checks every own parameter against its bounds, then validate(); throws Error.
  void check_own(const std::vector<double>& values) const;

  std::vector<Param> params_;
  std::vector<SdfPtr> children_;
  std::string name_;

 private:
  void set_params_unchecked(const double* theta);
  void check_params(const double* theta) const;
  void collect(const std::string& prefix, std::vector<ParamInfo>& out) const;
};

// CRTP glue: Derived provides `template <class T> T f(const Vec3<T>& p, int seed) const`.
template <class Derived>
class SdfNode : public Sdf {
 public:
  double eval(const Vec3<double>& p, int seed) const final { return self().template f<double>(p, seed); }
  Jet3 eval(const Vec3<Jet3>& p, int seed) const final { return self().template f<Jet3>(p, seed); }
  Jet13 eval(const Vec3<Jet13>& p, int seed) const final { return self().template f<Jet13>(p, seed); }

 private:
  const Derived& self() const { return static_cast<const Derived&>(*this); }
};

}  // namespace surfsup::sdf

// Explicit instantiation of Class::f<T> for the three scalar types, in the shape's .cpp, so that
// the templated formulas are compiled once and headers stay light.
#define SURFSUP_SDF_INSTANTIATE(Class)                                                                  \
  template double Class::f<double>(const ::surfsup::sdf::Vec3<double>&, int) const;                   \
  template ::surfsup::sdf::Jet3 Class::f<::surfsup::sdf::Jet3>(const ::surfsup::sdf::Vec3<::surfsup::sdf::Jet3>&, \
                                                              int) const;                             \
  template ::surfsup::sdf::Jet13 Class::f<::surfsup::sdf::Jet13>(                                     \
      const ::surfsup::sdf::Vec3<::surfsup::sdf::Jet13>&, int) const
