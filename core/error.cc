#include "core/error.h"

#include <cstdio>
#include <cstdlib>

namespace legtrack {

void ThrowInputError(const std::string& where, const std::string& problem, const std::string& hint) {
  std::string message = where.empty() ? problem : where + ": " + problem;
  if (!hint.empty()) message += ". " + hint;
  throw InputError(message);
}

namespace internal {

CheckFailure::CheckFailure(const char* file, int line, const char* condition) {
  stream_ << file << ":" << line << ": check failed: " << condition << " ";
}

CheckFailure::~CheckFailure() {
  std::fprintf(stderr, "%s\n", stream_.str().c_str());
  std::fflush(stderr);
  std::abort();
}

}  // namespace internal
}  // namespace legtrack
