// The calibration's interface end to end on detection files: the library entry point and the
// executable write rig.yaml (read back), the report, the options and the coverage pictures; bad input
// is an error that writes nothing.
#include "calib/calibration_io.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "calib/synthetic_detections.h"
#include "calib/target_generator.h"
#include "core/atomic_file.h"
#include "core/cli.h"
#include "core/error.h"
#include "core/rig_io.h"
#include "sim/rig_generator.h"
#include "tests/test_util.h"

namespace legtrack::calib {
namespace {

using ::legtrack::test::TempDir;

namespace fs = std::filesystem;

struct Files {
  fs::path target, detections;
  Rig truth;
  Detections det;
};

Files WriteScene(const fs::path& dir, int num_poses = 25) {
  Files f;
  const Target target = MakeCubeTarget(CubeTargetOptions{});
  f.target = dir / "cube.yaml";
  WriteTarget(f.target, target);
  RingRigOptions ro;
  ro.image_width = 1280;
  ro.image_height = 1024;
  f.truth = GenerateRingRig(ro);
  RandomPosesOptions po;
  po.num_poses = num_poses;
  std::vector<std::string> frames;
  for (int i = 0; i < num_poses; ++i) {
    char name[16];
    std::snprintf(name, sizeof(name), "%06d", i);
    frames.push_back(name);
  }
  f.det = MakeSyntheticDetections(target, f.truth, frames, RandomTargetPoses(po));
  f.detections = dir / "detections";
  WriteDetections(f.detections, f.det);
  return f;
}

int RunTool(const std::string& args, const fs::path& stderr_path) {
  return ::legtrack::test::RunTool("legtrack-calibrate", "--quiet " + args, stderr_path);
}

TEST(CalibrationIo, LibraryEntryPointWritesEverythingFromDetectionFiles) {
  const fs::path dir = TempDir("lib");
  const Files f = WriteScene(dir);
  CalibrationRunInputs in;
  in.target = f.target;
  in.detections = f.detections;
  in.out = dir / "out" / "rig.yaml";
  CalibrationOptions options;
  options.world.floor_frame = "000000";
  const CalibrationResult result = RunCalibration(in, options);
  ASSERT_TRUE(result.summary.IsSolutionUsable());
  const Rig back = ReadRig(in.out);
  ASSERT_EQ(back.cameras.size(), 4u);
  for (size_t c = 0; c < 4; ++c) {
    EXPECT_EQ(back.cameras[c].name, result.rig.cameras[c].name);
    EXPECT_EQ(back.cameras[c].IntrinsicsVector(), result.rig.cameras[c].IntrinsicsVector());
    EXPECT_EQ(back.cameras[c].cam_from_world.translation, result.rig.cameras[c].cam_from_world.translation);
  }
  EXPECT_EQ(back.world.kind, WorldFrameKind::kFloor);
  ASSERT_EQ(back.summary.size(), 4u);
  EXPECT_GT(back.summary[0].observations, 100);
  EXPECT_LT(back.summary[0].rms_px, 0.3);
  const std::string report = ReadFileToString(dir / "out" / "rig_report.yaml");
  for (const char* key : {"wand_check:", "standard_deviation:", "worst_observations:", "time_offsets:", "images:",
                          "tags:", "rejected_outliers:", "warnings:"}) {
    EXPECT_NE(report.find(key), std::string::npos) << key;
  }
  const std::string opts = ReadFileToString(dir / "out" / "rig_options.yaml");
  EXPECT_NE(opts.find(VersionString()), std::string::npos);
  EXPECT_NE(opts.find("floor_frame: 000000"), std::string::npos) << opts;
  for (const Camera& c : back.cameras) EXPECT_TRUE(fs::exists(dir / "out" / ("rig_coverage_" + c.name + ".png")));
}

TEST(CalibrationIo, ExecutableCalibratesAndRefusesBadInputWithoutWriting) {
  const fs::path dir = TempDir("cli");
  const Files f = WriteScene(dir);
  const fs::path err = dir / "stderr.txt";
  const int ok = RunTool("--target " + f.target.string() + " --detections " + f.detections.string() + " --out " +
                             (dir / "rig.yaml").string() + " --no-covariance",
                         err);
  if (ok == -2) GTEST_SKIP() << "legtrack-calibrate not built";
  ASSERT_EQ(ok, 0) << ReadFileToString(err);
  const Rig rig = ReadRig(dir / "rig.yaml");
  EXPECT_EQ(rig.world.kind, WorldFrameKind::kTarget);
  EXPECT_EQ(rig.cameras.size(), 4u);

  // Fixed intrinsics from a rig file: those cameras keep them.
  Rig fixed;
  fixed.cameras = {f.truth.cameras[0]};
  WriteRig(dir / "fixed.yaml", fixed);
  ASSERT_EQ(RunTool("--target " + f.target.string() + " --detections " + f.detections.string() +
                        " --fixed-intrinsics " + (dir / "fixed.yaml").string() + " --out " +
                        (dir / "rig_fixed.yaml").string() + " --no-covariance",
                    err),
            0)
      << ReadFileToString(err);
  const Rig with_fixed = ReadRig(dir / "rig_fixed.yaml");
  EXPECT_EQ(with_fixed.Find(fixed.cameras[0].name)->IntrinsicsVector(), fixed.cameras[0].IntrinsicsVector());

  // No detections at all.
  Detections none = f.det;
  for (auto& c : none.cameras) c.frames.clear();
  WriteDetections(dir / "none", none);
  EXPECT_EQ(RunTool("--target " + f.target.string() + " --detections " + (dir / "none").string() + " --out " +
                        (dir / "bad" / "rig.yaml").string(),
                    err),
            kExitInputError);
  EXPECT_NE(ReadFileToString(err).find("no detections at all"), std::string::npos) << ReadFileToString(err);
  // Disconnected camera graph: named groups.
  Detections split = f.det;
  for (size_t c = 0; c < split.cameras.size(); ++c) {
    auto& frames = split.cameras[c].frames;
    frames.erase(std::remove_if(frames.begin(), frames.end(),
                                [&](const FrameDetections& fd) { return (std::stoi(fd.frame) % 2 == 0) == (c < 2); }),
                 frames.end());
  }
  WriteDetections(dir / "split", split);
  EXPECT_EQ(RunTool("--target " + f.target.string() + " --detections " + (dir / "split").string() + " --out " +
                        (dir / "bad" / "rig.yaml").string(),
                    err),
            kExitInputError);
  const std::string message = ReadFileToString(err);
  EXPECT_NE(message.find("{cam1, cam2} | {cam3, cam4}"), std::string::npos) << message;
  // A camera the target run misses (no tags in any of its frames).
  Detections blind = f.det;
  blind.cameras[2].frames.resize(1);
  blind.cameras[2].frames[0].tags.clear();
  WriteDetections(dir / "blind", blind);
  EXPECT_EQ(RunTool("--target " + f.target.string() + " --detections " + (dir / "blind").string() + " --out " +
                        (dir / "bad" / "rig.yaml").string(),
                    err),
            kExitInputError);
  EXPECT_NE(ReadFileToString(err).find(blind.cameras[2].name), std::string::npos);
  EXPECT_FALSE(fs::exists(dir / "bad")) << "nothing half-written";
  // Missing arguments.
  EXPECT_EQ(RunTool("--target " + f.target.string(), err), kExitInputError);
}

}  // namespace
}  // namespace legtrack::calib
