// Helpers for the executables' command-line tests: a tool's standard output, and the options of a
// CLI11 --help text that lack a description. Apart from tests/test_util.h so that only the tests of
// the command lines include them.
#pragma once

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include "tests/test_util.h"

namespace legtrack::test {

// The standard output of the project executable `tool` run with `args` (as RunTool; its stderr in
// dir/<tool>_stderr.txt), or "" when it is missing or fails.
inline std::string ToolStdout(const std::string& tool, const std::string& args, const std::filesystem::path& dir) {
  const std::filesystem::path out = dir / (tool + "_stdout.txt");
  if (RunTool(tool, args + " >" + out.string(), dir / (tool + "_stderr.txt")) != 0) return "";
  return ReadBytes(out);
}

// The options of a CLI11 --help text that have no description: an option line ("  --name TYPE=default",
// names in CLI11's 30-character column) with nothing after that column and no continuation line
// indented to it.
inline std::vector<std::string> OptionsWithoutDescription(const std::string& help) {
  std::vector<std::string> lines;
  for (size_t start = 0; start < help.size();) {
    const size_t end = std::min(help.find('\n', start), help.size());
    lines.push_back(help.substr(start, end - start));
    start = end + 1;
  }
  constexpr size_t kColumn = 30;
  std::vector<std::string> missing;
  for (size_t i = 0; i < lines.size(); ++i) {
    const std::string& line = lines[i];
    if (line.rfind("  -", 0) != 0) continue;
    const bool same_line = line.size() > kColumn && line[kColumn - 1] == ' ' && line[kColumn] != ' ';
    const bool next_line = i + 1 < lines.size() && lines[i + 1].size() > kColumn &&
                           lines[i + 1].find_first_not_of(' ') == kColumn;
    if (!same_line && !next_line) missing.push_back(line.substr(2, line.find(' ', 2) - 2));
  }
  return missing;
}

}  // namespace legtrack::test
