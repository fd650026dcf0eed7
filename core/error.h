// The project's one exception type for bad input, and always-on internal checks.
//
// InputError is thrown at boundaries (files, YAML, CSV, command lines) when the input is wrong. Its
// message names the file, the line/column or field, the value, what was expected and what to do. It is
// caught only in `main` (see core/cli.h), which prints the message and returns a non-zero exit code.
//
// Internal invariants (programming errors, not user errors) use LEGTRACK_CHECK, which stays on in
// Release builds and aborts with the failed condition and a message.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>

namespace legtrack {

class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& message) : std::runtime_error(message) {}
};

// Builds the documented message shape: "<where>: <problem>. <hint>" (hint optional).
// `where` is e.g. "model.yaml:12:3" or "angles.csv line 7, column 'knee_angle_r'".
[[noreturn]] void ThrowInputError(const std::string& where, const std::string& problem,
                                  const std::string& hint = "");

namespace internal {
// Collects a message and aborts when destroyed; used by LEGTRACK_CHECK only.
class CheckFailure {
 public:
  CheckFailure(const char* file, int line, const char* condition);
  [[noreturn]] ~CheckFailure();
  template <typename T>
  CheckFailure& operator<<(const T& value) {
    stream_ << value;
    return *this;
  }

 private:
  std::ostringstream stream_;
};
}  // namespace internal

}  // namespace legtrack

// Always-on invariant check: LEGTRACK_CHECK(n > 0) << "n was " << n;
#define LEGTRACK_CHECK(condition)                                                   \
  if (condition) {                                                                  \
  } else                                                                            \
    ::legtrack::internal::CheckFailure(__FILE__, __LINE__, #condition)
