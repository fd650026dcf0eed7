// The calibration's interface end to end on detection files: the library entry point and the
// executable write rig.yaml (read back), the report, the options and the coverage pictures; bad input
// is an error that writes nothing.
#include "calib/calibration_io.h"

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "calib/synthetic_detections.h"
#include "calib/target_generator.h"
#include "core/atomic_file.h"
#include "core/cli.h"
#include "core/error.h"
#include "core/image_file.h"
#include "core/rig_io.h"
#include "sim/rig_generator.h"
#include "tests/cli_help.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

using ::legtrack::test::ErrorOf;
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
  for (const Camera& c : back.cameras) {
    EXPECT_TRUE(fs::exists(dir / "out" / ("rig_coverage_" + c.name + ".png")));
    EXPECT_TRUE(fs::exists(dir / "out" / ("rig_uncertainty_" + c.name + ".png")));
  }
  for (const char* key : {"max_extrapolation_ratio:", "min_extrapolation_px:", "grid_cols:", "grid_rows:"}) {
    EXPECT_NE(opts.find(key), std::string::npos) << key;
  }

  // The pixel standard deviations read back from the report equal the result's (to its 1e-6 rounding).
  const YAML::Node root = YAML::Load(report);
  const YAML::Node summary = root["summary"]["pixel_standard_deviation"];
  ASSERT_TRUE(summary.IsMap()) << report.substr(0, 2000);
  EXPECT_NEAR(summary["max_image_px"].as<double>(), result.summary.max_pixel_sigma_px, 1e-6);
  EXPECT_NEAR(summary["max_observed_px"].as<double>(), result.summary.max_pixel_sigma_observed_px, 1e-6);
  EXPECT_EQ(summary["camera"].as<std::string>(), result.summary.max_pixel_sigma_camera);
  ASSERT_EQ(root["cameras"].size(), result.pixel_uncertainty.size());
  for (size_t c = 0; c < result.pixel_uncertainty.size(); ++c) {
    const CameraPixelUncertainty& u = result.pixel_uncertainty[c];
    ASSERT_TRUE(u.valid && u.has_observed);
    const YAML::Node n = root["cameras"][c]["pixel_standard_deviation"];
    ASSERT_TRUE(n.IsMap()) << u.camera;
    EXPECT_NEAR(n["max_image_px"].as<double>(), u.max_image_px, 1e-6);
    EXPECT_NEAR(n["max_image_at_px"][0].as<double>(), u.max_image_at.x(), 1e-6);
    EXPECT_NEAR(n["max_image_at_px"][1].as<double>(), u.max_image_at.y(), 1e-6);
    EXPECT_EQ(n["max_image_where"].as<std::string>(), u.max_image_where);
    EXPECT_NEAR(n["max_observed_px"].as<double>(), u.max_observed_px, 1e-6);
    EXPECT_NEAR(n["max_observed_at_px"][0].as<double>(), u.max_observed_at.x(), 1e-6);
    EXPECT_NEAR(n["max_observed_at_px"][1].as<double>(), u.max_observed_at.y(), 1e-6);
    EXPECT_EQ(n["max_observed_where"].as<std::string>(), u.max_observed_where);
    EXPECT_NEAR(n["observed_hull_fraction"].as<double>(), u.observed_hull_fraction, 1e-4);
    EXPECT_NEAR(n["principal_point_px"].as<double>(), u.principal_point_px, 1e-6);
    EXPECT_GT(u.max_image_px, 0);
  }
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

