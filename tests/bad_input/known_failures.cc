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

const Defect kDefects[] = {
    {"convert (fix-convert): 1e300 in a TRC cell is accepted (exit 0, Ceres' own log lines on stderr)",
     {"Convert/BadInput.FailsCleanly/trc_value_1e300"}},
    {"convert (fix-convert): the NumFrames-mismatch message says \"set require_header_frame_count to "
     "false\", a reader option the tool does not offer",
     {"Convert/BadInput.FailsCleanly/trc_num_frames_more_than_the_rows"}},
    {"convert (fix-convert; not in the issue): a TRC whose DataRate (30, 1e9) contradicts its time "
     "column (rows 1/120 s apart) is accepted, exit 0",
     {"Convert/BadInput.FailsCleanly/trc_data_rate_1e9",
      "Convert/BadInput.FailsCleanly/trc_data_rate_not_the_times"}},
    {"convert (fix-convert; not in the issue): --cutoff 100 on a 120 Hz trial (above Nyquist) is "
     "accepted, exit 0",
     {"Convert/BadInput.FailsCleanly/option_cutoff_above_nyquist"}},
    {"convert (fix-convert): a target YAML given as --marker-set gets \"missing key 'format'. Add it\", "
     "not \"this is a target file, not a marker set\"",
     {"Convert/BadInput.FailsCleanly/marker_set_file_is_a_target"}},
};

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
