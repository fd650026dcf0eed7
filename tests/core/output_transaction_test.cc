#include "core/output_transaction.h"

#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/atomic_file.h"
#include "core/error.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

using ::legtrack::test::ErrorOf;
using ::legtrack::test::ReadBytes;
using ::legtrack::test::TempDir;
using ::legtrack::test::WriteBytes;
using ::testing::HasSubstr;
using ::testing::Not;
namespace fs = std::filesystem;

// The names in a folder, hidden ones included.
std::vector<std::string> Names(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir)) names.push_back(entry.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

TEST(OutputTransaction, FilesAppearOnlyAtCommit) {
  const fs::path dir = TempDir("commit");
  {
    OutputTransaction transaction;
    WriteFileAtomically(dir / "report.yaml", "report\n");
    WriteFileAtomically(dir / "rig.yaml", "rig\n");
    EXPECT_EQ(transaction.num_pending(), 2u);
    EXPECT_FALSE(fs::exists(dir / "report.yaml"));
    transaction.Commit();
  }
  EXPECT_EQ(Names(dir), (std::vector<std::string>{"report.yaml", "rig.yaml"}));
  EXPECT_EQ(ReadBytes(dir / "rig.yaml"), "rig\n");
}

// The defect of calibrate, make-target, prior build and model: reports written, then the main file
// fails. Inside a transaction nothing is left, and the earlier files keep their old contents.
TEST(OutputTransaction, AFailureLeavesEveryDestinationAsItWas) {
  const fs::path dir = TempDir("failure");
  WriteBytes(dir / "report.yaml", "old report\n");
  fs::create_directories(dir / "rig.yaml");  // the main output is an existing folder
  const std::string error = ErrorOf([&] {
    OutputTransaction transaction;
    WriteFileAtomically(dir / "report.yaml", "new report\n");
    WriteFileAtomically(dir / "rig.yaml", "rig\n");
    transaction.Commit();
  });
  EXPECT_THAT(error, HasSubstr((dir / "rig.yaml").string() + ": is a folder, where a file is to be written"));
  EXPECT_THAT(error, Not(HasSubstr("Success")));
  EXPECT_EQ(ReadBytes(dir / "report.yaml"), "old report\n");
  EXPECT_EQ(Names(dir), (std::vector<std::string>{"report.yaml", "rig.yaml"}));
}

TEST(OutputTransaction, DestroyedWithoutCommitRemovesTheTemporaries) {
  const fs::path dir = TempDir("abandon");
  {
    OutputTransaction transaction;
    WriteFileAtomically(dir / "a.txt", "a");
  }
  EXPECT_TRUE(Names(dir).empty());
}

TEST(OutputTransaction, AnInnerTransactionJoinsTheOuterOne) {
  const fs::path dir = TempDir("nested");
  OutputTransaction outer;
  {
    OutputTransaction inner;
    WriteFileAtomically(dir / "a.txt", "a");
    inner.Commit();
  }
  EXPECT_FALSE(fs::exists(dir / "a.txt"));
  EXPECT_EQ(outer.num_pending(), 1u);
  outer.Commit();
  EXPECT_TRUE(fs::exists(dir / "a.txt"));
}

TEST(AtomicFile, AFolderAtTheDestinationIsNamedBeforeWriting) {
  const fs::path dir = TempDir("folder_dest");
  fs::create_directories(dir / "out.yaml");
  const std::string error = ErrorOf([&] { WriteFileAtomically(dir / "out.yaml", "x"); });
  EXPECT_THAT(error, HasSubstr("out.yaml: is a folder, where a file is to be written"));
  EXPECT_EQ(Names(dir), std::vector<std::string>{"out.yaml"});
}

// A disk that fills while the file is written: the error names the file and the cause, and neither
// the file nor its temporary is left (the writer checks the stream at its end).
TEST(AtomicFile, AFullDiskIsReportedAndLeavesNoFile) {
  const fs::path dir = TempDir("full");
  const int code = test::RunWithSmallFilesystem(dir, 64 * 1024, /*read_only=*/false, [&] {
    const std::string error = ErrorOf([&] { WriteFileAtomically(dir / "mesh.ply", std::string(1 << 20, 'x')); });
    const bool clean = fs::is_empty(dir);
    // The tmpfs hides what was in `dir` from this child only; the result comes back as the exit code.
    if (error.find((dir / "mesh.ply").string() + ": writing failed (No space left on device)") == std::string::npos) return 1;
    return clean ? 0 : 2;
  });
  if (code == test::kNoMount) GTEST_SKIP() << "this machine does not let the test mount a small file system";
  EXPECT_EQ(code, 0) << "1: the message, 2: a file was left";
}

TEST(AtomicFile, AReadOnlyFileSystemIsNamedBeforeAnythingIsWritten) {
  const fs::path dir = TempDir("readonly");
  const int code = test::RunWithSmallFilesystem(dir, 64 * 1024, /*read_only=*/true, [&] {
    const std::string check = ErrorOf([&] { CheckOutputFile(dir / "rig.yaml", "--out"); });
    const std::string write = ErrorOf([&] { WriteFileAtomically(dir / "rig.yaml", "x"); });
    if (check.find("(Read-only file system)") == std::string::npos) return 1;
    if (write.find((dir / "rig.yaml").string()) == std::string::npos ||
        write.find("Read-only file system") == std::string::npos) return 2;
    return 0;
  });
  if (code == test::kNoMount) GTEST_SKIP() << "this machine does not let the test mount a small file system";
  EXPECT_EQ(code, 0) << "1: the check's message, 2: the writer's";
}

// A killed run's hidden temporary (its process gone) is removed by the next write of the same file;
// one of a process that still runs is left alone.
TEST(AtomicFile, AKilledRunsTemporaryIsRemovedByTheNextWrite) {
  const fs::path dir = TempDir("stale");
  const pid_t child = fork();
  if (child == 0) _exit(0);
  waitpid(child, nullptr, 0);  // a pid that no longer runs
  const std::string stale = ".rig.yaml.tmp." + std::to_string(child) + ".0";
  const std::string live = ".rig.yaml.tmp." + std::to_string(getppid()) + ".3";
  WriteBytes(dir / stale, "half");
  WriteBytes(dir / live, "someone else's");
  WriteFileAtomically(dir / "rig.yaml", "rig\n");
  EXPECT_EQ(Names(dir), (std::vector<std::string>{live, "rig.yaml"}));
}

TEST(CheckOutputFile, FolderFileParentAndReadOnlyAreNamed) {
  const fs::path dir = TempDir("check");
  fs::create_directories(dir / "folder");
  WriteBytes(dir / "file", "x");
  EXPECT_THAT(ErrorOf([&] { CheckOutputFile(dir / "folder", "--out"); }),
              HasSubstr("--out " + (dir / "folder").string() + ": is a folder"));
  EXPECT_THAT(ErrorOf([&] { CheckOutputFile(dir / "file" / "a.yaml", "--out"); }),
              HasSubstr((dir / "file").string() + " is a file, not a folder"));
  EXPECT_THAT(ErrorOf([&] { CheckOutputFolder(dir / "file", "--out"); }), HasSubstr("is a file, where a folder"));
  EXPECT_EQ(ErrorOf([&] { CheckOutputFile(dir / "new" / "deeper" / "a.yaml"); }), "(no error)");
  EXPECT_EQ(ErrorOf([&] { CheckOutputFolder(dir / "folder"); }), "(no error)");
  EXPECT_EQ(Names(dir), (std::vector<std::string>{"file", "folder"})) << "a check writes nothing";
}

TEST(StagedOutputFolder, CommitsWholeAndReplacesOnlyItsOwnFolders) {
  const fs::path dir = TempDir("staged");
  const fs::path out = dir / "session";
  {
    StagedOutputFolder staged(out, /*replace=*/false, "legtrack-test");
    WriteBytes(staged.staging() / "a.txt", "1");
    EXPECT_FALSE(fs::exists(out));
    staged.Commit();
  }
  EXPECT_TRUE(IsOurOutputFolder(out));
  EXPECT_EQ(Names(out), (std::vector<std::string>{kOutputFolderMarker, "a.txt"}));
  EXPECT_THAT(ErrorOf([&] { StagedOutputFolder(out, false, "legtrack-test"); }),
              HasSubstr("exists (an earlier run's)"));
  {
    StagedOutputFolder staged(out, /*replace=*/true, "legtrack-test");
    WriteBytes(staged.staging() / "b.txt", "2");
    staged.Commit();
  }
  EXPECT_EQ(Names(out), (std::vector<std::string>{kOutputFolderMarker, "b.txt"})) << "no stale files of the earlier run";
  EXPECT_EQ(Names(dir), std::vector<std::string>{"session"});

  // A user's folder and a user's file are never replaced.
  const fs::path users = dir / "users";
  fs::create_directories(users);
  WriteBytes(users / "thesis.tex", "x");
  EXPECT_THAT(ErrorOf([&] { StagedOutputFolder(users, true, "legtrack-test"); }),
              HasSubstr("holds files this program did not write"));
  WriteBytes(dir / "notes.txt", "x");
  EXPECT_THAT(ErrorOf([&] { StagedOutputFolder(dir / "notes.txt", true, "legtrack-test"); }),
              HasSubstr("is a file, where a folder"));
  EXPECT_EQ(ReadBytes(users / "thesis.tex"), "x");
  EXPECT_EQ(ReadBytes(dir / "notes.txt"), "x");
}

TEST(StagedOutputFolder, AFailedRunLeavesNothingAndAKilledOneIsCleanedByTheRerun) {
  const fs::path dir = TempDir("staged_fail");
  const fs::path out = dir / "frames";
  EXPECT_THAT(ErrorOf([&] {
                StagedOutputFolder staged(out, false, "legtrack-test");
                WriteBytes(staged.staging() / "frame_0.ply", "half");
                ThrowInputError("frame 1", "bad pose");
              }),
              HasSubstr("bad pose"));
  EXPECT_TRUE(Names(dir).empty());

  // A killed run: the child is killed while its staging folder exists.
  const pid_t child = fork();
  if (child == 0) {
    StagedOutputFolder staged(out, false, "legtrack-test");
    WriteBytes(staged.staging() / "frame_0.ply", "half");
    _exit(0);  // no destructor runs, as after SIGKILL
  }
  int status = 0;
  waitpid(child, &status, 0);
  EXPECT_FALSE(fs::exists(out)) << "a killed run's outputs are not under the final name";
  {
    StagedOutputFolder staged(out, false, "legtrack-test");
    WriteBytes(staged.staging() / "frame_9.ply", "whole");
    staged.Commit();
  }
  EXPECT_EQ(Names(out), (std::vector<std::string>{kOutputFolderMarker, "frame_9.ply"}));
  // A ".partial" folder that is not ours is an error, not deleted.
  fs::create_directories(dir / "other.partial");
  WriteBytes(dir / "other.partial" / "mine.txt", "x");
  EXPECT_THAT(ErrorOf([&] { StagedOutputFolder(dir / "other", false, "legtrack-test"); }),
              HasSubstr("was not made by this program"));
  EXPECT_TRUE(fs::exists(dir / "other.partial" / "mine.txt"));
}

}  // namespace
}  // namespace legtrack
