#include "core/cli.h"

#include <exception>
#include <filesystem>
#include <new>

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
  } catch (const std::filesystem::filesystem_error& e) {
    // A safety net: file operations should throw InputError naming what they were doing. Where one
    // does not, the user still gets the path and the system's reason, not a library's wording.
    std::string where = e.path1().string();
    if (!e.path2().empty()) where += " -> " + e.path2().string();
    LogError(where + ": " + e.code().message() + ". Check the path, its permissions and the free space");
    return kExitInputError;
  } catch (const std::bad_alloc&) {
    LogError("out of memory: the request needs more memory than this machine has. Ask for less (fewer "
             "frames, samples or pixels)");
    return kExitFailure;
  } catch (const std::exception& e) {
    LogError(std::string("unexpected failure: ") + e.what());
    return kExitFailure;
  }
}

std::string VersionString() { return std::string("legtrack ") + LEGTRACK_VERSION; }

}  // namespace legtrack
