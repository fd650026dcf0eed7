// Minimal logging to stderr: one line per message with a level prefix. Quiet() silences info lines
// (the tools' quiet option); warnings and errors always print.
#pragma once

#include <string>

namespace legtrack {

void LogInfo(const std::string& message);
void LogWarning(const std::string& message);
void LogError(const std::string& message);
void SetLogQuiet(bool quiet);

}  // namespace legtrack
