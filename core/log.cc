#include "core/log.h"

#include <atomic>
#include <cstdio>

namespace legtrack {
namespace {
std::atomic<bool> g_quiet{false};
void Print(const char* prefix, const std::string& message) {
  std::fprintf(stderr, "%s%s\n", prefix, message.c_str());
}
}  // namespace

void LogInfo(const std::string& message) {
  if (!g_quiet) Print("", message);
}
void LogWarning(const std::string& message) { Print("warning: ", message); }
void LogError(const std::string& message) { Print("error: ", message); }
void SetLogQuiet(bool quiet) { g_quiet = quiet; }

}  // namespace legtrack
