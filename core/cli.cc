#include "core/cli.h"

#include <exception>

#include "core/error.h"
#include "core/log.h"

#ifndef LEGTRACK_VERSION
#define LEGTRACK_VERSION "unknown"
#endif

namespace legtrack {

int RunMain(const std::function<int()>& body) {
  try {
    return body();
  } catch (const InputError& e) {
    LogError(e.what());
    return kExitInputError;
  } catch (const std::exception& e) {
    LogError(std::string("unexpected failure: ") + e.what());
    return kExitFailure;
  }
}

std::string VersionString() { return std::string("legtrack ") + LEGTRACK_VERSION; }

}  // namespace legtrack
