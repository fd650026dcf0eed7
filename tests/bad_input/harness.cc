#include "tests/bad_input/harness.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>

#include "tests/test_util.h"

namespace legtrack::bad_input {

void WriteBytesTo(const fs::path& path, const std::string& bytes);

namespace {

constexpr const char* kTools[] = {"legtrack-calibrate", "legtrack-convert", "legtrack-model", "legtrack-prior",
                                  "legtrack-simulate"};

fs::path ToolPath(const std::string& tool) {
  const char* bin = std::getenv("LEGTRACK_BIN");
  return fs::absolute(bin ? fs::path(bin) / tool : fs::path("bin") / tool);
}

// The tools' sizes and modification times: a fixture made by other executables is remade.
std::string ToolStamp() {
  std::ostringstream stamp;
  for (const char* tool : kTools) {
    std::error_code ec;
    const fs::path exe = ToolPath(tool);
    stamp << tool << " " << fs::file_size(exe, ec) << " "
          << fs::last_write_time(exe, ec).time_since_epoch().count() << "\n";
  }
  return stamp.str();
}

bool Sanitized() {
#if defined(__SANITIZE_ADDRESS__)
  return true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
  return true;
#else
  return false;
#endif
#else
  return false;
#endif
}

// Runs a fixture step; an empty string when it worked, else what went wrong.
std::string MakeStep(const std::string& tool, const std::string& args, const fs::path& root) {
  const fs::path err = root / "fixture_stderr.txt";
  const Outcome o = Execute(tool, Arguments(args, root, root), err, 120);
  if (o.exit_code == 0 && !o.timed_out && o.signal == 0) return "";
  return tool + " " + args + ": exit " + std::to_string(o.exit_code) + ", signal " + std::to_string(o.signal) +
         (o.timed_out ? ", timed out" : "") + "\n" + o.stderr_text;
}

std::string BuildFixtures(const fs::path& root) {
  WriteBytesTo(root / "scenario.yaml",
               "preset: small\ncalibration: {num_views: 10}\n"
               "outputs: {images: false, truth_buffers: false, scan: false, preview: false}\n");
  // The tracker's session: 3 frames of images of the small preset (the session above has none).
  WriteBytesTo(root / "track_scenario.yaml",
               "preset: small\nframes: 3\n"
               "outputs: {truth_buffers: false, markers: false, scan: false, calibration: false, preview: false}\n");
  const std::pair<const char*, const char*> steps[] = {
      {"legtrack-simulate", "--scenario {d}/scenario.yaml --out {d}/session --quiet"},
      {"legtrack-simulate", "--scenario {d}/track_scenario.yaml --out {d}/track_session --quiet"},
      {"legtrack-model", "--quiet generic --out {d}/model/model.yaml"},
      {"legtrack-model", "--quiet pose --model {d}/model/model.yaml --motion walking --cycles 1 --every 1000 "
                         "--no-picture --out {d}/pose"},
      {"legtrack-prior", "--quiet build --out {d}/prior/prior.yaml {d}/pose/angles.csv {d}/session/truth/angles.mot"},
      {"legtrack-calibrate", "--quiet --target {d}/session/calibration/cube.yaml --images {d}/session/calibration "
                             "--out {d}/cal/rig.yaml"},
      {"legtrack-calibrate", "make-target board --quiet --dpi 50 --out {d}/targets/board.yaml"},
      {"legtrack-calibrate", "make-target chessboard --quiet --dpi 50 --out {d}/targets/chess.yaml"},
  };
  for (const auto& [tool, args] : steps) {
    const std::string problem = MakeStep(tool, args, root);
    if (!problem.empty()) return problem;
  }
  return "";
}

}  // namespace

const fs::path& Fixtures() {
  static const fs::path made = [] {
    const fs::path root = test::TestTmpRoot() / "bad_input_fixtures";
    fs::create_directories(test::TestTmpRoot());
    const std::string lock_path = (test::TestTmpRoot() / "bad_input_fixtures.lock").string();
    const int lock = open(lock_path.c_str(), O_CREAT | O_RDWR | O_CLOEXEC, 0644);
    if (lock >= 0) flock(lock, LOCK_EX);
    const std::string stamp = ToolStamp();
    fs::path result = root;
    if (test::ReadBytes(root / "stamp") != stamp) {
      fs::remove_all(root);
      fs::create_directories(root);
      const std::string problem = BuildFixtures(root);
      if (problem.empty()) {
        WriteBytesTo(root / "stamp", stamp);
      } else {
        ADD_FAILURE() << "could not make the suite's fixtures: " << problem;
        result.clear();
      }
    }
    if (lock >= 0) close(lock);  // releases the lock
    return result;
  }();
  return made;
}

void WriteBytesTo(const fs::path& path, const std::string& bytes) {
  if (path.has_parent_path()) fs::create_directories(path.parent_path());
  std::ofstream(path, std::ios::binary) << bytes;
}

// ---- steps ----------------------------------------------------------------------------------------

Step Write(std::string rel, std::string bytes) {
  return [rel, bytes](const fs::path& d) { WriteBytesTo(d / rel, bytes); };
}

Step Copy(std::string rel, std::string fixture) {
  return [rel, fixture](const fs::path& d) {
    const fs::path from = Fixtures() / fixture;
    const fs::path to = d / rel;
    fs::create_directories(to.parent_path());
    fs::copy(from, to, fs::copy_options::recursive | fs::copy_options::overwrite_existing);
  };
}

Step Edited(std::string rel, std::string fixture, Edit edit) {
  return [rel, fixture, edit](const fs::path& d) { WriteBytesTo(d / rel, edit(test::ReadBytes(Fixtures() / fixture))); };
}

Step Change(std::string rel, Edit edit) {
  return [rel, edit](const fs::path& d) {
    const std::string bytes = test::ReadBytes(d / rel);
    WriteBytesTo(d / rel, edit(bytes));
  };
}

Step Remove(std::string rel) {
  return [rel](const fs::path& d) { fs::remove_all(d / rel); };
}

Step MakeDir(std::string rel) {
  return [rel](const fs::path& d) { fs::create_directories(d / rel); };
}

Step Symlink(std::string rel, std::string target) {
  return [rel, target](const fs::path& d) {
    fs::create_directories((d / rel).parent_path());
    fs::create_symlink(Expand(target, d, d / "out"), d / rel);
  };
}

Step Images(std::string rel) {
  return [rel](const fs::path& d) {
    for (const char* cam : {"cam1", "cam2", "cam3", "cam4"}) {
      fs::create_directories(d / rel);
      fs::copy(Fixtures() / "session" / "calibration" / cam, d / rel / cam, fs::copy_options::recursive);
    }
  };
}

// ---- edits ----------------------------------------------------------------------------------------

namespace {
std::vector<std::string> SplitLines(const std::string& text) {
  std::vector<std::string> lines;
  std::string line;
  std::istringstream in(text);
  while (std::getline(in, line)) lines.push_back(line);
  return lines;
}
std::string JoinLines(const std::vector<std::string>& lines) {
  std::string out;
  for (const auto& line : lines) out += line + "\n";
  return out;
}
std::vector<std::string> SplitCells(const std::string& line, char sep) {
  std::vector<std::string> cells;
  size_t start = 0;
  while (true) {
    const size_t end = line.find(sep, start);
    cells.push_back(line.substr(start, end == std::string::npos ? std::string::npos : end - start));
    if (end == std::string::npos) break;
    start = end + 1;
  }
  return cells;
}
std::string JoinCells(const std::vector<std::string>& cells, char sep) {
  std::string out;
  for (size_t i = 0; i < cells.size(); ++i) out += (i ? std::string(1, sep) : "") + cells[i];
  return out;
}
}  // namespace

Edit ReplaceFirst(std::string from, std::string to) {
  return [from, to](const std::string& text) {
    std::string out = text;
    const size_t at = out.find(from);
    if (at == std::string::npos) ADD_FAILURE() << "edit: '" << from << "' not found";
    else out.replace(at, from.size(), to);
    return out;
  };
}

Edit ReplaceAll(std::string from, std::string to) {
  return [from, to](const std::string& text) {
    std::string out = text;
    size_t at = 0, count = 0;
    while ((at = out.find(from, at)) != std::string::npos) {
      out.replace(at, from.size(), to);
      at += to.size();
      ++count;
    }
    if (count == 0) ADD_FAILURE() << "edit: '" << from << "' not found";
    return out;
  };
}

Edit ReplaceLines(int first, int last, std::string text) {
  return [first, last, text](const std::string& in) {
    std::vector<std::string> lines = SplitLines(in);
    std::vector<std::string> out;
    for (int i = 1; i <= static_cast<int>(lines.size()); ++i) {
      if (i == first && !text.empty()) out.push_back(text);
      if (i < first || i > last) out.push_back(lines[i - 1]);
    }
    return JoinLines(out);
  };
}

Edit KeepLines(int n) {
  return [n](const std::string& in) {
    std::vector<std::string> lines = SplitLines(in);
    if (static_cast<int>(lines.size()) > n) lines.resize(n);
    return JoinLines(lines);
  };
}

Edit SetCell(int line, char sep, int index, std::string value) {
  return [=](const std::string& in) {
    std::vector<std::string> lines = SplitLines(in);
    if (line < 1 || line > static_cast<int>(lines.size())) {
      ADD_FAILURE() << "edit: no line " << line;
      return in;
    }
    std::vector<std::string> cells = SplitCells(lines[line - 1], sep);
    if (index >= static_cast<int>(cells.size())) ADD_FAILURE() << "edit: line " << line << " has no cell " << index;
    else cells[index] = value;
    lines[line - 1] = JoinCells(cells, sep);
    return JoinLines(lines);
  };
}

Edit Truncate(double fraction) {
  return [fraction](const std::string& in) {
    size_t cut = static_cast<size_t>(fraction * in.size());
    // Inside a line: not just after a newline, not at one.
    while (cut > 1 && cut < in.size() && (in[cut - 1] == '\n' || in[cut] == '\n')) --cut;
    return in.substr(0, cut);
  };
}

Edit MapCells(int header_lines, char sep, int first_col,
              std::function<std::string(int row, int col, const std::string& cell)> f) {
  return [=](const std::string& in) {
    std::vector<std::string> lines = SplitLines(in);
    int row = 0;
    for (size_t i = header_lines; i < lines.size(); ++i) {
      if (lines[i].empty()) continue;
      std::vector<std::string> cells = SplitCells(lines[i], sep);
      for (size_t c = first_col; c < cells.size(); ++c) {
        if (!cells[c].empty()) cells[c] = f(row, static_cast<int>(c), cells[c]);
      }
      lines[i] = JoinCells(cells, sep);
      ++row;
    }
    return JoinLines(lines);
  };
}

Edit TileRows(int header_lines, char sep, int times, double frame_period) {
  return [=](const std::string& in) {
    std::vector<std::string> lines = SplitLines(in);
    std::vector<std::string> out(lines.begin(), lines.begin() + std::min<size_t>(header_lines, lines.size()));
    std::vector<std::vector<std::string>> rows;
    for (size_t i = header_lines; i < lines.size(); ++i) {
      if (!lines[i].empty()) rows.push_back(SplitCells(lines[i], sep));
    }
    std::ostringstream text;
    text.precision(10);
    long frame = 0;
    for (int t = 0; t < times; ++t) {
      for (std::vector<std::string> cells : rows) {
        cells[0] = std::to_string(frame + 1);
        std::ostringstream time;
        time.precision(10);
        time << frame * frame_period;
        cells[1] = time.str();
        out.push_back(JoinCells(cells, sep));
        ++frame;
      }
    }
    return JoinLines(out);
  };
}

std::string Garbage(size_t bytes, unsigned seed) {
  std::string out(bytes, '\0');
  unsigned state = seed * 2654435761u + 12345u;
  for (char& c : out) {
    state = state * 1103515245u + 12345u;
    c = static_cast<char>((state >> 16) & 0xff);
  }
  return out;
}

std::string OptionNamed(const std::string& flag) {
  std::string field = flag.substr(flag.find_first_not_of('-'));
  std::string under = field;
  for (char& ch : under) {
    if (ch == '-') ch = '_';
  }
  std::string spaced = field;
  for (char& ch : spaced) {
    if (ch == '-') ch = ' ';
  }
  return under == field ? field : field + " OR " + under + " OR " + spaced;
}

// ---- running ----------------------------------------------------------------------------------------

std::string Expand(std::string text, const fs::path& d, const fs::path& o) {
  for (const auto& [key, value] : {std::pair<std::string, std::string>{"{d}", d.string()}, {"{o}", o.string()}}) {
    size_t at = 0;
    while ((at = text.find(key, at)) != std::string::npos) {
      text.replace(at, key.size(), value);
      at += value.size();
    }
  }
  return text;
}

std::vector<std::string> Arguments(const std::string& args, const fs::path& d, const fs::path& o) {
  std::vector<std::string> out;
  std::istringstream in(args);
  std::string word;
  while (in >> word) out.push_back(Expand(word, d, o));
  return out;
}

pid_t Start(const std::string& tool, const std::vector<std::string>& argv, const fs::path& stderr_path) {
  test::ExpectLabel({"e2e", "real_data", "heavy"}, "runs a tool");
  const std::string exe = ToolPath(tool).string();
  const pid_t pid = fork();
  if (pid != 0) return pid;
  const int err = open(stderr_path.c_str(), O_CREAT | O_TRUNC | O_WRONLY, 0644);
  const int null = open("/dev/null", O_RDWR);
  if (err < 0 || null < 0) _exit(121);
  dup2(null, 0);
  dup2(null, 1);
  dup2(err, 2);
  if (!Sanitized()) {
    // A tool that asks for more than this is a defect of its own (it must bound sizes up front).
    const rlimit limit{3ull << 30, 3ull << 30};
    setrlimit(RLIMIT_AS, &limit);
  }
  std::vector<char*> args;
  args.push_back(const_cast<char*>(exe.c_str()));
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  execv(exe.c_str(), args.data());
  _exit(122);
}

Outcome Wait(pid_t pid, double timeout_s, const fs::path& stderr_path) {
  Outcome o;
  const auto start = std::chrono::steady_clock::now();
  int status = 0;
  while (true) {
    const pid_t r = waitpid(pid, &status, WNOHANG);
    if (r == pid) break;
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (r < 0) break;
    if (elapsed > timeout_s) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      o.timed_out = true;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(elapsed < 1 ? 2 : 20));
  }
  o.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (WIFEXITED(status)) o.exit_code = WEXITSTATUS(status);
  if (WIFSIGNALED(status)) o.signal = WTERMSIG(status);
  o.stderr_text = test::ReadBytes(stderr_path);
  return o;
}

