#pragma once
// Solver failures as values (style.md, "Errors in three tiers", tier 3).
#include <optional>
#include <string>
#include <utility>
#include <variant>

namespace colonsim {

/// A solver failure: a stable machine code and a human hint.
/// Codes in use: "nan", "element_inversion", "dt_collapse", "penetration", "unstable",
/// "cancelled", "invalid_model".
struct Error {
  std::string code;     ///< machine-readable, stable
  std::string message;  ///< one line, for the user
};

/// Either a value or an Error. Never throws across the solver boundary.
template <class T>
class Result {
 public:
  Result(T value) : v_(std::move(value)) {}      // NOLINT(google-explicit-constructor)
  Result(Error error) : v_(std::move(error)) {}  // NOLINT(google-explicit-constructor)
  [[nodiscard]] bool ok() const { return std::holds_alternative<T>(v_); }
  explicit operator bool() const { return ok(); }
  T& value() { return std::get<T>(v_); }
  const T& value() const { return std::get<T>(v_); }
  const Error& error() const { return std::get<Error>(v_); }

 private:
  std::variant<T, Error> v_;
};

/// Result without a value.
struct Ok {};

}  // namespace colonsim
