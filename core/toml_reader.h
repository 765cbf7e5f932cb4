#pragma once
// Reading TOML input files with errors a user can act on (DESIGN.md, "Errors"):
//   syntax error      "<file>:<line>:<column>: <message>"
//   everything else   "<file>:<line>:<column>: <key path>: <what is wrong>"
// TomlReader wraps one table with its path ("surface.children[1]"); every accessor names the key
// on failure, and allow_only() makes unknown keys errors (never silently ignored).
#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <toml++/toml.h>

namespace surfsup {

// Parses a TOML file. Throws Error: missing/unreadable file, or "file:line:col: message".
toml::table read_toml_file(const std::filesystem::path& path);
// Parses TOML text; `source` names it in messages (and in node source regions).
toml::table parse_toml(std::string_view text, const std::string& source);
// "file:line:column" of a node (falls back to the file name if the node has no source).
std::string where(const toml::node& n, const std::string& file);

class TomlReader {
 public:
  // `t` must outlive the reader. `path` is the key path of `t` ("" for the root).
  TomlReader(const toml::table& t, std::string file, std::string path);

  const std::string& file() const { return file_; }
  const std::string& path() const { return path_; }
  const toml::table& table() const { return *t_; }
  bool has(std::string_view key) const { return t_->contains(key); }

  // Required values (Error if missing or of the wrong type). Integers are accepted as numbers.
  double number(std::string_view key) const;
  std::int64_t integer(std::string_view key) const;
  std::string string(std::string_view key) const;
  bool boolean(std::string_view key) const;
  std::vector<double> numbers(std::string_view key, std::size_t n) const;  // array of exactly n numbers
  std::vector<double> numbers(std::string_view key) const;                 // array of any length
  std::vector<std::string> strings(std::string_view key) const;
  TomlReader sub(std::string_view key) const;                // a sub-table
  std::vector<TomlReader> subs(std::string_view key) const;  // an array of tables

  // Optional forms: the default when the key is absent.
  double number_or(std::string_view key, double dflt) const;
  std::int64_t integer_or(std::string_view key, std::int64_t dflt) const;
  std::string string_or(std::string_view key, const std::string& dflt) const;
  bool boolean_or(std::string_view key, bool dflt) const;

  // Optional values that must lie in [lo, hi] (Error naming the key and the range otherwise);
  // the default when the key is absent.
  double number_in(std::string_view key, double dflt, double lo, double hi) const;
  std::int64_t integer_in(std::string_view key, std::int64_t dflt, double lo, double hi) const;

  // Throws Error if `v` is outside [lo, hi], naming the key and the range.
  void check_range(std::string_view key, double v, double lo, double hi) const;
  // Throws Error naming the first key not in `allowed`, and listing the allowed ones.
  void allow_only(const std::vector<std::string>& allowed) const;

  // Throws Error located at `key` (or at the table if the key is absent or empty).
  [[noreturn]] void fail_at(std::string_view key, const std::string& message) const;
  // "path.key" (or "key" at the root).
  std::string key_path(std::string_view key) const;

 private:
  const toml::node& get(std::string_view key) const;  // Error if missing
  const toml::table* t_;
  std::string file_;
  std::string path_;
};

}  // namespace surfsup