Outcome Execute(const std::string& tool, const std::vector<std::string>& argv, const fs::path& stderr_path,
            double timeout_s) {
  test::ExpectLabel({"e2e", "real_data", "heavy"}, "runs a tool");
  if (!fs::exists(ToolPath(tool))) {
    Outcome o;
    o.exit_code = -2;
    o.stderr_text = "(the executable " + ToolPath(tool).string() + " is missing)";
    return o;
  }
  return Wait(Start(tool, argv, stderr_path), timeout_s, stderr_path);
}

// ---- listings ---------------------------------------------------------------------------------------

Listing Snapshot(const fs::path& dir) {
  Listing out;
  std::error_code ec;
  if (!fs::exists(fs::symlink_status(dir, ec))) return out;
  for (auto it = fs::recursive_directory_iterator(dir, ec); !ec && it != fs::recursive_directory_iterator();
       it.increment(ec)) {
    const fs::path p = it->path();
    const std::string rel = p.lexically_relative(dir).string();
    struct stat st {};
    if (lstat(p.c_str(), &st) != 0) continue;
    std::ostringstream what;
    if (S_ISDIR(st.st_mode)) what << "folder";
    else if (S_ISLNK(st.st_mode)) what << "link";
    else what << "file " << st.st_size << " " << st.st_mtim.tv_sec << "." << st.st_mtim.tv_nsec;
    out[rel] = what.str();
  }
  return out;
}

