// Child processes: a stage executable started by the pipeline runner with its output going to a log
// file and waited for, or a program run to completion with its output captured (the runner asking a
// stage for its options, a stage drawing its pictures with legtrack-plot). POSIX (posix_spawn): no
// Debian library the project uses (Boost.Process is not among them) does this more simply.
#pragma once

#include <sys/types.h>

#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace legtrack {

struct ChildProcess {
  pid_t pid = -1;
};

// Starts argv[0] (a path) with `argv`, stdin from /dev/null, stdout and stderr appended to `log`,
// `env` added to this process's environment. InputError naming the program if it cannot start.
ChildProcess StartProcess(const std::vector<std::string>& argv, const std::filesystem::path& log,
                          const std::map<std::string, std::string>& env = {});

// Waits for any started child; returns its pid and sets `exit_code` (128 + the signal for a child
// killed by one). -1 when there are no children.
pid_t WaitForAnyChild(int* exit_code);

// What RunProcess saw of a program run to completion.
struct ProcessResult {
  bool started = false;     // false: the program could not be started (start_error says why)
  std::string start_error;  // e.g. "No such file or directory" (a missing program or interpreter)
  int exit_code = -1;       // 128 + the signal for a child killed by one
  std::string out, err;     // its standard output and standard error
};

// Runs argv[0] (a path) with `argv` to completion, stdin from /dev/null, its output captured. A
// program that cannot start is a result (started false), not an error: the caller decides.
ProcessResult RunProcess(const std::vector<std::string>& argv);

// RunProcess's standard output; `exit_code` set (stderr into `stderr_text` when given). InputError
// naming the program if it cannot start.
std::string RunAndCapture(const std::vector<std::string>& argv, int* exit_code, std::string* stderr_text = nullptr);

// Whether a started child has ended (WaitForAnyChild then returns at once).
bool AChildHasEnded();

// SIGINT and SIGTERM sent to this process are passed on to the children StartProcess started, and
// then end this process as they would have.
void ForwardTerminationToChildren();

}  // namespace legtrack
