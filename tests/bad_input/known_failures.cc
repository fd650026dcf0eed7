// The cases of the bad-input suite that fail on today's code, each with the defect behind it (tool,
// input, what it does). They are not disabled: each still fails, with this text in front of its
// report. Remove an entry when its defect is fixed (a listed case that passes fails, so the list
// stays true).
#include "tests/bad_input/harness.h"

namespace legtrack::bad_input {

const std::map<std::string, std::string>& KnownFailures() {
  static const std::map<std::string, std::string> known = {
  };
  return known;
}

}  // namespace legtrack::bad_input
