// The bad-input suite's machinery: valid inputs made once by the tools themselves (fixtures), a case's
// files written into its own folder, the tool run with a time and memory bound, and the checks every
// case makes (exit code, no crash or hang, the message's file and place, nothing left at the output).
//
// A case is data (bad_input_test.cc has the tables): the tool, its arguments, the steps that write
// its input files, the exit code and the stderr substrings expected. Path fields ({d}, {o}) in arguments and
// expected text: {d} the case's folder (inputs under {d}/in), {o} the output location of the case
// (normally {d}/out).
#pragma once

#include <sys/types.h>

#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <vector>

namespace legtrack::bad_input {

namespace fs = std::filesystem;

// ---- fixtures: valid files the tools made, once per build folder --------------------------------

// The fixture folder (below test::TestTmpRoot()), made on first use by running the tools (about 6 s;
// a lock lets parallel test processes share it; remade when a tool's executable changes). Holds:
//   scenario.yaml                 preset small, 10 calibration views, no images
//   session/                      legtrack-simulate of it: rig.yaml, markers/{static,motion}.trc,
//                                 truth/{angles.csv,angles.mot,subject.yaml,subject.ply},
//                                 calibration/{cube.yaml, cam1..cam4/view_*.png}
//   model/model.yaml, model.ply   legtrack-model generic
//   pose/angles.csv, angles.mot   legtrack-model pose --motion walking --cycles 1
//   prior/prior.yaml, prior.samples.csv   legtrack-prior build of pose/ and session/truth/ angles
//   cal/rig.yaml, cal/rig_detections/     legtrack-calibrate of the session's calibration views
//   targets/board.yaml, chess.yaml         make-target board / chessboard (low dpi)
// An empty path (and a test failure naming the tool's message) when a fixture could not be made.
const fs::path& Fixtures();

// ---- steps that write a case's files -----------------------------------------------------------

using Step = std::function<void(const fs::path& dir)>;
using Edit = std::function<std::string(const std::string&)>;

Step Write(std::string rel, std::string bytes);
// Writes `bytes` to `path`, its folders created.
void WriteBytesTo(const fs::path& path, const std::string& bytes);
// A fixture file or folder (relative to Fixtures()) copied to `rel`.
Step Copy(std::string rel, std::string fixture);
// A fixture file copied with its bytes changed by `edit`.
Step Edited(std::string rel, std::string fixture, Edit edit);
// `rel` (written by an earlier step) changed in place.
Step Change(std::string rel, Edit edit);
Step Remove(std::string rel);
Step MakeDir(std::string rel);
Step Symlink(std::string rel, std::string target);
// The session's calibration views, cam1..cam4/view_*.png, under `rel`.
Step Images(std::string rel);

// Edits.
Edit ReplaceFirst(std::string from, std::string to);
Edit ReplaceAll(std::string from, std::string to);
// Lines (1-based) [first, last] replaced by `text` (without a newline; "" drops them).
Edit ReplaceLines(int first, int last, std::string text);
Edit KeepLines(int n);
// Cell `index` (0-based, split at `sep`) of line `line` (1-based) set to `value`.
Edit SetCell(int line, char sep, int index, std::string value);
// The first `fraction` of the bytes, cut inside a line (a half-written last line).
Edit Truncate(double fraction);
// Every data cell (after `header_lines`, split at `sep`) from column `first_col` (0-based) on mapped
// through `f` (row index from 0 among the data lines, column, cell text).
Edit MapCells(int header_lines, char sep, int first_col,
              std::function<std::string(int row, int col, const std::string& cell)> f);
// The data rows (after `header_lines`) repeated `times` in a row, each copy's first two columns
// (frame, time) continued.
Edit TileRows(int header_lines, char sep, int times, double frame_period);
std::string Garbage(size_t bytes, unsigned seed = 1);
// What a message about the option `flag` (e.g. "--points-around") may name: the option or the field
// it sets ("points-around OR points_around OR points around").
std::string OptionNamed(const std::string& flag);

// ---- running a tool ----------------------------------------------------------------------------

struct Outcome {
  int exit_code = -1;  // when it exited
  int signal = 0;      // when a signal ended it
  bool timed_out = false;
  double seconds = 0;
  std::string stderr_text;
};

// Splits `args` at spaces into arguments (no shell: a path with a space is one argument when the
// path field that holds it is a whole argument), {d} and {o} replaced.
std::vector<std::string> Arguments(const std::string& args, const fs::path& d, const fs::path& o);
std::string Expand(std::string text, const fs::path& d, const fs::path& o);
// Starts the project executable `tool` (LEGTRACK_BIN, as test::RunTool) with `argv`, stderr to
// `stderr_path`, stdout discarded, its address space bounded (unless sanitized). The child's pid.
pid_t Start(const std::string& tool, const std::vector<std::string>& argv, const fs::path& stderr_path);
// Waits for `pid` at most `timeout_s` (then kills it: timed_out).
Outcome Wait(pid_t pid, double timeout_s, const fs::path& stderr_path);
Outcome Execute(const std::string& tool, const std::vector<std::string>& argv, const fs::path& stderr_path,
            double timeout_s = 30);

// ---- what a case left ----------------------------------------------------------------------------

// Every entry below `dir` (relative path -> type, size, modification time), symlinks not followed.
using Listing = std::map<std::string, std::string>;
Listing Snapshot(const fs::path& dir);
// What changed between two listings: "new a/b", "changed a", "removed c"; `allowed` prefixes skipped,
// and new folders (the files in them are listed).
std::vector<std::string> Changes(const Listing& before, const Listing& after,
                                 const std::vector<std::string>& allowed = {});
// The relative paths of the regular files below `dir`, sorted.
std::vector<std::string> FilesBelow(const fs::path& dir);
// Bytes `dir` takes on a tmpfs (each file rounded up to 4 KiB pages).
size_t PagesBytes(const fs::path& dir);

// ---- the checks every case makes -----------------------------------------------------------------

// The problems of an outcome: a crash, a hang, another exit code, an expected stderr substring
// missing ("a OR b": either), a forbidden one present (a library's wording: assertion, "unexpected failure", raw
// filesystem_error text, bad_alloc, "(Success)").
std::vector<std::string> OutcomeProblems(const Outcome& outcome, int expected_exit,
                                         const std::vector<std::string>& expected_stderr,
                                         const std::vector<std::string>& forbidden_stderr = {});

// Reports the running case: a failure listing `problems` and the tool's stderr. A case named in the
// known-failing list (known_failures.cc) still fails, with the defect it is known for; a listed case
// that passes fails too, so that the list stays true.
void Report(const std::vector<std::string>& problems, const Outcome& outcome);
// The running test's name as ctest shows it, e.g. "Calibrate/BadInput.FailsCleanly/jpg_not_a_jpeg".
std::string CurrentTestName();

// The known-failing cases: test name (as ctest shows it) -> the defect behind it.
const std::map<std::string, std::string>& KnownFailures();

}  // namespace legtrack::bad_input
