// A run's outputs, written together or not at all.
//
// Two shapes of output, one rule: a failed or killed run leaves nothing under a final name that a
// rerun would trust.
//
// - Files beside each other (a rig.yaml with its report and pictures, a model YAML with its mesh):
//   open one OutputTransaction after the inputs are validated. While it is open, every
//   AtomicFileWriter of the process (and so WriteFileAtomically, WriteYamlAtomically, WritePng,
//   WriteImage, the PLY writer) writes and checks its temporary file as usual but defers the rename:
//   Commit() first checks every destination (none may be a folder), then renames them all. Destroyed
//   without Commit() (an exception, a failed write of the last file), it removes every temporary and
//   no destination changes. A killed run leaves only hidden `.<name>.tmp.<pid>.<n>` files.
// - A folder of outputs (a session, a folder of posed meshes): write into StagedOutputFolder's
//   staging() ("<out>.partial"), then Commit() renames it to <out>. An existing <out> is replaced only
//   when allowed and when it is empty or this program made it (it holds the marker file that Commit()
//   writes); a user's folder or file is never deleted.
//
// Validate the paths before the work starts (CheckOutputFile, CheckOutputFolder): a read-only file
// system, a path that is a folder where a file is wanted, or a parent that is a file, then fail before
// minutes of computation, naming the path.
#pragma once

#include <filesystem>
#include <functional>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

namespace legtrack {

class OutputTransaction {
 public:
  OutputTransaction();
  ~OutputTransaction();
  OutputTransaction(const OutputTransaction&) = delete;
  OutputTransaction& operator=(const OutputTransaction&) = delete;

  // Renames every written temporary over its destination, in the order they were written. Throws
  // InputError naming the destination when one is a folder (then nothing is renamed) or a rename
  // fails (the rest are then removed).
  void Commit();

  // The open transaction of the process, or nullptr. Used by AtomicFileWriter.
  static OutputTransaction* Current();
  // Called by AtomicFileWriter::Commit() with its written, closed temporary.
  void Defer(std::filesystem::path temporary, std::filesystem::path destination);
  // How many files wait for Commit().
  size_t num_pending() const;

 private:
  void RemoveTemporaries();
  mutable std::mutex mutex_;
  std::vector<std::pair<std::filesystem::path, std::filesystem::path>> pending_;  // temporary, destination
  bool done_ = false;
};

// The name of the marker file that StagedOutputFolder writes into every folder it commits.
inline constexpr const char* kOutputFolderMarker = ".legtrack-output";

class StagedOutputFolder {
 public:
  // `out`: the final folder. `replace`: an existing folder made by this program (holding the marker)
  // may be replaced. `tool`: written into the marker (e.g. "legtrack-simulate"). Throws InputError,
  // before anything is written, when `out` is a file, a non-empty folder not made by this program, a
  // folder of ours without `replace`, or cannot be written; a staging folder left by a killed run of
  // this program is removed, any other "<out>.partial" is an error.
  // `also_ours` (optional): tells a folder this program wrote before it marked its folders (an
  // earlier version's), which is then treated as ours too.
  // `resume`: a staging folder left by a killed run of this program is kept as it is (resumed()
  // then says so) instead of being removed, for a stage that continues from what it holds.
  StagedOutputFolder(std::filesystem::path out, bool replace, std::string tool,
                     std::function<bool(const std::filesystem::path&)> also_ours = {}, bool resume = false);
  ~StagedOutputFolder();
  StagedOutputFolder(const StagedOutputFolder&) = delete;
  StagedOutputFolder& operator=(const StagedOutputFolder&) = delete;

  // Where to write: "<out>.partial", created.
  const std::filesystem::path& staging() const { return staging_; }
  const std::filesystem::path& out() const { return out_; }
  // The staging folder is a killed run's, kept (constructed with resume).
  bool resumed() const { return resumed_; }
  // Leaves the staging folder as it is (not committed, not removed), for a later run with resume.
  void LeaveForResume() { left_ = true; }
  // Writes the marker, replaces <out> (when allowed) and renames the staging folder to <out>.
  void Commit();

 private:
  std::filesystem::path out_;
  std::filesystem::path staging_;
  std::string tool_;
  std::function<bool(const std::filesystem::path&)> also_ours_;
  bool committed_ = false;
  bool resumed_ = false;
  bool left_ = false;

  bool Ours(const std::filesystem::path& dir) const;
};

// True when `dir` is a folder this program made (it holds kOutputFolderMarker).
bool IsOurOutputFolder(const std::filesystem::path& dir);

// Checks, without writing anything, that a file can be written at `path`: it is not a folder, its
// nearest existing ancestor is a folder (not a file) and writable (not on a read-only file system).
// Throws InputError naming `path` (and `what`, e.g. the option that gave it) otherwise.
void CheckOutputFile(const std::filesystem::path& path, const std::string& what = "");
// The same for a folder that will be created or written into: not a file, writable.
void CheckOutputFolder(const std::filesystem::path& path, const std::string& what = "");

}  // namespace legtrack