TEST(CalibrationIo, OneStepCalibrationTakesTheDetectStepsPointTargetOptions) {
  // Five pairs of the real OpenCV chessboard stereo set, calibrated from their images in one step with the point
  // detector's options of `detect`; the detection files record them.
  LEGTRACK_REQUIRE_CALIB_DIR();
  const fs::path dir = TempDir("one_step");
  for (const char* side : {"left", "right"}) {
    fs::create_directories(dir / "images" / side);
    for (const char* n : {"01", "02", "03", "04", "05"}) {  // 5 views each: enough, and sb is slow
      fs::create_symlink(::legtrack::test::CalibDataDir() / "opencv_chessboard_stereo" / (std::string(side) + n + ".jpg"),
                         dir / "images" / side / (std::string(n) + ".jpg"));
    }
  }
  const fs::path err = dir / "stderr.txt";
  const std::string target = (dir / "chess.yaml").string();
  const int made = RunTool("make-target chessboard --inner-corners-x 9 --inner-corners-y 6 --square-size 0.025 --out " +
                               target,
                           err);
  if (made == -2) GTEST_SKIP() << "legtrack-calibrate not built";
  ASSERT_EQ(made, 0) << ReadFileToString(err);
  const std::string common = "--target " + target + " --images " + (dir / "images").string() + " --no-covariance";
  ASSERT_EQ(RunTool(common + " --chessboard-method sb --subpix-half-window 5 --fixed-subpix-window --out " +
                        (dir / "cal" / "rig.yaml").string(),
                    err),
            0)
      << ReadFileToString(err);
  const std::string detections = ReadFileToString(dir / "cal" / "rig_detections" / "detections.yaml");
  EXPECT_NE(detections.find("method=sb"), std::string::npos) << detections.substr(0, 600);
  EXPECT_NE(detections.find("subpix_half_window=5"), std::string::npos) << detections.substr(0, 600);
  EXPECT_EQ(ReadRig(dir / "cal" / "rig.yaml").cameras.size(), 2u);
  // A bad name is refused by both commands alike, naming the flag, before anything is written.
  EXPECT_EQ(RunTool(common + " --chessboard-method nope --out " + (dir / "bad" / "rig.yaml").string(), err),
            kExitInputError);
  const std::string one_step = ReadFileToString(err);
  EXPECT_NE(one_step.find("--chessboard-method"), std::string::npos) << one_step;
  EXPECT_EQ(RunTool("detect --target " + target + " --images " + (dir / "images").string() +
                        " --chessboard-method nope --out " + (dir / "bad").string(),
                    err),
            kExitInputError);
  EXPECT_EQ(ReadFileToString(err), one_step);
  EXPECT_FALSE(fs::exists(dir / "bad"));
}

