#include "pipelines/pipeline_run.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <iostream>
#include <map>
#include <set>
#include <sstream>
#include <thread>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/hash.h"
#include "core/log.h"
#include "core/process.h"
#include "core/progress.h"
#include "core/text.h"
#include "core/yaml_io.h"

namespace legtrack {

namespace fs = std::filesystem;

namespace internal {

std::string RunningStageStatus(const std::string& stage, double seconds, const fs::path& progress_file) {
  std::string line = stage + " " + FormatFixed(seconds, 0) + " s";
  std::ifstream in(progress_file);
  std::string progress;
  if (in && std::getline(in, progress) && !Trim(progress).empty()) line += " (" + Trim(progress) + ")";
  return line;
}

}  // namespace internal

namespace {

using Clock = std::chrono::steady_clock;

constexpr const char* kWorkFolder = ".legtrack-run";      // RUN/.legtrack-run: the runner's own files
constexpr const char* kProgressFile = "progress.txt";      // a running stage's LEGTRACK_PROGRESS_FILE, in its work folder
constexpr const char* kStageMarker = ".legtrack-run-stage";  // in a stage folder the runner made
constexpr const char* kToolMarker = ".legtrack-output";     // core/output_transaction.h's marker

std::string Replace(std::string text, const std::string& from, const std::string& to) {
  for (size_t at = text.find(from); at != std::string::npos; at = text.find(from, at + to.size())) {
    text.replace(at, from.size(), to);
  }
  return text;
}

std::string UtcNow() {
  const std::time_t now = std::time(nullptr);
  char buffer[32];
  std::strftime(buffer, sizeof buffer, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
  return buffer;
}

// Content hashes of files from outside the run, remembered by size and modification time in
// RUN/.legtrack-run/hashes.yaml (a session's videos are read once, not on every run).
class HashCache {
 public:
  explicit HashCache(fs::path file) : file_(std::move(file)) {
    if (!fs::exists(file_)) return;
    try {
      for (const auto& kv : YAML::LoadFile(file_.string())) {
        entries_[kv.first.as<std::string>()] = {kv.second["size"].as<std::uintmax_t>(),
                                                kv.second["mtime"].as<long long>(), kv.second["sha256"].as<std::string>()};
      }
    } catch (const YAML::Exception&) {
      entries_.clear();  // a damaged cache is rebuilt
    }
  }

  // A file's hash, or a folder's: its files' relative paths and hashes, in name order.
  std::string Of(const fs::path& path) {
    if (!fs::is_directory(path)) return OfFile(path);
    std::vector<fs::path> files;
    for (const auto& e : fs::recursive_directory_iterator(path)) {
      if (e.is_regular_file()) files.push_back(e.path());
    }
    std::sort(files.begin(), files.end());
    std::string text;
    for (const fs::path& f : files) text += fs::relative(f, path).string() + " " + OfFile(f) + "\n";
    return Sha256OfBytes(text);
  }

  void Save() const {
    if (!changed_) return;
    YAML::Emitter out;
    out << YAML::BeginMap;
    for (const auto& [path, e] : entries_) {
      out << YAML::Key << path << YAML::Value << YAML::Flow << YAML::BeginMap << YAML::Key << "size" << YAML::Value
          << e.size << YAML::Key << "mtime" << YAML::Value << e.mtime << YAML::Key << "sha256" << YAML::Value
          << e.sha256 << YAML::EndMap;
    }
    out << YAML::EndMap;
    WriteYamlAtomically(file_, out);
  }

 private:
  struct Entry {
    std::uintmax_t size;
    long long mtime;
    std::string sha256;
  };
  std::string OfFile(const fs::path& path) {
    const std::string key = fs::absolute(path).string();
    const std::uintmax_t size = fs::file_size(path);
    const long long mtime = fs::last_write_time(path).time_since_epoch().count();
    auto it = entries_.find(key);
    if (it != entries_.end() && it->second.size == size && it->second.mtime == mtime) return it->second.sha256;
    const std::string sha = Sha256OfFile(path);
    entries_[key] = {size, mtime, sha};
    changed_ = true;
    return sha;
  }

  fs::path file_;
  std::map<std::string, Entry> entries_;
  bool changed_ = false;
};

// What a stage folder's stamp records.
struct Stamp {
  bool valid = false;
  std::string hash, version, options_sha;
  std::vector<std::string> args;
  std::vector<std::pair<std::string, std::string>> inputs;  // key (HashParts::Input), hash
};

Stamp ReadStamp(const fs::path& folder) {
  Stamp stamp;
  const fs::path file = folder / "stage.yaml";
  if (!fs::exists(file)) return stamp;
  try {
    const YAML::Node doc = YAML::LoadFile(file.string());
    if (!doc["legtrack_stage"]) return stamp;
    stamp.hash = doc["hash"].as<std::string>();
    stamp.version = doc["version"].as<std::string>();
    stamp.options_sha = doc["options_sha256"].as<std::string>();
    stamp.args = doc["command_template"].as<std::vector<std::string>>();
    for (const YAML::Node& in : doc["inputs"]) {
      stamp.inputs.emplace_back(in["key"].as<std::string>(), in["sha256"].as<std::string>());
    }
    stamp.valid = true;
  } catch (const YAML::Exception&) {
    stamp.valid = false;  // not trusted: the stage reruns
  }
  return stamp;
}

// The parts a stage's hash is made of.
struct HashParts {
  std::string version, options_sha, hash;
  std::vector<std::string> args;  // a file from outside as ${inputN}
  struct Input {
    std::string key;       // ${inputN} for a file from outside, else its planned path
    std::string path;      // as planned
    std::string producer;  // StageInput::producer
    std::string hash;
  };
  std::vector<Input> inputs;
};

class Runner {
 public:
  Runner(const Pipeline& pipeline, const RunOptions& options)
      : pipeline_(pipeline), options_(options), run_dir_(fs::absolute(options.run_dir).lexically_normal()),
        hashes_(run_dir_ / kWorkFolder / "hashes.yaml") {}

  RunSummary Run() {
    const auto start = Clock::now();
    CheckRunFolder();
    Select();
    Decide();
    RunSummary summary;
    summary.stale = StaleFolders();
    if (options_.dry_run) {
      for (const PlannedStage& s : pipeline_.stages) summary.stages.push_back(DryOutcome(s));
      return summary;
    }
    fs::create_directories(run_dir_ / kWorkFolder);
    Lock();
    if (options_.prune && options_.stage.empty()) {
      for (const std::string& name : summary.stale) {
        fs::remove_all(StageDir(name));
        fs::remove(AttemptFile(name));
      }
      summary.pruned = !summary.stale.empty();
    }
    const std::string started = UtcNow();
    if (!options_.stage.empty()) {
      Execute(&summary);
      hashes_.Save();
      return summary;
    }
    WriteFileAtomically(run_dir_ / "pipeline.yaml", ReadFileToString(pipeline_.file));
    Execute(&summary);
    hashes_.Save();
    summary.seconds = std::chrono::duration<double>(Clock::now() - start).count();
    if (!summary.failed && options_.report) WriteReport(&summary, started);
    WriteRunYaml(summary, started);
    return summary;
  }

 private:
  fs::path StageDir(const std::string& name) const { return run_dir_ / name; }

  void CheckRunFolder() const {
    if (fs::exists(run_dir_) && !fs::is_directory(run_dir_)) {
      ThrowInputError(run_dir_.string(), "the run folder is a file", "Give another --out");
    }
    if (fs::exists(run_dir_) && !fs::is_empty(run_dir_) && !fs::exists(run_dir_ / kWorkFolder) &&
        !fs::exists(run_dir_ / "run.yaml")) {
      ThrowInputError(run_dir_.string(), "the folder holds files legtrack-run did not make",
                      "Give an empty or new folder with --out (legtrack-run never deletes what it did not make)");
    }
  }

  // Stage folders (with a stamp) of stages the pipeline no longer has: kept, and named.
  std::vector<std::string> StaleFolders() const {
    std::vector<std::string> stale;
    if (!fs::is_directory(run_dir_)) return stale;
    for (const auto& e : fs::directory_iterator(run_dir_)) {
      const std::string name = e.path().filename().string();
      if (e.is_directory() && fs::exists(e.path() / "stage.yaml") && pipeline_.Find(name) == nullptr) stale.push_back(name);
    }
    std::sort(stale.begin(), stale.end());
    return stale;
  }

  // The run folder's lock: exclusive for a whole run; shared for a one-stage run (--stage), which also
  // holds its stage's own lock, so that a workflow's rules run side by side but never beside a whole
  // run or the same stage twice.
  void Lock() {
    const bool one_stage = !options_.stage.empty();
    auto take = [&](const fs::path& file, int mode, int* fd) {
      *fd = ::open(file.c_str(), O_RDWR | O_CREAT, 0644);
      if (*fd < 0 || ::flock(*fd, mode | LOCK_NB) != 0) {
        ThrowInputError(run_dir_.string(), "another legtrack-run is using this run folder" +
                                               (one_stage ? std::string(" (or stage ") + options_.stage + ")" : std::string()),
                        "Wait for it to end, or give another --out");
      }
    };
    take(run_dir_ / kWorkFolder / "lock", one_stage ? LOCK_SH : LOCK_EX, &lock_fd_);
    if (one_stage) take(run_dir_ / kWorkFolder / (options_.stage + ".lock"), LOCK_EX, &stage_lock_fd_);
  }

  // Which stages this invocation may run: all, or --only's, or --from's and their downstream.
  void Select() {
    const bool all = options_.only.empty() && options_.from.empty() && options_.stage.empty();
    for (const PlannedStage& s : pipeline_.stages) selected_[s.name] = all;
    if (!options_.stage.empty()) {
      if (pipeline_.Find(options_.stage) == nullptr) {
        ThrowInputError("--stage " + options_.stage, "no stage instance of " + pipeline_.file.filename().string() + " is named so");
      }
      selected_[options_.stage] = true;
    }
    auto names = [&](const std::string& name, const char* flag) {
      const std::vector<std::string> found = pipeline_.Match(name);
      if (found.empty()) {
        std::vector<std::string> all;
        for (const PlannedStage& s : pipeline_.stages) all.push_back(s.name);
        ThrowInputError(std::string(flag) + " " + name, "no stage of " + pipeline_.file.filename().string() + " is named so",
                        "Stages: " + Join(all, ", "));
      }
      return found;
    };
    for (const std::string& n : options_.only) {
      for (const std::string& s : names(n, "--only")) selected_[s] = forced_[s] = true;
    }
    for (const std::string& n : options_.from) {
      for (const std::string& s : names(n, "--from")) {
        selected_[s] = forced_[s] = true;
        for (const std::string& d : pipeline_.Downstream(s)) selected_[d] = forced_[d] = true;
      }
    }
    if (options_.force) {
      for (auto& [name, on] : selected_) forced_[name] = on;
    }
  }

  // The hash covers what a stage is made from, not where: a file from outside counts by its content,
  // its path written as ${inputN} in the command line and the options (a moved data folder reruns
  // nothing); a stage's output counts by its producer's hash.
  HashParts Parts(const PlannedStage& s) {
    HashParts parts;
    parts.version = s.schema->version;
    std::vector<std::pair<std::string, std::string>> outside;  // a file's path, the ${inputN} written for it
    for (const StageInput& in : s.inputs) {
      std::string key = in.path;
      std::string h;
      if (!in.producer.empty()) {
        h = "stage " + planned_hash_.at(in.producer);
      } else {
        key = "${input" + std::to_string(outside.size() + 1) + "}";
        outside.emplace_back(in.path, key);
        h = hashes_.Of(in.path);
      }
      parts.inputs.push_back({key, in.path, in.producer, h});
    }
    std::sort(outside.begin(), outside.end(), [](const auto& a, const auto& b) { return a.first.size() > b.first.size(); });
    auto normal = [&](std::string text) {
      for (const auto& [path, key] : outside) text = Replace(text, path, key);
      return text;
    };
    for (const std::string& a : s.args) parts.args.push_back(normal(a));
    parts.options_sha = Sha256OfBytes(normal(s.options_yaml));
    std::string text = "legtrack-run stage 1\ntool " + s.tool->name + "\nversion " + parts.version + "\n";
    for (const std::string& a : parts.args) text += "arg " + a + "\n";
    text += "options " + parts.options_sha + "\n";
    for (size_t i = 0; i < s.inputs.size(); ++i) {
      text += "input " + s.inputs[i].name + " " + parts.inputs[i].key + " " + parts.inputs[i].hash + "\n";
    }
    parts.hash = Sha256OfBytes(text);
    return parts;
  }

  static std::string Why(const HashParts& now, const Stamp& before) {
    if (!before.valid) return "no earlier run";
    if (now.version != before.version) return "the program changed (" + before.version + " -> " + now.version + ")";
    if (now.args != before.args) return "its command line changed";
    if (now.options_sha != before.options_sha) return "its options changed";
    std::map<std::string, std::string> old(before.inputs.begin(), before.inputs.end());
    for (const HashParts::Input& in : now.inputs) {
      const auto it = old.find(in.key);
      if (it == old.end()) return "a new input: " + in.path;
      if (it->second == in.hash) continue;
      if (!in.producer.empty()) return "its input from " + in.producer + " changed";
      return "its input " + in.path + " changed";
    }
    if (now.inputs.size() != before.inputs.size()) return "an input was removed";
    return "changed";
  }

  // Every stage's hash and whether it runs. A stage not selected keeps its folder: the stages after
  // it read what its stamp says.
  void Decide() {
    for (const PlannedStage& s : pipeline_.stages) {
      const Stamp stamp = ReadStamp(StageDir(s.name));
      if (!selected_[s.name]) {
        planned_hash_[s.name] = stamp.valid ? stamp.hash : "(not run)";
        continue;
      }
      for (const StageInput& in : s.inputs) {
        if (!in.producer.empty() && !selected_[in.producer] && planned_hash_[in.producer] == "(not run)") {
          ThrowInputError(in.where, "stage " + s.name + " reads " + in.producer + ", which has not run in " + run_dir_.string(),
                          "Run the pipeline without --only / --from / --stage first");
        }
      }
      const HashParts parts = Parts(s);
      parts_[s.name] = parts;
      planned_hash_[s.name] = parts.hash;
      std::string why = parts.hash == stamp.hash && stamp.valid ? "" : Why(parts, stamp);
      if (why.empty() && forced_[s.name]) why = options_.force ? "--force" : (options_.only.empty() ? "--from" : "--only");
      resume_[s.name] = !why.empty() && Resumable(s, parts.hash);
      if (resume_[s.name]) why += "; resumes its interrupted run";
      reason_[s.name] = why;
    }
  }

  // An interrupted run of the stage's program can be continued: its program can resume, its staging
  // folder holds a journal, and the run was started with the very hash the stage has now (the
  // attempt file the runner writes when it starts a stage; --force starts afresh).
  bool Resumable(const PlannedStage& s, const std::string& hash) const {
    const auto forced = forced_.find(s.name);
    if (s.tool->resume_flag.empty() || (forced != forced_.end() && forced->second)) return false;
    if (!fs::exists(StageDir(s.name).string() + ".partial/journal.csv")) return false;
    std::ifstream in(AttemptFile(s.name));
    std::string attempt;
    return std::getline(in, attempt) && attempt == hash;
  }
  fs::path AttemptFile(const std::string& stage) const { return run_dir_ / kWorkFolder / "attempts" / stage; }

  // The command that runs the stage: its stamp's, with the resume flag when it continues an
  // interrupted run (the stamp keeps the command without it).
  std::vector<std::string> RunCommand(const PlannedStage& s, const std::vector<std::string>& argv) const {
    std::vector<std::string> run = argv;
    if (resume_.count(s.name) > 0 && resume_.at(s.name)) run.push_back(s.tool->resume_flag);
    return run;
  }

  StageOutcome DryOutcome(const PlannedStage& s) const {
    StageOutcome o{s.name, s.tool->name, "", "", 0};
    if (!selected_.at(s.name)) {
      o.status = "not_run";
      o.reason = "not selected";
    } else if (reason_.at(s.name).empty()) {
      o.status = "would skip";
      o.reason = "unchanged";
    } else {
      o.status = "would run";
      o.reason = reason_.at(s.name);
      for (const std::string& a : RunCommand(s, Command(s, run_dir_ / kWorkFolder / s.name))) {
        o.command += (o.command.empty() ? "" : " ") + (a.find(' ') == std::string::npos ? a : "'" + a + "'");
      }
    }
    return o;
  }

  std::vector<std::string> Command(const PlannedStage& s, const fs::path& work) const {
    std::vector<std::string> argv = {s.schema->program.string()};
    argv.insert(argv.end(), s.schema->words.begin(), s.schema->words.end());
    for (const std::string& a : s.args) argv.push_back(Replace(a, kRunDirVariable, run_dir_.string()));
    if (!s.options_yaml.empty()) {
      argv.push_back("--config");
      argv.push_back((work / "options.yaml").string());
    }
    if (s.tool->out == StageTool::Out::kFolder) {
      argv.push_back("--out");
      argv.push_back(StageDir(s.name).string());
    } else if (s.tool->out == StageTool::Out::kFile) {
      argv.push_back("--out");
      argv.push_back((StageDir(s.name) / s.tool->out_file).string());
    }
    return argv;
  }

  // A stage folder may be replaced when a run made it: its stamp, the runner's marker or the
  // program's own output marker.
  bool Replaceable(const fs::path& dir) const {
    return fs::exists(dir / "stage.yaml") || fs::exists(dir / kStageMarker) || fs::exists(dir / kToolMarker);
  }

  void Prepare(const PlannedStage& s, const fs::path& work) const {
    const fs::path dir = StageDir(s.name);
    if (fs::exists(dir)) {
      if (!fs::is_directory(dir) || !Replaceable(dir)) {
        ThrowInputError(dir.string(), "the stage's folder holds files legtrack-run did not make",
                        "Move it away; legtrack-run never deletes what it did not make");
      }
      fs::remove_all(dir);
    }
    for (const StageInput& in : s.inputs) {
      const std::string path = Replace(in.path, kRunDirVariable, run_dir_.string());
      if (!fs::exists(path)) {
        ThrowInputError(in.where, "stage " + s.name + "'s input " + path + " was not made by " +
                                      (in.producer.empty() ? std::string("anyone") : in.producer),
                        "Look at " + (in.producer.empty() ? path : (StageDir(in.producer) / "log.txt").string()));
      }
    }
    fs::remove_all(work);
    fs::create_directories(work);
    if (!s.options_yaml.empty()) {
      WriteFileAtomically(work / "options.yaml", Replace(s.options_yaml, kRunDirVariable, run_dir_.string()));
    }
    if (s.tool->out != StageTool::Out::kFolder) {
      fs::create_directories(dir);
      WriteFileAtomically(dir / kStageMarker, "made by legtrack-run for stage " + s.name + "\n");
    }
  }

  void WriteStamp(const PlannedStage& s, const std::vector<std::string>& argv, const std::string& started, double seconds) const {
    const HashParts& parts = parts_.at(s.name);
    YAML::Emitter out;
    out << YAML::Comment("written by legtrack-run when the stage succeeded; a folder without it is never trusted");
    out << YAML::BeginMap;
    out << YAML::Key << "legtrack_stage" << YAML::Value << 1;
    out << YAML::Key << "stage" << YAML::Value << s.name;
    out << YAML::Key << "tool" << YAML::Value << s.tool->name;
    auto words = [&](const std::vector<std::string>& list) {  // quoted: "1.7" stays text when read back
      out << YAML::Flow << YAML::BeginSeq;
      for (const std::string& w : list) out << YAML::DoubleQuoted << w;
      out << YAML::EndSeq;
    };
    out << YAML::Key << "command" << YAML::Value;
    words(argv);
    out << YAML::Key << "command_template" << YAML::Value;
    words(parts.args);
    out << YAML::Key << "version" << YAML::Value << parts.version;
    out << YAML::Key << "hash" << YAML::Value << parts.hash;
    out << YAML::Key << "options_sha256" << YAML::Value << parts.options_sha;
    out << YAML::Key << "options" << YAML::Value;
    if (s.options_yaml.empty()) {
      out << YAML::Flow << YAML::BeginMap << YAML::EndMap;
    } else {
      out << YAML::Load(Replace(s.options_yaml, kRunDirVariable, run_dir_.string()));
    }
    out << YAML::Key << "inputs" << YAML::Value << YAML::BeginSeq;
    for (size_t i = 0; i < s.inputs.size(); ++i) {
      out << YAML::Flow << YAML::BeginMap << YAML::Key << "name" << YAML::Value << s.inputs[i].name << YAML::Key
          << "path" << YAML::Value << s.inputs[i].path << YAML::Key << "key" << YAML::Value << parts.inputs[i].key
          << YAML::Key << "sha256" << YAML::Value << parts.inputs[i].hash << YAML::EndMap;
    }
    out << YAML::EndSeq;
    out << YAML::Key << "started" << YAML::Value << started;
    out << YAML::Key << "seconds" << YAML::Value << YamlNumber(std::round(seconds * 10) / 10);
    out << YAML::EndMap;
    WriteYamlAtomically(StageDir(s.name) / "stage.yaml", out);
  }

  struct Running {
    const PlannedStage* stage;
    fs::path work;
    std::vector<std::string> argv;
    std::string started;
    Clock::time_point start;
  };

  static std::string LogTail(const fs::path& log, int lines) {
    std::ifstream in(log);
    std::vector<std::string> all;
    for (std::string line; std::getline(in, line);) all.push_back(line);
    std::string out;
    for (size_t i = all.size() > static_cast<size_t>(lines) ? all.size() - lines : 0; i < all.size(); ++i) {
      out += "    " + all[i] + "\n";
    }
    return out;
  }

  void Say(const std::string& line) {
    ClearStatus();
    std::cout << line << std::endl;
  }

  void ClearStatus() {
    if (status_shown_) {
      std::cerr << "\r\033[K" << std::flush;
      status_shown_ = false;
    }
  }

  // Whether the status line is drawn: on a terminal, outside CI, unless turned off.
  bool StatusShown() const { return options_.progress && isatty(2) && std::getenv("CI") == nullptr; }

  void ShowStatus(const std::map<pid_t, Running>& running, size_t done, size_t total) {
    if (!StatusShown()) return;
    std::string line = "[" + std::to_string(done) + "/" + std::to_string(total) + "]";
    for (const auto& [pid, r] : running) {
      line += " " + internal::RunningStageStatus(r.stage->name, std::chrono::duration<double>(Clock::now() - r.start).count(),
                                                 r.work / kProgressFile);
    }
    std::cerr << "\r\033[K" << line << std::flush;
    status_shown_ = true;
  }

  // The bookkeeping of one execution: what each stage came to, and the stages whose folders can be read
  // (done or skipped).
  struct Execution {
    std::map<std::string, StageOutcome> outcome;
    std::set<std::string> finished;
    size_t done = 0;
  };

  void Execute(RunSummary* summary) {
    Execution p;
    std::vector<const PlannedStage*> pending;
    size_t to_run = 0;
    for (const PlannedStage& s : pipeline_.stages) {
      if (!selected_[s.name]) {
        p.outcome[s.name] = {s.name, s.tool->name, "not_run", "not selected", 0};
        p.finished.insert(s.name);
      } else if (reason_[s.name].empty()) {
        p.outcome[s.name] = {s.name, s.tool->name, "skipped", "unchanged", 0};
        p.finished.insert(s.name);
      } else {
        pending.push_back(&s);
        ++to_run;
      }
    }
    const int jobs = std::max(1, options_.jobs);
    std::map<std::string, std::string> env;
    if (jobs > 1) {
      env["LEGTRACK_THREADS"] = std::to_string(std::max(1u, std::thread::hardware_concurrency() / jobs));
    }
    std::map<pid_t, Running> running;
    auto start_ready = [&] {
      for (auto it = pending.begin(); it != pending.end() && static_cast<int>(running.size()) < jobs && !summary->failed;) {
        const PlannedStage& s = **it;
        if (!std::all_of(s.waits_for.begin(), s.waits_for.end(), [&](const std::string& w) { return p.finished.count(w) > 0; })) {
          ++it;
          continue;
        }
        Running r{&s, run_dir_ / kWorkFolder / s.name, {}, UtcNow(), Clock::now()};
        try {
          Prepare(s, r.work);
          r.argv = Command(s, r.work);
          // The program's own progress (frames, rate, time left) for the status line (core/progress.h).
          std::map<std::string, std::string> stage_env = env;
          if (StatusShown()) stage_env[kProgressFileVariable] = (r.work / kProgressFile).string();
          fs::create_directories(AttemptFile(s.name).parent_path());
          WriteFileAtomically(AttemptFile(s.name), parts_.at(s.name).hash + "\n");
          const pid_t pid = StartProcess(RunCommand(s, r.argv), r.work / "log.txt", stage_env).pid;
          running[pid] = r;
          Say("[" + std::to_string(p.done + running.size()) + "/" + std::to_string(to_run) + "] " + s.name +
              " (legtrack-" + s.tool->name + "): " + reason_[s.name]);
        } catch (const InputError& e) {
          summary->failed = true;
          summary->failure = std::string("stage ") + s.name + ": " + e.what();
          p.outcome[s.name] = {s.name, s.tool->name, "failed", e.what(), 0};
        }
        it = pending.erase(it);
      }
    };
    start_ready();
    while (!running.empty()) {
      int code = 0;
      while (!AChildHasEnded()) {
        ShowStatus(running, p.done, to_run);
        std::this_thread::sleep_for(std::chrono::milliseconds(200));
      }
      const pid_t pid = WaitForAnyChild(&code);
      if (pid < 0 || running.count(pid) == 0) continue;
      const Running r = running.at(pid);
      running.erase(pid);
      ++p.done;
      StageEnded(r, code, summary, &p);
      start_ready();
    }
    ClearStatus();
    for (const PlannedStage* s : pending) p.outcome[s->name] = {s->name, s->tool->name, "not_run", "an earlier stage failed", 0};
    for (const PlannedStage& s : pipeline_.stages) summary->stages.push_back(p.outcome.at(s.name));
  }

  // A stage's program has ended with `code`: on success its log and options go beside its outputs,
  // its stamp is written last and its work folder removed; on failure the run stops with the end of
  // its log.
  void StageEnded(const Running& r, int code, RunSummary* summary, Execution* p) {
    const PlannedStage& s = *r.stage;
    const double seconds = std::chrono::duration<double>(Clock::now() - r.start).count();
    if (code == 0 && !fs::is_directory(StageDir(s.name))) code = -1;  // it wrote nothing
    if (code != 0) {
      summary->failed = true;
      const fs::path log = r.work / "log.txt";
      summary->failure = "stage " + s.name + " (legtrack-" + s.tool->name + ") failed with exit code " +
                         std::to_string(code) + "; the end of its log, " + log.string() + ":\n" + LogTail(log, 15);
      p->outcome[s.name] = {s.name, s.tool->name, "failed", "exit code " + std::to_string(code), seconds};
      Say("      " + s.name + " FAILED (exit code " + std::to_string(code) + ")");
      return;
    }
    const fs::path dir = StageDir(s.name);
    fs::copy_file(r.work / "log.txt", dir / "log.txt", fs::copy_options::overwrite_existing);
    std::vector<std::string> argv = r.argv;
    if (!s.options_yaml.empty()) {  // the options beside the outputs, and the command naming them there
      fs::copy_file(r.work / "options.yaml", dir / "options.yaml", fs::copy_options::overwrite_existing);
      std::replace(argv.begin(), argv.end(), (r.work / "options.yaml").string(), (dir / "options.yaml").string());
    }
    WriteStamp(s, argv, r.started, seconds);
    fs::remove(AttemptFile(s.name));
    fs::remove_all(r.work);
    p->finished.insert(s.name);
    p->outcome[s.name] = {s.name, s.tool->name, "ran", reason_[s.name], seconds};
    Say("      " + s.name + " done in " + FormatFixed(seconds, 1) + " s");
  }

  void WriteReport(RunSummary* summary, const std::string& started) {
    const fs::path program = options_.bin / "legtrack-report";
    if (!fs::exists(program)) {
      LogWarning("no report: " + program.string() + " is not built");
      return;
    }
    WriteRunYaml(*summary, started);  // the report reads it
    int code = 0;
    std::string err;
    RunAndCapture({program.string(), run_dir_.string()}, &code, &err);
    if (code != 0) {
      summary->failed = true;
      summary->failure = "the report (legtrack-report) failed: " + Trim(err);
      return;
    }
    summary->report = run_dir_ / "report" / "index.html";
  }

  void WriteRunYaml(const RunSummary& summary, const std::string& started) const {
    YAML::Emitter out;
    out << YAML::BeginMap;
    out << YAML::Key << "legtrack_run" << YAML::Value << 1;
    out << YAML::Key << "name" << YAML::Value << pipeline_.name;
    out << YAML::Key << "pipeline" << YAML::Value << pipeline_.file.string();
    out << YAML::Key << "started" << YAML::Value << started;
    out << YAML::Key << "seconds" << YAML::Value << YamlNumber(std::round(summary.seconds * 10) / 10);
    out << YAML::Key << "failed" << YAML::Value << summary.failed;
    out << YAML::Key << "stages" << YAML::Value << YAML::BeginSeq;
    for (const StageOutcome& o : summary.stages) {
      out << YAML::Flow << YAML::BeginMap << YAML::Key << "stage" << YAML::Value << o.stage << YAML::Key << "tool"
          << YAML::Value << o.tool << YAML::Key << "status" << YAML::Value << o.status << YAML::Key << "seconds"
          << YAML::Value << YamlNumber(std::round(o.seconds * 10) / 10) << YAML::Key << "reason" << YAML::Value
          << o.reason << YAML::EndMap;
    }
    out << YAML::EndSeq << YAML::EndMap;
    WriteYamlAtomically(run_dir_ / "run.yaml", out);
  }

  const Pipeline& pipeline_;
  RunOptions options_;
  fs::path run_dir_;
  HashCache hashes_;
  std::map<std::string, bool> selected_, forced_, resume_;
  std::map<std::string, std::string> planned_hash_, reason_;
  std::map<std::string, HashParts> parts_;
  int lock_fd_ = -1, stage_lock_fd_ = -1;
  bool status_shown_ = false;
};

}  // namespace

int RunSummary::Count(const std::string& status) const {
  return static_cast<int>(std::count_if(stages.begin(), stages.end(), [&](const StageOutcome& o) { return o.status == status; }));
}

std::string RunSummary::Table() const {
  size_t width = 5;
  for (const StageOutcome& o : stages) width = std::max(width, o.stage.size());
  std::ostringstream out;
  auto pad = [](const std::string& s, size_t w) { return s + std::string(w > s.size() ? w - s.size() : 0, ' '); };
  out << pad("stage", width) << "  " << pad("status", 10) << "  " << pad("time", 8) << "  why\n";
  for (const StageOutcome& o : stages) {
    out << pad(o.stage, width) << "  " << pad(o.status, 10) << "  "
        << pad(o.seconds > 0 ? FormatFixed(o.seconds, 1) + " s" : "", 8) << "  " << o.reason << "\n";
  }
  return out.str();
}

std::string RunSummary::BriefReport() const {
  std::string text = CountOf(Count("ran"), "stage") + " ran, " + std::to_string(Count("skipped")) + " unchanged";
  if (Count("would run") + Count("would skip") > 0) {
    text = CountOf(Count("would run"), "stage") + " would run, " + std::to_string(Count("would skip")) + " unchanged";
  }
  if (Count("not_run") > 0) text += ", " + std::to_string(Count("not_run")) + " not run";
  if (seconds > 0) text += ", in " + FormatFixed(seconds, 1) + " s";
  return text;
}

RunSummary RunPipeline(const Pipeline& pipeline, const RunOptions& options) { return Runner(pipeline, options).Run(); }

}  // namespace legtrack
