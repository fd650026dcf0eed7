#include "core/output_transaction.h"

#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <fstream>

#include "core/cli.h"
#include "core/error.h"

namespace legtrack {
namespace fs = std::filesystem;
namespace {

// The outermost open transaction; an inner one joins it (its Commit() and destructor do nothing).
std::atomic<OutputTransaction*> g_current{nullptr};

constexpr const char* kStagingMarker = ".legtrack-staging";

std::string Named(const fs::path& path, const std::string& what) {
  return what.empty() ? path.string() : what + " " + path.string();
}

// The nearest ancestor of `path` (itself included) that exists.
fs::path NearestExisting(const fs::path& path) {
  fs::path p = fs::absolute(path);
  std::error_code ec;
  while (!p.empty() && !fs::exists(p, ec)) {
    if (p == p.parent_path()) break;
    p = p.parent_path();
  }
  return p;
}

void CheckWritableAncestor(const fs::path& path, const std::string& what) {
  const fs::path ancestor = NearestExisting(path.has_parent_path() ? path.parent_path() : fs::path("."));
  std::error_code ec;
  if (!fs::is_directory(ancestor, ec)) {
    ThrowInputError(Named(path, what), ancestor.string() + " is a file, not a folder",
                    "Choose an output path whose folders are folders");
  }
  if (::access(ancestor.c_str(), W_OK) != 0) {
    ThrowInputError(Named(path, what),
                    "cannot write into " + ancestor.string() + " (" + std::strerror(errno) + ")",
                    "Choose an output location you can write to (not a read-only file system)");
  }
}

bool IsEmptyFolder(const fs::path& dir) {
  std::error_code ec;
  return fs::is_directory(dir, ec) && fs::is_empty(dir, ec);
}

}  // namespace

OutputTransaction::OutputTransaction() {
  OutputTransaction* expected = nullptr;
  g_current.compare_exchange_strong(expected, this);
}

OutputTransaction::~OutputTransaction() {
  if (g_current.load() != this) return;  // joined an enclosing transaction
  if (!done_) RemoveTemporaries();
  g_current.store(nullptr);
}

OutputTransaction* OutputTransaction::Current() { return g_current.load(); }

void OutputTransaction::Defer(fs::path temporary, fs::path destination) {
  std::lock_guard<std::mutex> lock(mutex_);
  pending_.emplace_back(std::move(temporary), std::move(destination));
}

size_t OutputTransaction::num_pending() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return pending_.size();
}

void OutputTransaction::RemoveTemporaries() {
  std::lock_guard<std::mutex> lock(mutex_);
  for (const auto& [temporary, destination] : pending_) {
    std::error_code ec;
    fs::remove(temporary, ec);
  }
  pending_.clear();
}

void OutputTransaction::Commit() {
  if (g_current.load() != this) return;  // the enclosing transaction commits
  LEGTRACK_CHECK(!done_) << "OutputTransaction::Commit() called twice";
  std::vector<std::pair<fs::path, fs::path>> pending;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    pending = pending_;
  }
  for (const auto& [temporary, destination] : pending) {
    std::error_code ec;
    if (fs::is_directory(destination, ec)) {
      RemoveTemporaries();
      done_ = true;
      ThrowInputError(destination.string(), "is a folder, where a file is to be written",
                      "Give a file path (nothing was written), or move the folder away");
    }
  }
  for (size_t i = 0; i < pending.size(); ++i) {
    std::error_code ec;
    fs::rename(pending[i].first, pending[i].second, ec);
    if (ec) {
      const std::string reason = ec.message();
      for (size_t j = i; j < pending.size(); ++j) fs::remove(pending[j].first, ec);
      done_ = true;
      ThrowInputError(pending[i].second.string(), "cannot replace the file (" + reason + ")",
                      "Check the folder's permissions and free space");
    }
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    pending_.clear();
  }
  done_ = true;
}

bool IsOurOutputFolder(const fs::path& dir) {
  std::error_code ec;
  return fs::is_directory(dir, ec) && fs::is_regular_file(dir / kOutputFolderMarker, ec);
}

void CheckOutputFile(const fs::path& path, const std::string& what) {
  if (path.empty()) ThrowInputError(what.empty() ? "output" : what, "no output path given");
  std::error_code ec;
  if (fs::is_directory(path, ec)) {
    ThrowInputError(Named(path, what), "is a folder, where a file is to be written",
                    "Give a file path, e.g. " + (path / "out.yaml").string());
  }
  CheckWritableAncestor(path, what);
}

