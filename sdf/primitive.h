#pragma once
// Primitive<Derived>: base for analytic shapes whose parameters come from a fixed table of TOML
// keys (ShapeSpec). The spec gives the TOML type name, exactness, and for each key the parameter
// names (one for a scalar key, three for a vector key such as size = [x, y, z]) and bounds.
// Construction from values validates them (bounds, then Derived::validate).
#include <string>
#include <vector>

#include "core/error.h"
#include "sdf/sdf.h"

namespace surfsup::sdf {

struct KeySpec {
  std::string key;                       // TOML key, e.g. "size"
  std::vector<std::string> param_names;  // e.g. {"size_x", "size_y", "size_z"}; one entry for scalars
  double lower, upper;                   // bounds for each of them
  std::string doc;                       // one line for docs and errors
};

struct ShapeSpec {
  std::string type;
  Exactness exactness;
  std::vector<KeySpec> keys;
  int num_params() const;
};

template <class Derived>
class Primitive : public SdfNode<Derived> {
 public:
  std::string type() const final { return Derived::spec().type; }
  Exactness exactness() const final { return Derived::spec().exactness; }
  toml::table to_toml() const override;

 protected:
  // `values`: all parameters in spec order. Throws Error on a bad count, bound or constraint.
  void init(const std::vector<double>& values);
};

template <class Derived>
void Primitive<Derived>::init(const std::vector<double>& values) {
  const ShapeSpec& sp = Derived::spec();
  if (static_cast<int>(values.size()) != sp.num_params())
    throw Error(fmt::format("{}: expected {} parameter values, got {}", sp.type, sp.num_params(), values.size()));
  std::size_t i = 0;
  for (const KeySpec& k : sp.keys)
    for (const std::string& n : k.param_names) this->add_param(n, values[i++], k.lower, k.upper);
  this->check_own(values);
}

template <class Derived>
toml::table Primitive<Derived>::to_toml() const {
  toml::table t;
  t.insert("type", type());
  if (!this->name().empty()) t.insert("name", this->name());
  std::size_t i = 0;
  for (const KeySpec& k : Derived::spec().keys) {
    if (k.param_names.size() == 1) {
      t.insert(k.key, this->params_[i++].value);
    } else {
      toml::array a;
      for (std::size_t j = 0; j < k.param_names.size(); ++j) a.push_back(this->params_[i++].value);
      t.insert(k.key, std::move(a));
    }
  }
  return t;
}

// Bounds used for lengths (metres): strictly positive, and not absurdly large.
inline constexpr double kMinLength = 1e-6;
inline constexpr double kMaxLength = 1e3;

}  // namespace surfsup::sdf