std::vector<std::string> Changes(const Listing& before, const Listing& after, const std::vector<std::string>& allowed) {
  std::vector<std::string> out;
  auto is_allowed = [&](const std::string& rel) {
    return std::any_of(allowed.begin(), allowed.end(), [&](const std::string& a) { return rel.rfind(a, 0) == 0; });
  };
  for (const auto& [rel, what] : after) {
    if (is_allowed(rel)) continue;
    const auto it = before.find(rel);
    // A new folder is no output by itself (a file in it is listed on its own).
    if (it == before.end()) {
      if (what != "folder") out.push_back("new " + rel);
    } else if (it->second != what) {
      out.push_back("changed " + rel);
    }
  }
  for (const auto& [rel, what] : before) {
    if (!after.count(rel) && !is_allowed(rel)) out.push_back("removed " + rel);
  }
  return out;
}

std::vector<std::string> FilesBelow(const fs::path& dir) {
  std::vector<std::string> out;
  for (const auto& [rel, what] : Snapshot(dir)) {
    if (what.rfind("file", 0) == 0) out.push_back(rel);
  }
  return out;
}

size_t PagesBytes(const fs::path& dir) {
  size_t total = 0;
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(dir, ec); !ec && it != fs::recursive_directory_iterator();
       it.increment(ec)) {
    if (it->is_regular_file()) total += (it->file_size() + 4095) / 4096 * 4096;
  }
  return total;
}

