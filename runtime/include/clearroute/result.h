// clearroute runtime: the one error channel for bad data.
//
// Error policy (runtime): bad input data (a corrupt tile, a malformed tileset, an unreachable
// server) never throws out of a public function. It comes back as a Result whose ErrorList says
// what went wrong, and the caller carries on. Programmer errors (violated preconditions) are
// asserts. The bake has its own policy: see bake/bake_error.h.
#pragma once

#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace clearroute {

/// Errors and warnings gathered while handling one piece of data. Plain value, not thread-safe.
struct ErrorList {
  std::vector<std::string> errors;    ///< the data could not be used
  std::vector<std::string> warnings;  ///< the data was used, but something was off

  [[nodiscard]] bool hasErrors() const { return !errors.empty(); }
  void addError(std::string message) { errors.push_back(std::move(message)); }
  void addWarning(std::string message) { warnings.push_back(std::move(message)); }
  void merge(const ErrorList& other) {
    errors.insert(errors.end(), other.errors.begin(), other.errors.end());
    warnings.insert(warnings.end(), other.warnings.begin(), other.warnings.end());
  }
  /// All errors joined with "; ", for one-line reports.
  [[nodiscard]] std::string joinedErrors() const {
    std::string out;
    for (const auto& e : errors) {
      if (!out.empty()) out += "; ";
      out += e;
    }
    return out;
  }
};

/// A value, or the reasons there is none. `value` is empty exactly when `errors.hasErrors()`.
template <typename T>
struct Result {
  std::optional<T> value;
  ErrorList errors;

  [[nodiscard]] bool ok() const { return value.has_value(); }
  static Result failure(std::string message) {
    Result r;
    r.errors.addError(std::move(message));
    return r;
  }
};

}  // namespace clearroute
