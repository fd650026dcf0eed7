// The cases of the bad-input suite that fail on today's code, grouped by the defect behind them
// (tool, input, what it does instead). They are not disabled: each still fails, with its defect in
// front of its report. Remove a case when its defect is fixed (a listed case that passes fails, so
// that the list stays true).
#include <vector>

#include "tests/bad_input/harness.h"

namespace legtrack::bad_input {
namespace {

struct Defect {
  const char* what;
  std::vector<const char*> cases;  // test names as ctest shows them
};

// Empty: every case passes. Add a defect here, with its cases, when a case meets a defect that
// cannot be fixed at once, so that it is reported as known rather than hidden.
const std::vector<Defect> kDefects = {};

}  // namespace

const std::map<std::string, std::string>& KnownFailures() {
  static const std::map<std::string, std::string> known = [] {
    std::map<std::string, std::string> m;
    for (const Defect& d : kDefects) {
      for (const char* c : d.cases) m[c] = d.what;
    }
    return m;
  }();
  return known;
}

}  // namespace legtrack::bad_input
