// Helpers shared by the tests: the shared data folder, temporary folders, file bytes, error text.
#pragma once

#include <sched.h>
#include <sys/inotify.h>
#include <sys/mount.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <initializer_list>
#include <iterator>
#include <map>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/data_dir.h"
#include "core/error.h"

namespace legtrack::test {

// The running case's ctest label (cmake/LegtrackHelpers.cmake), or "" when run outside ctest.
inline std::string TestLabel() {
  const char* label = std::getenv("LEGTRACK_TEST_LABEL");
  return label ? label : "";
}

// Fails the running case when ctest runs it under another label than one of `allowed`: a case that
// reads the shared data must be listed in its executable's REAL_DATA filter, one that runs a tool in
// E2E (or REAL_DATA), so that `ctest -L unit` (`make test-fast`) needs neither.
inline void ExpectLabel(std::initializer_list<const char*> allowed, const char* why) {
  const std::string label = TestLabel();
  if (label.empty()) return;
  for (const char* a : allowed) {
    if (label == a) return;
  }
  const ::testing::TestInfo* info = ::testing::UnitTest::GetInstance()->current_test_info();
  ADD_FAILURE() << (info ? std::string(info->test_suite_name()) + "." + info->name() : std::string("this test"))
                << " " << why << " but is labelled '" << label
                << "': add it to the E2E or REAL_DATA filter of its legtrack_add_test in tests/*/CMakeLists.txt";
}

// Skips the test (naming the folder looked for) when ../shared/data/mocap is absent.
#define LEGTRACK_REQUIRE_MOCAP_DIR(var)                                                                    \
  ::legtrack::test::ExpectLabel({"real_data", "heavy"}, "reads the shared data");                             \
  const auto var##_root = ::legtrack::SharedDataDir();                                                      \
  if (!var##_root || !std::filesystem::is_directory(*var##_root / "mocap")) {                               \
    GTEST_SKIP() << "shared data not found: " << (::legtrack::SharedDataDirSearched() / "mocap").string(); \
  }                                                                                                         \
  const std::filesystem::path var = *var##_root / "mocap"

// ../shared/data/calib, or an empty path when the shared data is absent.
inline std::filesystem::path CalibDataDir() {
  ExpectLabel({"real_data", "heavy"}, "reads the shared data");
  const auto dir = SharedDataDir();
  return dir ? *dir / "calib" : std::filesystem::path();
}
// Skips the test (naming the folder looked for) when ../shared/data/calib is absent.
#define LEGTRACK_REQUIRE_CALIB_DIR()                                                                       \
  if (::legtrack::test::CalibDataDir().empty() ||                                                          \
      !std::filesystem::is_directory(::legtrack::test::CalibDataDir())) {                                  \
    GTEST_SKIP() << "shared data not found: " << (::legtrack::SharedDataDirSearched() / "calib").string(); \
  }

// The folder all test outputs go below: <build>/test-tmp (set by cmake/LegtrackHelpers.cmake), else
// the system temporary folder.
inline std::filesystem::path TestTmpRoot() {
#ifdef LEGTRACK_TEST_TMP_DIR
  return std::filesystem::path(LEGTRACK_TEST_TMP_DIR);
#else
  return std::filesystem::temp_directory_path() / "legtrack_test";
#endif
}

// A fresh, empty folder for the running test: named after the test suite, the test and `name`, so
// test executables that ctest runs in parallel never share one.
inline std::filesystem::path TempDir(const std::string& name) {
  const ::testing::TestInfo* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string owner = info ? std::string(info->test_suite_name()) + "." + info->name() : "no_test";
  for (char& c : owner) {
    if (c == '/') c = '_';
  }
  const std::filesystem::path dir = TestTmpRoot() / (owner + "_" + name);
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

// A path that does not exist yet, inside a fresh folder of the running test: for outputs a stage must
// create itself (and must not leave behind when it fails).
inline std::filesystem::path OutputPath(const std::string& name) { return TempDir(name) / name; }

inline std::string ReadBytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

inline void WriteBytes(const std::filesystem::path& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

// Runs the project executable `tool` from LEGTRACK_BIN (set by ctest; else bin/ below the working
// folder) with `args`, its stderr to `stderr_path`. The exit code; -2 when the executable is missing,
// -1 when it did not exit normally.
inline int RunTool(const std::string& tool, const std::string& args, const std::filesystem::path& stderr_path) {
  ExpectLabel({"e2e", "real_data", "heavy"}, "runs a tool");
  const char* bin = std::getenv("LEGTRACK_BIN");
  const std::filesystem::path exe =
      std::filesystem::absolute(bin ? std::filesystem::path(bin) / tool : std::filesystem::path("bin") / tool);
  if (!std::filesystem::exists(exe)) return -2;
  const int status = std::system((exe.string() + " " + args + " 2>" + stderr_path.string()).c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// Runs fn() in a child process that alone sees `mount_point` (an existing folder) as a fresh tmpfs of
// `size_bytes`, read-only when `read_only`: a full disk or a read-only file system for the code and
// the tools it starts. Returns fn()'s result (0-255), -1 when the child did not exit normally, and
// kNoMount when this machine does not let the test mount (not root, no mount namespaces): skip then.
constexpr int kNoMount = -77;
inline int RunWithSmallFilesystem(const std::filesystem::path& mount_point, size_t size_bytes, bool read_only,
                                  const std::function<int()>& fn) {
  const pid_t child = fork();
  if (child < 0) return -1;
  if (child == 0) {
    if (unshare(CLONE_NEWNS) != 0 || mount(nullptr, "/", nullptr, MS_REC | MS_PRIVATE, nullptr) != 0) _exit(200);
    const std::string options = "size=" + std::to_string(size_bytes);
    if (mount("tmpfs", mount_point.c_str(), "tmpfs", read_only ? MS_RDONLY : 0, options.c_str()) != 0) _exit(200);
    _exit(fn() & 0xff);
  }
  int status = 0;
  if (waitpid(child, &status, 0) != child || !WIFEXITED(status)) return -1;
  return WEXITSTATUS(status) == 200 ? kNoMount : WEXITSTATUS(status);
}

// Counts how often each of some files is opened (by anyone; Linux inotify IN_OPEN), e.g. to check that a
// reader reads each input once. Looking at a file's metadata (stat, file_size) is not an open.
class FileOpenCounter {
 public:
  explicit FileOpenCounter(const std::vector<std::filesystem::path>& files)
      : fd_(inotify_init1(IN_NONBLOCK | IN_CLOEXEC)) {
    for (const auto& file : files) {
      // The closes too: inotify merges identical events queued back to back, so two opens are told
      // apart only by the close between them.
      const int watch = fd_ >= 0 ? inotify_add_watch(fd_, file.c_str(), IN_OPEN | IN_CLOSE) : -1;
      if (watch < 0) ok_ = false;
      watch_of_[file.lexically_normal()] = watch;
    }
    ok_ = ok_ && fd_ >= 0;
  }
  ~FileOpenCounter() {
    if (fd_ >= 0) close(fd_);
  }
  FileOpenCounter(const FileOpenCounter&) = delete;
  FileOpenCounter& operator=(const FileOpenCounter&) = delete;

  // False when inotify is not available (the counts are then meaningless).
  bool ok() const { return ok_; }
  // How often `file` (one of those given) was opened since construction.
  int Opens(const std::filesystem::path& file) {
    Drain();
    return opens_[watch_of_.at(file.lexically_normal())];
  }

 private:
  void Drain() {
    alignas(inotify_event) char buffer[4096];
    ssize_t n;
    while (fd_ >= 0 && (n = read(fd_, buffer, sizeof(buffer))) > 0) {
      for (char* p = buffer; p < buffer + n;) {
        const auto* event = reinterpret_cast<const inotify_event*>(p);
        if (event->mask & IN_OPEN) ++opens_[event->wd];
        p += sizeof(inotify_event) + event->len;
      }
    }
  }

  int fd_;
  bool ok_ = true;
  std::map<std::filesystem::path, int> watch_of_;
  std::map<int, int> opens_;
};

// The InputError message of f(), or "(no error)".
template <typename F>
std::string ErrorOf(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

// Expects run() to throw an InputError containing `expected` and to leave nothing at `out`, neither
// the folder nor its staging folder "<out>.partial" (core/output_transaction.h StagedOutputFolder).
template <typename F>
void ExpectRefusedLeavingNothing(F&& run, const std::filesystem::path& out, const std::string& expected) {
  const std::string error = ErrorOf(run);
  EXPECT_NE(error.find(expected), std::string::npos) << error;
  EXPECT_FALSE(std::filesystem::exists(out)) << expected;
  EXPECT_FALSE(std::filesystem::exists(std::filesystem::path(out.string() + ".partial"))) << expected;
}

// An enum's pair of string converters (core/enum_names.h): every value's name parses back to it, the
// names differ, and an unknown name is an InputError naming `where` and listing every valid name.
template <typename Enum, typename ToString, typename FromString>
void ExpectEnumNamesRoundTrip(std::initializer_list<Enum> values, ToString to_string, FromString from_string) {
  const std::string error = ErrorOf([&] { from_string("no_such_name", "the field"); });
  EXPECT_EQ(error.rfind("the field: unknown ", 0), 0u) << error;
  EXPECT_NE(error.find("'no_such_name'. Use one of: "), std::string::npos) << error;
  std::vector<std::string> names;
  for (Enum v : values) {
    const std::string name = to_string(v);
    EXPECT_EQ(from_string(name, "the field"), v) << name;
    EXPECT_NE(error.find(name), std::string::npos) << name << " not listed in: " << error;
    for (const std::string& other : names) EXPECT_NE(name, other);
    names.push_back(name);
  }
}

}  // namespace legtrack::test
