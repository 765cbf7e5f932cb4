#pragma once
// surfsup::Error — the one exception type for invalid input (DESIGN.md, "Errors").
// The message carries its context: "file:line:column: key 'k': message".
// Numerical outcomes (NaN, divergence) are not errors; they are statuses in result structs.
#include <stdexcept>
#include <string>

#include <fmt/format.h>

namespace surfsup {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what) : std::runtime_error(what) {}
};

// Throws Error with a fmt-formatted message.
template <class... Args>
[[noreturn]] void fail(fmt::format_string<Args...> f, Args&&... args) {
  throw Error(fmt::format(f, std::forward<Args>(args)...));
}

// Prefixes an error with where it happened: "<where>: <what>".
[[noreturn]] void rethrow_with_context(const std::string& where, const std::exception& e);

}  // namespace surfsup