// The names in a folder, hidden ones included (temporaries of a failed write would show).
std::vector<std::string> Names(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir)) names.push_back(entry.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

CalibrationRunInputs Inputs(const Files& f, const fs::path& out) {
  CalibrationRunInputs in;
  in.target = f.target;
  in.detections = f.detections;
  in.out = out;
  return in;
}

// Issue 16: a folder where one of the run's files goes (the rig itself: named before the work starts;
// the report: found when the files are committed) leaves no file of the run, and the message names it.
TEST(CalibrationIo, AFolderAtAnOutputPathLeavesNoFileOfTheRun) {
  const fs::path dir = TempDir("folder_at_out");
  const Files f = WriteScene(dir, 12);
  CalibrationOptions options;
  options.compute_covariance = false;
  fs::create_directories(dir / "a" / "rig.yaml");
  const std::string at_rig = ErrorOf([&] { RunCalibration(Inputs(f, dir / "a" / "rig.yaml"), options); });
  EXPECT_NE(at_rig.find((dir / "a" / "rig.yaml").string() + ": is a folder, where a file is to be written"),
            std::string::npos)
      << at_rig;
  EXPECT_EQ(Names(dir / "a"), std::vector<std::string>{"rig.yaml"});
  EXPECT_TRUE(fs::is_empty(dir / "a" / "rig.yaml"));
  fs::create_directories(dir / "b" / "rig_report.yaml");
  const std::string at_report = ErrorOf([&] { RunCalibration(Inputs(f, dir / "b" / "rig.yaml"), options); });
  EXPECT_NE(at_report.find("rig_report.yaml: is a folder, where a file is to be written"), std::string::npos)
      << at_report;
  EXPECT_EQ(Names(dir / "b"), std::vector<std::string>{"rig_report.yaml"});
}

// Issue 16: the disk fills while the run's files are written: the message names the file and the cause,
// and none of the files is left (not the report and pictures without the rig).
TEST(CalibrationIo, AFullDiskLeavesNoFileOfTheRun) {
  const fs::path dir = TempDir("full_disk");
  const Files f = WriteScene(dir, 12);
  fs::create_directories(dir / "out");
  const int code = test::RunWithSmallFilesystem(dir / "out", 48 * 1024, /*read_only=*/false, [&] {
    CalibrationOptions options;
    options.num_threads = 1;
    const std::string error = ErrorOf([&] { RunCalibration(Inputs(f, dir / "out" / "rig.yaml"), options); });
    if (error.find("No space left on device") == std::string::npos) {
      std::fprintf(stderr, "%s\n", error.c_str());
      return 1;
    }
    return fs::is_empty(dir / "out") ? 0 : 2;
  });
  if (code == test::kNoMount) GTEST_SKIP() << "this machine does not let the test mount a small file system";
  EXPECT_EQ(code, 0) << "1: the message, 2: a file was left";
}

// Issue 16: output locations that cannot be written are named with the project's message (exit 2, not
// "unexpected failure" with raw file-system text) before any work, for every command.
TEST(CalibrationIo, UnwritableOutputLocationsAreNamedBeforeAnyWork) {
  const fs::path dir = TempDir("unwritable");
  const Files f = WriteScene(dir, 6);
  const fs::path err = dir / "stderr.txt";
  WriteFileAtomically(dir / "a_file", "x");
  fs::create_directories(dir / "a_folder");
  fs::create_directories(dir / "images" / "cam1");
  WritePng(dir / "images" / "cam1" / "000000.png", MakeBgrImage(8, 8, Bgr8::Gray(128)));
  const std::string target = " --target " + f.target.string();
  struct Case {
    std::string args, message;
  };
  const std::vector<Case> cases = {
      {"detect" + target + " --images " + (dir / "images").string() + " --out " + (dir / "a_file").string(),
       (dir / "a_file").string() + ": is a file, where a folder is to be written"},
      {"detect" + target + " --images " + (dir / "images").string() + " --out " + (dir / "a_file" / "det").string(),
       (dir / "a_file").string() + " is a file, not a folder"},
      {target + " --detections " + f.detections.string() + " --out " + (dir / "a_folder").string(),
       "--out " + (dir / "a_folder").string() + ": is a folder, where a file is to be written"},
      {target + " --detections " + f.detections.string() + " --out " + (dir / "a_file" / "rig.yaml").string(),
       (dir / "a_file").string() + " is a file, not a folder"},
      {"make-target cube --out " + (dir / "a_folder").string(), ": is a folder, where a file is to be written"},
      {"compare " + f.target.string() + " " + f.target.string() + " --out " + (dir / "a_folder").string(),
       ": is a folder, where a file is to be written"},
  };
  for (const Case& c : cases) {
    const int code = RunTool(c.args, err);
    if (code == -2) GTEST_SKIP() << "legtrack-calibrate not built";
    const std::string message = ReadFileToString(err);
    EXPECT_EQ(code, kExitInputError) << c.args << "\n" << message;
    EXPECT_NE(message.find(c.message), std::string::npos) << c.args << "\n" << message;
    EXPECT_EQ(message.find("unexpected failure"), std::string::npos) << message;
  }
  EXPECT_TRUE(fs::is_empty(dir / "a_folder"));
  // A read-only file system.
  fs::create_directories(dir / "ro");
  const int code = test::RunWithSmallFilesystem(dir / "ro", 64 * 1024, /*read_only=*/true, [&] {
    const int detect = RunTool("detect" + target + " --images " + (dir / "images").string() + " --out " +
                                   (dir / "ro" / "det").string(),
                               err);
    if (detect != kExitInputError || ReadFileToString(err).find("Read-only file system") == std::string::npos) return 1;
    const int calibrate =
        RunTool(target + " --detections " + f.detections.string() + " --out " + (dir / "ro" / "rig.yaml").string(), err);
    if (calibrate != kExitInputError || ReadFileToString(err).find("Read-only file system") == std::string::npos) return 2;
    return 0;
  });
  if (code == test::kNoMount) GTEST_SKIP() << "this machine does not let the test mount a small file system";
  EXPECT_EQ(code, 0) << "1: detect, 2: calibrate";
}

// Issue 16: a .jpg that is not a JPEG aborted the tag library's decoder (exit 134); now the file is named,
// exit 2.
TEST(CalibrationIo, AJpgThatIsNotAJpegIsNamedNotACrash) {
  const fs::path dir = TempDir("not_jpeg");
  const Files f = WriteScene(dir, 1);
  const fs::path err = dir / "stderr.txt";
  fs::create_directories(dir / "images" / "cam1");
  WriteFileAtomically(dir / "images" / "cam1" / "000000.jpg", "this is not a JPEG, just text\n");
  const int code = RunTool("detect --target " + f.target.string() + " --images " + (dir / "images").string() +
                               " --out " + (dir / "det").string(),
                           err);
  if (code == -2) GTEST_SKIP() << "legtrack-calibrate not built";
  EXPECT_EQ(code, kExitInputError) << ReadFileToString(err);
  EXPECT_NE(ReadFileToString(err).find((dir / "images" / "cam1" / "000000.jpg").string() +
                                       ": not a readable JPEG file: it does not start with the JPEG start-of-image "
                                       "marker FF D8"),
            std::string::npos)
      << ReadFileToString(err);
  // The one-step calibration alike.
  EXPECT_EQ(RunTool("--target " + f.target.string() + " --images " + (dir / "images").string() + " --out " +
                        (dir / "cal" / "rig.yaml").string(),
                    err),
            kExitInputError)
      << ReadFileToString(err);
  EXPECT_NE(ReadFileToString(err).find("000000.jpg: not a readable JPEG file"), std::string::npos);
  EXPECT_FALSE(fs::exists(dir / "cal" / "rig.yaml"));
}

// Issue 16: one camera folder given twice (a symbolic link, or a copy) is refused, naming both.
TEST(CalibrationIo, TheSameCameraFolderTwiceIsRefusedNamingBoth) {
  const fs::path dir = TempDir("same_camera");
  const Files f = WriteScene(dir, 1);
  const fs::path err = dir / "stderr.txt";
  fs::create_directories(dir / "link" / "cam1");
  for (const char* frame : {"000000.png", "000001.png"}) {
    WritePng(dir / "link" / "cam1" / frame, MakeBgrImage(16, 12, Bgr8::Gray(frame[5] == '0' ? 100 : 200)));
  }
  fs::create_directory_symlink(dir / "link" / "cam1", dir / "link" / "cam2");
  const std::string target = "detect --target " + f.target.string() + " --out " + (dir / "det").string();
  const int code = RunTool(target + " --images " + (dir / "link").string(), err);
  if (code == -2) GTEST_SKIP() << "legtrack-calibrate not built";
  EXPECT_EQ(code, kExitInputError);
  const std::string link = ReadFileToString(err);
  EXPECT_NE(link.find((dir / "link" / "cam2").string() + ": is the same folder as " + (dir / "link" / "cam1").string()),
            std::string::npos)
      << link;
  fs::create_directories(dir / "copy");
  fs::copy(dir / "link" / "cam1", dir / "copy" / "left");
  fs::copy(dir / "link" / "cam1", dir / "copy" / "right");
  EXPECT_EQ(RunTool(target + " --images " + (dir / "copy").string(), err), kExitInputError);
  const std::string copy = ReadFileToString(err);
  EXPECT_NE(copy.find((dir / "copy" / "right").string() + ": holds the same 2 images as " +
                      (dir / "copy" / "left").string() + ", byte for byte"),
            std::string::npos)
      << copy;
  EXPECT_FALSE(fs::exists(dir / "det" / "detections.yaml"));
}

// Issue 16: make-target with a slip in --dpi (3000 for 300) ran for minutes into gigabytes, 1e6 ended in
// bad_alloc; now the cost is stated up front and nothing is written.
TEST(CalibrationIo, AnOversizedPrintIsRefusedUpFrontWithItsCost) {
  const fs::path dir = TempDir("dpi");
  const fs::path err = dir / "stderr.txt";
  for (const char* dpi : {"3000", "1e6", "1e30"}) {
    const int code = RunTool("make-target cube --dpi " + std::string(dpi) + " --out " + (dir / "cube.yaml").string(), err);
    if (code == -2) GTEST_SKIP() << "legtrack-calibrate not built";
    const std::string message = ReadFileToString(err);
    EXPECT_EQ(code, kExitInputError) << dpi << ": " << message;
    EXPECT_NE(message.find("error: dpi: "), std::string::npos) << message;
    EXPECT_NE(message.find("Is --dpi a slip"), std::string::npos) << message;
  }
  const int code = RunTool("make-target cube --dpi 3000 --out " + (dir / "cube.yaml").string(), err);
  EXPECT_NE(ReadFileToString(err).find("printing at 3000 dpi would draw 6 face images of 59056 x 59056 pixels (the "
                                       "first), 20.93 gigapixels in all"),
            std::string::npos)
      << code << ReadFileToString(err);
  // A chessboard of 1e10 corners (an extra digit or two) listed its points for minutes.
  EXPECT_EQ(RunTool("make-target chessboard --inner-corners-x 100000 --inner-corners-y 100000 --out " +
                        (dir / "chess.yaml").string(),
                    err),
            kExitInputError);
  EXPECT_NE(ReadFileToString(err).find("100001 x 100001 squares (10000000000 corners) is more than any board"),
            std::string::npos)
      << ReadFileToString(err);
  EXPECT_EQ(Names(dir), std::vector<std::string>{"stderr.txt"});
}

// The terminal line is read by people: costs and RMS to 4 significant digits, not 17.
TEST(CalibrationIo, BriefReportShowsCostsAndRmsToFourSignificantDigits) {
  CalibrationSummary s;
  s.iterations = 19;
  s.initial_cost = 1948.7575504795404;
  s.final_cost = 9.49761227564709;
  s.initial_rms_px = 1.464966498947032;
  s.rms_px = 0.07485526753060147;
  const std::string report = s.BriefReport();
  EXPECT_NE(report.find("19 iterations, cost 1949 -> 9.498, RMS 1.465 -> 0.07486 px over "), std::string::npos)
      << report;
}

// A new user reads --help first: every option of every command says what it does.
TEST(CalibrationIo, EveryOptionOfEveryCommandIsDescribedInItsHelp) {
  const fs::path dir = TempDir("help");
  for (const char* command : {"", "make-target cube", "make-target board", "make-target aprilgrid",
                              "make-target chessboard", "make-target charuco", "detect", "compare"}) {
    const std::string help = ::legtrack::test::ToolStdout("legtrack-calibrate", std::string(command) + " --help", dir);
    if (help.empty() && !fs::exists(dir / "legtrack-calibrate_stderr.txt")) GTEST_SKIP() << "legtrack-calibrate not built";
    ASSERT_NE(help.find("--out"), std::string::npos) << command << ":\n" << help;
    EXPECT_EQ(::legtrack::test::OptionsWithoutDescription(help), std::vector<std::string>{}) << command << ":\n" << help;
  }
}

// Command-line mistakes are bad input (exit code 2, as the README promises), and --quiet may follow a
// subcommand.
TEST(CalibrationIo, CommandLineMistakesExitWithTwoAndQuietMayFollowASubcommand) {
  const fs::path dir = TempDir("cli");
  const fs::path err = dir / "stderr.txt";
  const int code = ::legtrack::test::RunTool("legtrack-calibrate", "--targt cube.yaml", err);
  if (code == -2) GTEST_SKIP() << "legtrack-calibrate not built";
  EXPECT_EQ(code, kExitInputError) << ReadFileToString(err);
  EXPECT_EQ(::legtrack::test::RunTool("legtrack-calibrate", "make-target cube", err), kExitInputError);
  EXPECT_NE(ReadFileToString(err).find("--out is required"), std::string::npos) << ReadFileToString(err);
  // make-target without its kind names the kinds (CLI11 alone: "A subcommand is required").
  EXPECT_EQ(::legtrack::test::RunTool("legtrack-calibrate", "make-target", err), kExitInputError);
  EXPECT_NE(ReadFileToString(err).find("make-target needs the kind of target: cube, board, aprilgrid, chessboard or "
                                       "charuco"),
            std::string::npos)
      << ReadFileToString(err);
  EXPECT_EQ(::legtrack::test::RunTool("legtrack-calibrate", "make-target cube --quiet --out " +
                                                              (dir / "cube.yaml").string(),
                                      err),
            0)
      << ReadFileToString(err);
  EXPECT_TRUE(fs::exists(dir / "cube.yaml"));
  EXPECT_EQ(ReadFileToString(err), "");
  // Without --quiet: each face's printed size to 0.1 mm (the default cube: 0.5 m edges at 300 dpi).
  EXPECT_EQ(::legtrack::test::RunTool("legtrack-calibrate", "make-target cube --out " + (dir / "c2" / "cube.yaml").string(),
                                      err),
            0);
  EXPECT_NE(ReadFileToString(err).find("cube_px.png, print at 300 dpi = 500 x 500 mm"), std::string::npos)
      << ReadFileToString(err);
  // Images straight in the --images folder (one camera, no camera sub-folder): the error says where to move them.
  ASSERT_EQ(::legtrack::test::RunTool("legtrack-calibrate", "make-target chessboard --quiet --out " +
                                                              (dir / "flat" / "chess.yaml").string(),
                                      err),
            0);
  EXPECT_EQ(::legtrack::test::RunTool("legtrack-calibrate", "detect --target " + (dir / "flat" / "chess.yaml").string() +
                                                              " --images " + (dir / "flat").string() + " --out " +
                                                              (dir / "det").string(),
                                      err),
            kExitInputError);
  const std::string flat = ReadFileToString(err);
  EXPECT_NE(flat.find((dir / "flat").string() + ": no camera folders with images; its images (e.g. chess_front.png) lie in "
                                                "the folder itself. Move each camera's images into a sub-folder"),
            std::string::npos)
      << flat;
  EXPECT_FALSE(fs::exists(dir / "det"));
}

}  // namespace
}  // namespace legtrack
