#include "core/process.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <atomic>
#include <csignal>
#include <utility>

#include "core/atomic_file.h"
#include "core/error.h"

extern char** environ;

namespace legtrack {

namespace {

// The children StartProcess started and nobody waited for yet; lock-free, for the signal handler.
constexpr int kMaxChildren = 64;
std::atomic<pid_t> children[kMaxChildren];

void Remember(pid_t pid) {
  for (auto& slot : children) {
    pid_t empty = 0;
    if (slot.compare_exchange_strong(empty, pid)) return;
  }
}

void Forget(pid_t pid) {
  for (auto& slot : children) {
    pid_t expected = pid;
    if (slot.compare_exchange_strong(expected, 0)) return;
  }
}

extern "C" void PassOn(int signal) {
  for (auto& slot : children) {
    const pid_t pid = slot.load();
    if (pid > 0) kill(pid, signal);
  }
  std::signal(signal, SIG_DFL);
  raise(signal);
}

// The environment of this process with `env` set over it.
std::vector<std::string> Environment(const std::map<std::string, std::string>& env) {
  std::vector<std::string> out;
  for (char** e = environ; *e != nullptr; ++e) {
    const std::string entry(*e);
    const std::string key = entry.substr(0, entry.find('='));
    if (env.count(key) == 0) out.push_back(entry);
  }
  for (const auto& [key, value] : env) out.push_back(key + "=" + value);
  return out;
}

std::vector<char*> Pointers(std::vector<std::string>& strings) {
  std::vector<char*> out;
  for (std::string& s : strings) out.push_back(s.data());
  out.push_back(nullptr);
  return out;
}

// posix_spawn's error number (0: started, `pid` set).
int TrySpawn(const std::vector<std::string>& argv, posix_spawn_file_actions_t* actions,
             const std::map<std::string, std::string>& env, pid_t* pid) {
  std::vector<std::string> args = argv;
  std::vector<std::string> environment = Environment(env);
  std::vector<char*> arg_pointers = Pointers(args);
  std::vector<char*> env_pointers = Pointers(environment);
  return posix_spawn(pid, argv.at(0).c_str(), actions, nullptr, arg_pointers.data(), env_pointers.data());
}

[[noreturn]] void ThrowCannotStart(const std::string& program, const std::string& error) {
  ThrowInputError(program, "cannot start the program: " + error,
                  "Build the project (make build), or give the programs' folder with --bin");
}

pid_t Spawn(const std::vector<std::string>& argv, posix_spawn_file_actions_t* actions,
            const std::map<std::string, std::string>& env) {
  pid_t pid = -1;
  const int rc = TrySpawn(argv, actions, env, &pid);
  if (rc != 0) ThrowCannotStart(argv.at(0), std::strerror(rc));
  return pid;
}

int ExitCodeOf(int status) {
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return 1;
}

}  // namespace

ChildProcess StartProcess(const std::vector<std::string>& argv, const std::filesystem::path& log,
                          const std::map<std::string, std::string>& env) {
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  ChildProcess child;
  try {
    child.pid = Spawn(argv, &actions, env);
  } catch (...) {
    posix_spawn_file_actions_destroy(&actions);
    throw;
  }
  posix_spawn_file_actions_destroy(&actions);
  Remember(child.pid);
  return child;
}

pid_t WaitForAnyChild(int* exit_code) {
  int status = 0;
  pid_t pid;
  do {
    pid = waitpid(-1, &status, 0);
  } while (pid < 0 && errno == EINTR);
  if (pid < 0) return -1;
  *exit_code = ExitCodeOf(status);
  Forget(pid);
  return pid;
}

ProcessResult RunProcess(const std::vector<std::string>& argv) {
  char out_template[] = "/tmp/legtrack-child-out-XXXXXX";
  char err_template[] = "/tmp/legtrack-child-err-XXXXXX";
  const int out_fd = mkstemp(out_template);
  const int err_fd = mkstemp(err_template);
  LEGTRACK_CHECK(out_fd >= 0 && err_fd >= 0) << "cannot make a temporary file in /tmp";
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_adddup2(&actions, out_fd, STDOUT_FILENO);
  posix_spawn_file_actions_adddup2(&actions, err_fd, STDERR_FILENO);
  ProcessResult result;
  pid_t pid = -1;
  const int rc = TrySpawn(argv, &actions, {}, &pid);
  posix_spawn_file_actions_destroy(&actions);
  if (rc == 0) {
    result.started = true;
    int status = 0;
    while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
    }
    result.exit_code = ExitCodeOf(status);
  } else {
    result.start_error = std::strerror(rc);
  }
  close(out_fd);
  close(err_fd);
  if (result.started) {
    result.out = ReadFileToString(out_template);
    result.err = ReadFileToString(err_template);
  }
  unlink(out_template);
  unlink(err_template);
  return result;
}

std::string RunAndCapture(const std::vector<std::string>& argv, int* exit_code, std::string* stderr_text) {
  ProcessResult result = RunProcess(argv);
  if (!result.started) ThrowCannotStart(argv.at(0), result.start_error);
  *exit_code = result.exit_code;
  if (stderr_text != nullptr) *stderr_text = std::move(result.err);
  return std::move(result.out);
}

bool AChildHasEnded() {
  siginfo_t info{};
  if (waitid(P_ALL, 0, &info, WEXITED | WNOHANG | WNOWAIT) != 0) return true;  // none left: do not wait
  return info.si_pid != 0;
}

void ForwardTerminationToChildren() {
  std::signal(SIGINT, PassOn);
  std::signal(SIGTERM, PassOn);
}

}  // namespace legtrack