void CheckOutputFolder(const fs::path& path, const std::string& what) {
  if (path.empty()) ThrowInputError(what.empty() ? "output" : what, "no output folder given");
  std::error_code ec;
  if (fs::exists(path, ec) && !fs::is_directory(path, ec)) {
    ThrowInputError(Named(path, what), "is a file, where a folder is to be written",
                    "Give a folder path (the file was left as it is)");
  }
  CheckWritableAncestor(fs::exists(path, ec) ? path / "x" : path, what);
}

bool StagedOutputFolder::Ours(const fs::path& dir) const {
  return IsOurOutputFolder(dir) || (also_ours_ && also_ours_(dir));
}

StagedOutputFolder::StagedOutputFolder(fs::path out, bool replace, std::string tool,
                                       std::function<bool(const fs::path&)> also_ours, bool resume)
    : out_(std::move(out)), tool_(std::move(tool)), also_ours_(std::move(also_ours)) {
  CheckOutputFolder(out_, "the output folder");
  std::error_code ec;
  if (fs::exists(out_, ec) && !IsEmptyFolder(out_)) {
    if (!Ours(out_)) {
      ThrowInputError(out_.string(), "the output folder exists and holds files this program did not write",
                      "Choose another folder (nothing in it was changed)");
    }
    if (!replace) {
      ThrowInputError(out_.string(), "the output folder exists (an earlier run's)",
                      "Choose another folder, or allow overwriting it");
    }
  }
  staging_ = out_;
  staging_ += ".partial";
  if (fs::exists(staging_, ec)) {
    if (!fs::is_directory(staging_, ec) || !fs::exists(staging_ / kStagingMarker, ec)) {
      ThrowInputError(staging_.string(), "exists and was not made by this program",
                      "Move it away: it is where the outputs are staged until they are complete");
    }
    if (resume) {
      resumed_ = true;
      return;
    }
    fs::remove_all(staging_, ec);  // a killed run's staging folder
    if (ec) ThrowInputError(staging_.string(), "cannot remove an earlier run's staging folder (" + ec.message() + ")");
  }
  fs::create_directories(staging_, ec);
  if (ec) ThrowInputError(staging_.string(), "cannot create the staging folder (" + ec.message() + ")");
  std::ofstream marker(staging_ / kStagingMarker);
  marker << tool_ << " staging folder: removed when the run completes\n";
  if (!marker) ThrowInputError(staging_.string(), "cannot write into the staging folder (disk full?)");
}

StagedOutputFolder::~StagedOutputFolder() {
  if (committed_ || left_) return;
  std::error_code ec;
  fs::remove_all(staging_, ec);
}

void StagedOutputFolder::Commit() {
  LEGTRACK_CHECK(!committed_) << "StagedOutputFolder::Commit() called twice for " << out_;
  std::error_code ec;
  {
    std::ofstream marker(staging_ / kOutputFolderMarker);
    marker << "written by " << tool_ << " (" << VersionString() << ")\n";
    marker.close();
    if (!marker) ThrowInputError(staging_.string(), "cannot write the folder's marker file (disk full?)", "Free space and run again");
  }
  fs::remove(staging_ / kStagingMarker, ec);
  fs::path replaced;
  if (fs::exists(out_, ec)) {
    if (IsEmptyFolder(out_)) {
      fs::remove(out_, ec);
    } else {
      LEGTRACK_CHECK(Ours(out_)) << out_ << " changed while the run wrote its outputs";
      replaced = out_;
      replaced += ".replaced." + std::to_string(::getpid());
      fs::rename(out_, replaced, ec);
      if (ec) ThrowInputError(out_.string(), "cannot move the earlier run's folder aside (" + ec.message() + ")");
    }
  }
  if (out_.has_parent_path()) fs::create_directories(out_.parent_path(), ec);
  fs::rename(staging_, out_, ec);
  if (ec) {
    const std::string reason = ec.message();
    if (!replaced.empty()) fs::rename(replaced, out_, ec);
    ThrowInputError(out_.string(), "cannot move the finished outputs into place (" + reason + ")");
  }
  committed_ = true;
  if (!replaced.empty()) fs::remove_all(replaced, ec);
}

}  // namespace legtrack
