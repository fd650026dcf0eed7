// Pose2Sim's reference pose against the tracker's on the real footage, scored in the images by the
// tracker's own measures (bench/pose2sim_reference_support.cc; docs/VALIDATION.md "Tracking real
// footage", "Which pose the images support"). Everything is made from the shared files by the tools,
// as bench/track_pose2sim.sh makes it: the rig, the session, the subject model sized from the
// keypoints; the tracker's solve of one frame started from the reference stands for the tracker (the
// whole run's comparison, every 5th frame of the 100, is in the docs).
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>

#include "core/csv.h"
#include "core/data_dir.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

namespace fs = std::filesystem;

// The variants' indices in the scores CSV (bench/pose2sim_reference_support.cc's file comment).
constexpr int kReference = 1, kRetrackedFromReferenceNoPrior = 4, kReferenceAnglesPlaced = 7;

// The scored frame: mid-trial, the reference's pelvis 38 deg from the tracked run's.
constexpr int kScored = 60;

std::string Quoted(const fs::path& p) { return "'" + p.string() + "'"; }

// Runs a tool; fails the case (naming the tool, its arguments and its stderr) unless it exits 0.
#define RUN_TOOL(dir, tool, args)                                                             \
  do {                                                                                        \
    const fs::path err = (dir) / (std::string(tool) + ".stderr");                             \
    const std::string a = (args);                                                             \
    ASSERT_EQ(test::RunTool(tool, a, err), 0) << tool << " " << a << "\n" << test::ReadBytes(err); \
  } while (0)

// The pooled row (camera -1) of each variant at `frame`: column name -> value.
std::map<int, std::map<std::string, double>> PooledRows(const fs::path& csv, int frame) {
  const CsvTable table = ReadNumericCsv(csv, {.allow_nan = true});
  std::map<int, std::map<std::string, double>> out;
  for (const auto& row : table.rows) {
    if (row[0] != frame || row[2] != -1) continue;
    for (size_t c = 0; c < table.header.size(); ++c) out[static_cast<int>(row[1])][table.header[c]] = row[c];
  }
  return out;
}

TEST(RealFootage, TheTrackerLeavesPose2SimsReferencePoseForOneTheImagesSupportBetter) {
  test::ExpectLabel({"real_data"}, "reads the shared data and runs tools");
  const auto data = SharedDataDir();
  const fs::path demo = data ? *data / "video/pose2sim_balancing" : fs::path();
  if (!data || !fs::is_directory(demo)) GTEST_SKIP() << "shared data not found: " << demo;
  const fs::path dir = test::TempDir("reference_support");
  const fs::path trc = demo / "reference/pose-3d/S00_P00_T01_BalancingTrial_0-100_filt_butterworth.trc";
  const fs::path mot = demo / "reference/opensim/S00_P00_T01_BalancingTrial_filt_butterworth_0-100_LSTM.mot";
  // The rig and the session (bench/track_pose2sim.sh steps 1 and 2).
  RUN_TOOL(dir, "legtrack-calibrate",
      "import --from " + Quoted(demo / "calibration/Calib_scene.toml") + " --out " + Quoted(dir / "rig.yaml") +
          " --resize-camera int_cam01_img=1080x1920:letterbox --resize-camera int_cam02_img=1080x1920:letterbox");
  fs::create_directories(dir / "session");
  {
    std::ofstream s(dir / "session/session.yaml");
    s << "frame_rate: 60\nframe_pattern: \"{frame:06d}.png\"\nnum_frames: 100\ncameras:\n";
    for (int i = 1; i <= 4; ++i) {
      s << "  - name: int_cam0" << i << "_img\n    video: " << (demo / "videos").string() << "/cam0" << i << ".mp4\n";
    }
  }
  // The subject model sized from the keypoints (step 3).
  RUN_TOOL(dir, "pose2sim_keypoints", "measure --trc " + Quoted(trc) + " > " + Quoted(dir / "measures.txt"));
  const std::string measures = test::ReadBytes(dir / "measures.txt");
  RUN_TOOL(dir, "legtrack-model",
      "measured --out " + Quoted(dir / "model/subject.yaml") + " --mass 70 " + measures.substr(0, measures.find('\n')));
  RUN_TOOL(dir, "pose2sim_reference_support",
      "--session " + Quoted(dir / "session") + " --rig " + Quoted(dir / "rig.yaml") + " --model " +
          Quoted(dir / "model/subject.yaml") + " --reference " +
          Quoted(mot) + " --trc " + Quoted(trc) + " --frames " + std::to_string(kScored) + ":" +
          std::to_string(kScored) + " --out " + Quoted(dir / "scores.csv"));
  auto rows = PooledRows(dir / "scores.csv", kScored);
  ASSERT_EQ(rows.count(kReference) + rows.count(kReferenceAnglesPlaced) + rows.count(kRetrackedFromReferenceNoPrior),
            3u);
  const double reference = rows[kReference]["edge_support_own"];
  const double placed = rows[kReferenceAnglesPlaced]["edge_support_own"];
  const double retracked = rows[kRetrackedFromReferenceNoPrior]["edge_support_own"];
  std::printf("frame %d edge support: reference %.3f, its angles placed %.3f, re-tracked from it %.3f (pelvis %.1f deg "
              "away)\n",
              kScored, reference, placed, retracked, rows[kRetrackedFromReferenceNoPrior]["pelvis_to_reference_deg"]);
  // The reference is drawn where it belongs: its knee and ankle centres on the keypoints it was made
  // from (2.6 cm; the axes of OpenSim's ground and pelvis mapped right).
  EXPECT_LT(rows[kReference]["keypoint_distance_m"], 0.04);
  // Drawn with our model, the reference's pose has its edge in the image at 0.39 of its contour; its
  // joint angles with the pelvis placed as well as the images allow, at 0.47.
  EXPECT_LT(reference, 0.45);
  EXPECT_LT(placed, 0.52);
  // Started from it, the tracker's solve does not stay: it leaves for a pose the images support at
  // 0.64 (the tracked run's own pose at this frame: 0.65), its pelvis far from the reference's.
  EXPECT_GT(retracked, placed + 0.1);
  EXPECT_GT(retracked, 0.58);
  EXPECT_GT(rows[kRetrackedFromReferenceNoPrior]["pelvis_to_reference_deg"], 15.0);
}

}  // namespace
}  // namespace legtrack