// ---- checks -----------------------------------------------------------------------------------------

std::vector<std::string> OutcomeProblems(const Outcome& o, int expected_exit, const std::vector<std::string>& expected,
                                         const std::vector<std::string>& forbidden) {
  std::vector<std::string> problems;
  if (o.exit_code == -2) {
    problems.push_back(o.stderr_text);
    return problems;
  }
  if (o.timed_out) {
    problems.push_back("HANG: still running after " + std::to_string(static_cast<int>(o.seconds)) + " s (killed)");
  } else if (o.signal != 0) {
    problems.push_back("CRASH: ended by signal " + std::to_string(o.signal) + " (" + strsignal(o.signal) + ")");
  } else if (o.exit_code != expected_exit) {
    problems.push_back("exit code " + std::to_string(o.exit_code) + ", expected " + std::to_string(expected_exit));
  }
  for (const auto& s : expected) {
    // "a OR b": either will do.
    bool found = false;
    size_t start = 0;
    while (!found) {
      const size_t end = s.find(" OR ", start);
      found = o.stderr_text.find(s.substr(start, end == std::string::npos ? std::string::npos : end - start)) !=
              std::string::npos;
      if (end == std::string::npos) break;
      start = end + 4;
    }
    if (!found) problems.push_back("stderr lacks '" + s + "'");
  }
  std::vector<std::string> bad = {"unexpected failure", "Assertion", "terminate called", "filesystem error",
                                  "bad_alloc", "(Success)", "out of memory"};
  bad.insert(bad.end(), forbidden.begin(), forbidden.end());
  for (const auto& s : bad) {
    if (o.stderr_text.find(s) != std::string::npos) problems.push_back("stderr has '" + s + "'");
  }
  return problems;
}

std::string CurrentTestName() {
  const ::testing::TestInfo* info = ::testing::UnitTest::GetInstance()->current_test_info();
  return info ? std::string(info->test_suite_name()) + "." + info->name() : "";
}

void Report(const std::vector<std::string>& problems, const Outcome& outcome) {
  const std::string case_name = CurrentTestName();
  const auto& known = KnownFailures();
  const auto it = known.find(case_name);
  std::string text;
  for (const auto& p : problems) text += "\n  - " + p;
  const std::string err = "\n  stderr (" + std::to_string(outcome.seconds).substr(0, 4) + " s):\n" +
                          outcome.stderr_text.substr(0, 3000);
  if (problems.empty()) {
    if (it != known.end()) {
      ADD_FAILURE() << case_name << " passes but is listed in KnownFailures() (known_failures.cc) as: "
                    << it->second << "\n  Remove it from the list.";
    }
    return;
  }
  if (it != known.end()) {
    ADD_FAILURE() << "[KNOWN FAILING: " << it->second << "] " << case_name << text << err;
  } else {
    ADD_FAILURE() << case_name << text << err;
  }
}

}  // namespace legtrack::bad_input
