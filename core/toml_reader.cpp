#include "core/toml_reader.h"

#include <fmt/format.h>

#include "core/atomic_path.h"
#include "core/error.h"

namespace surfsup {

toml::table parse_toml(std::string_view text, const std::string& source) {
  try {
    return toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    const auto& b = e.source().begin;
    throw Error(fmt::format("{}:{}:{}: {}", source, b.line, b.column, e.description()));
  }
}

toml::table read_toml_file(const std::filesystem::path& path) {
  if (!std::filesystem::exists(path)) fail("{}: no such file", path.string());
  return parse_toml(read_file(path), path.string());
}

std::string where(const toml::node& n, const std::string& file) {
  const auto& b = n.source().begin;
  if (b.line == 0) return file;
  return fmt::format("{}:{}:{}", file, b.line, b.column);
}

namespace {
const char* type_name(const toml::node& n) {
  switch (n.type()) {
    case toml::node_type::table: return "table";
    case toml::node_type::array: return "array";
    case toml::node_type::string: return "string";
    case toml::node_type::integer: return "integer";
    case toml::node_type::floating_point: return "number";
    case toml::node_type::boolean: return "boolean";
    case toml::node_type::date: return "date";
    case toml::node_type::time: return "time";
    case toml::node_type::date_time: return "date-time";
    default: return "nothing";
  }
}
std::optional<double> as_number(const toml::node& n) {
  if (auto v = n.as_floating_point()) return v->get();
  if (auto v = n.as_integer()) return static_cast<double>(v->get());
  return std::nullopt;
}
}  // namespace

TomlReader::TomlReader(const toml::table& t, std::string file, std::string path)
    : t_(&t), file_(std::move(file)), path_(std::move(path)) {}

std::string TomlReader::key_path(std::string_view key) const {
  if (path_.empty()) return std::string(key);
  if (key.empty()) return path_;
  return path_ + "." + std::string(key);
}

void TomlReader::fail_at(std::string_view key, const std::string& message) const {
  const toml::node* n = key.empty() ? nullptr : t_->get(key);
  const std::string loc = where(n ? *n : static_cast<const toml::node&>(*t_), file_);
  throw Error(fmt::format("{}: {}: {}", loc, key_path(key).empty() ? std::string("(top level)") : key_path(key), message));
}

const toml::node& TomlReader::get(std::string_view key) const {
  const toml::node* n = t_->get(key);
  if (!n) {
    const std::string loc = where(*t_, file_);
    throw Error(fmt::format("{}: {}: missing key '{}'", loc, path_.empty() ? std::string("(top level)") : path_, key));
  }
  return *n;
}

double TomlReader::number(std::string_view key) const {
  const toml::node& n = get(key);
  auto v = as_number(n);
  if (!v) fail_at(key, fmt::format("expected a number, got {}", type_name(n)));
  return *v;
}

std::int64_t TomlReader::integer(std::string_view key) const {
  const toml::node& n = get(key);
  auto v = n.as_integer();
  if (!v) fail_at(key, fmt::format("expected an integer, got {}", type_name(n)));
  return v->get();
}

std::string TomlReader::string(std::string_view key) const {
  const toml::node& n = get(key);
  auto v = n.as_string();
  if (!v) fail_at(key, fmt::format("expected a string, got {}", type_name(n)));
  return v->get();
}

bool TomlReader::boolean(std::string_view key) const {
  const toml::node& n = get(key);
  auto v = n.as_boolean();
  if (!v) fail_at(key, fmt::format("expected true or false, got {}", type_name(n)));
  return v->get();
}

std::vector<double> TomlReader::numbers(std::string_view key) const {
  const toml::node& n = get(key);
  const toml::array* a = n.as_array();
  if (!a) fail_at(key, fmt::format("expected an array of numbers, got {}", type_name(n)));
  std::vector<double> out;
  for (std::size_t i = 0; i < a->size(); ++i) {
    auto v = as_number((*a)[i]);
    if (!v) fail_at(key, fmt::format("element {} is a {}, expected a number", i, type_name((*a)[i])));
    out.push_back(*v);
  }
  return out;
}

std::vector<double> TomlReader::numbers(std::string_view key, std::size_t n) const {
  auto v = numbers(key);
  if (v.size() != n) fail_at(key, fmt::format("expected {} numbers, got {}", n, v.size()));
  return v;
}

std::vector<std::string> TomlReader::strings(std::string_view key) const {
  const toml::node& n = get(key);
  const toml::array* a = n.as_array();
  if (!a) fail_at(key, fmt::format("expected an array of strings, got {}", type_name(n)));
  std::vector<std::string> out;
  for (std::size_t i = 0; i < a->size(); ++i) {
    auto s = (*a)[i].as_string();
    if (!s) fail_at(key, fmt::format("element {} is a {}, expected a string", i, type_name((*a)[i])));
    out.push_back(s->get());
  }
  return out;
}

TomlReader TomlReader::sub(std::string_view key) const {
  const toml::node& n = get(key);
  const toml::table* t = n.as_table();
  if (!t) fail_at(key, fmt::format("expected a table, got {}", type_name(n)));
  return TomlReader(*t, file_, key_path(key));
}

std::vector<TomlReader> TomlReader::subs(std::string_view key) const {
  const toml::node& n = get(key);
  const toml::array* a = n.as_array();
  if (!a) fail_at(key, fmt::format("expected an array of tables, got {}", type_name(n)));
  std::vector<TomlReader> out;
  for (std::size_t i = 0; i < a->size(); ++i) {
    const toml::table* t = (*a)[i].as_table();
    if (!t) fail_at(key, fmt::format("element {} is a {}, expected a table", i, type_name((*a)[i])));
    out.emplace_back(*t, file_, fmt::format("{}[{}]", key_path(key), i));
  }
  return out;
}

double TomlReader::number_or(std::string_view key, double dflt) const { return has(key) ? number(key) : dflt; }
double TomlReader::number_in(std::string_view key, double dflt, double lo, double hi) const {
  const double v = number_or(key, dflt);
  check_range(key, v, lo, hi);
  return v;
}
std::int64_t TomlReader::integer_in(std::string_view key, std::int64_t dflt, double lo, double hi) const {
  const std::int64_t v = integer_or(key, dflt);
  check_range(key, static_cast<double>(v), lo, hi);
  return v;
}
std::int64_t TomlReader::integer_or(std::string_view key, std::int64_t dflt) const {
  return has(key) ? integer(key) : dflt;
}
std::string TomlReader::string_or(std::string_view key, const std::string& dflt) const {
  return has(key) ? string(key) : dflt;
}
bool TomlReader::boolean_or(std::string_view key, bool dflt) const { return has(key) ? boolean(key) : dflt; }

void TomlReader::check_range(std::string_view key, double v, double lo, double hi) const {
  if (!(v >= lo && v <= hi)) fail_at(key, fmt::format("value {} is outside the allowed range [{}, {}]", v, lo, hi));
}

void TomlReader::allow_only(const std::vector<std::string>& allowed) const {
  for (const auto& [k, node] : *t_) {
    bool ok = false;
    for (const auto& a : allowed) ok = ok || k.str() == a;
    if (!ok) {
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
      // Point at the key itself (its value may sit further right or on another line).
      const auto& b = k.source().begin;
      const std::string loc = b.line ? fmt::format("{}:{}:{}", file_, b.line, b.column) : where(node, file_);
      throw Error(fmt::format("{}: {}: unknown key '{}' (allowed: {})", loc,
                              path_.empty() ? std::string("(top level)") : path_, k.str(), list));
    }
  }
}

}  // namespace surfsup
