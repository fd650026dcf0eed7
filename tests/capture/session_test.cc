#include "capture/session.h"

#include <cmath>
#include <filesystem>
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/atomic_file.h"
#include "core/error.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

using ::legtrack::test::TempDir;
using ::legtrack::test::ErrorOf;

using ::testing::ElementsAre;
using ::testing::HasSubstr;
namespace fs = std::filesystem;

// Empty files named like frames: the index only lists names.
void MakeFrames(const fs::path& folder, const FramePattern& pattern, int first, int last,
                const std::vector<int>& skip = {}) {
  fs::create_directories(folder);
  for (int frame = first; frame <= last; ++frame) {
    if (std::find(skip.begin(), skip.end(), frame) != skip.end()) continue;
    std::ofstream(folder / pattern.Format(frame)).put('x');
  }
}

std::string JoinedWarnings(const SessionSummary& summary) {
  std::string all;
  for (const std::string& w : summary.warnings) all += w + "\n";
  return all;
}

SessionConfig ThreeCameras() {
  SessionConfig config;
  config.frame_rate = 60.0;
  config.frame_pattern = "{frame:06d}.png";
  config.cameras = {{"cam1", 0.0, {}, "", ""}, {"cam2", 0.0, {}, "", ""}, {"cam3", 0.0, {}, "", ""}};
  return config;
}

TEST(FramePattern, FormatsAndMatchesOnlyCanonicalNames) {
  const FramePattern padded = FramePattern::Parse("{frame:06d}.png");
  EXPECT_EQ(padded.width(), 6);
  EXPECT_EQ(padded.Format(7), "000007.png");
  EXPECT_EQ(padded.Format(1234567), "1234567.png");
  EXPECT_EQ(padded.Match("000007.png"), 7);
  EXPECT_EQ(padded.Match("1234567.png"), 1234567);
  EXPECT_EQ(padded.Match("0007.png"), -1);
  EXPECT_EQ(padded.Match("0000007.png"), -1);
  EXPECT_EQ(padded.Match("000007.jpg"), -1);
  EXPECT_EQ(padded.Match("00000a.png"), -1);
  EXPECT_EQ(padded.Match(".png"), -1);
  EXPECT_EQ(padded.Match("99999999999.png"), -1);  // beyond int

  const FramePattern plain = FramePattern::Parse("img_{frame}.jpg");
  EXPECT_EQ(plain.Format(0), "img_0.jpg");
  EXPECT_EQ(plain.Match("img_42.jpg"), 42);
  EXPECT_EQ(plain.Match("img_042.jpg"), -1);
  EXPECT_EQ(plain.Match("img_0.jpg"), 0);
}

TEST(FramePattern, BadPatternsAreInputErrorsWithTheSyntax) {
  EXPECT_THAT(ErrorOf([] { FramePattern::Parse("frame.png", "s.yaml:2:16"); }),
              HasSubstr("s.yaml:2:16: frame pattern 'frame.png' has no {frame} placeholder. Write the frame number as"));
  EXPECT_THAT(ErrorOf([] { FramePattern::Parse("{frame:6d}.png"); }), HasSubstr("unknown placeholder '{frame:6d}'"));
  EXPECT_THAT(ErrorOf([] { FramePattern::Parse("{index}.png"); }), HasSubstr("unknown placeholder"));
  EXPECT_THAT(ErrorOf([] { FramePattern::Parse("{frame}_{frame}.png"); }), HasSubstr("more than one placeholder"));
  EXPECT_THAT(ErrorOf([] { FramePattern::Parse("cam/{frame}.png"); }), HasSubstr("path separator"));
  EXPECT_THAT(ErrorOf([] { FramePattern::Parse("{frame.png"); }), HasSubstr("unclosed"));
}

TEST(SessionConfig, YamlRoundTripIsExact) {
  SessionConfig config = ThreeCameras();
  config.frame_rate = 59.94;
  config.start_time = 12.345678901234567;
  config.first_frame = 1;
  config.num_frames = 600;
  config.cameras[1].time_offset = 1.0 / 300.0;
  config.cameras[1].dropped_frames = {17, 18, 400};
  config.cameras[2].video = "cam3.mkv";
  const fs::path dir = TempDir("roundtrip");
  WriteSessionConfig(dir / "session.yaml", config);
  const SessionConfig back = ReadSessionConfig(dir / "session.yaml");
  EXPECT_EQ(back, config);
  EXPECT_THAT(back.cameras[1].where, HasSubstr("session.yaml:"));
  EXPECT_EQ(SessionConfigToYaml(back), ReadFileToString(dir / "session.yaml"));
}

TEST(SessionConfig, MinimalFileTakesDocumentedDefaults) {
  const SessionConfig config = ParseSessionConfig(
      "frame_rate: 60\nframe_pattern: \"{frame}.png\"\ncameras:\n  - name: a\n  - name: b\n    dropped_frames: [9, 3]\n",
      "session.yaml");
  EXPECT_EQ(config.start_time, 0.0);
  EXPECT_EQ(config.first_frame, 0);
  EXPECT_EQ(config.num_frames, -1);
  ASSERT_EQ(config.cameras.size(), 2u);
  EXPECT_EQ(config.cameras[0].time_offset, 0.0);
  EXPECT_THAT(config.cameras[1].dropped_frames, ElementsAre(3, 9));  // sorted
  EXPECT_DOUBLE_EQ(config.FrameTime(config.cameras[0], 30), 0.5);
}

TEST(SessionConfig, BadFilesNamePositionAndKey) {
  const std::string head = "frame_rate: 60\nframe_pattern: \"{frame}.png\"\n";
  EXPECT_THAT(ErrorOf([&] { ParseSessionConfig("frame_rate: 0\nframe_pattern: \"{frame}.png\"\ncameras: [{name: a}]\n", "s.yaml"); }),
              HasSubstr("s.yaml:1:1 (key 'frame_rate'): frame_rate must be a finite number > 0, got 0"));
  EXPECT_THAT(ErrorOf([&] { ParseSessionConfig("frame_rate: 60\nframe_pattern: \"x.png\"\ncameras: [{name: a}]\n", "s.yaml"); }),
              HasSubstr("s.yaml:2:1 (key 'frame_pattern'): frame pattern 'x.png' has no {frame} placeholder"));
  EXPECT_THAT(ErrorOf([&] { ParseSessionConfig(head + "cameras:\n  - name: a\n  - name: a\n", "s.yaml"); }),
              HasSubstr("s.yaml:5:5 (key 'cameras[1].name'): camera 'a' is listed twice (first at s.yaml:4:5"));
  EXPECT_THAT(ErrorOf([&] { ParseSessionConfig(head + "cameras:\n  - {name: a, dropped_frames: [4, 4]}\n", "s.yaml"); }),
              HasSubstr("(key 'cameras[0].dropped_frames'): dropped frame 4 is listed twice"));
  EXPECT_THAT(ErrorOf([&] { ParseSessionConfig(head + "first_frame: 5\ncameras:\n  - {name: a, dropped_frames: [2]}\n", "s.yaml"); }),
              HasSubstr("dropped frame 2 is below first_frame 5"));
  EXPECT_THAT(ErrorOf([&] { ParseSessionConfig(head + "cameras:\n  - {name: a, offset: 0.1}\n", "s.yaml"); }),
              HasSubstr("unknown key 'cameras[0].offset'"));
  EXPECT_THAT(ErrorOf([&] { ParseSessionConfig(head + "num_frames: 0\ncameras: [{name: a}]\n", "s.yaml"); }),
              HasSubstr("num_frames must be > 0"));
  EXPECT_THAT(ErrorOf([&] { ParseSessionConfig(head + "cameras:\n  - {name: a/b}\n", "s.yaml"); }),
              HasSubstr("path separator"));
  EXPECT_THAT(ErrorOf([&] { ParseSessionConfig(head + "cameras: []\n", "s.yaml"); }), HasSubstr("camera list is empty"));
}

TEST(ImageSession, CompleteSessionMatchesEveryTickWithoutWarnings) {
  const fs::path dir = TempDir("complete");
  SessionConfig config = ThreeCameras();
  const FramePattern pattern = FramePattern::Parse(config.frame_pattern);
  for (const SessionCamera& camera : config.cameras) MakeFrames(dir / camera.name, pattern, 0, 9);
  WriteSessionConfig(dir / "session.yaml", config);
  const ImageSession session = ImageSession::Open(dir);
  const SessionSummary& summary = session.summary();
  EXPECT_TRUE(summary.IsComplete()) << summary.FullReport();
  EXPECT_TRUE(summary.IsUsable());
  EXPECT_FALSE(summary.frame_counts_differ);
  EXPECT_EQ(summary.first_frame, 0);
  EXPECT_EQ(summary.last_frame, 9);
  EXPECT_EQ(summary.num_ticks, 10);
  EXPECT_EQ(summary.ticks_all_cameras, 10);
  ASSERT_EQ(session.matches().size(), 10u);
  EXPECT_EQ(session.matches()[4].frames, (std::vector<int>{4, 4, 4}));
  EXPECT_DOUBLE_EQ(session.matches()[4].time, 4.0 / 60.0);
  EXPECT_EQ(session.FramePath("cam2", 3), dir / "cam2" / "000003.png");
  EXPECT_THAT(summary.BriefReport(), HasSubstr("frames 0-9 (10), 3 cameras, 10 of 10 ticks with every camera"));
}

TEST(ImageSession, MissingAndDroppedFramesAreReportedNotTruncated) {
  const fs::path dir = TempDir("gaps");
  SessionConfig config = ThreeCameras();
  config.cameras[2].dropped_frames = {3};
  const FramePattern pattern = FramePattern::Parse(config.frame_pattern);
  MakeFrames(dir / "cam1", pattern, 0, 9);
  MakeFrames(dir / "cam2", pattern, 0, 7, {5, 6});  // ends early and has an unexplained gap
  MakeFrames(dir / "cam3", pattern, 0, 9, {3});     // the dropped frame, declared
  const ImageSession session = ImageSession::Index(dir, config);
  const SessionSummary& summary = session.summary();

  const CameraFrames& cam2 = session.camera("cam2");
  EXPECT_THAT(cam2.missing, ElementsAre(5, 6, 8, 9));
  EXPECT_TRUE(cam2.dropped.empty());
  const CameraFrames& cam3 = session.camera("cam3");
  EXPECT_THAT(cam3.dropped, ElementsAre(3));
  EXPECT_TRUE(cam3.missing.empty());

  // Nothing is truncated to the shortest camera: all ten ticks exist, cam2 is absent where it has
  // no frame.
  EXPECT_EQ(summary.num_ticks, 10);
  EXPECT_EQ(summary.ticks_all_cameras, 5);  // 0, 1, 2, 4, 7
  EXPECT_EQ(session.matches()[9].frames, (std::vector<int>{9, -1, 9}));
  EXPECT_TRUE(std::isnan(session.matches()[9].times[1]));
  EXPECT_EQ(session.matches()[3].NumCameras(), 2);

  EXPECT_TRUE(summary.frame_counts_differ);
  ASSERT_EQ(summary.cameras.size(), 3u);
  EXPECT_EQ(summary.cameras[1].present, 6);
  EXPECT_EQ(summary.cameras[1].missing, 4);
  EXPECT_EQ(summary.cameras[2].dropped, 1);
  EXPECT_EQ(summary.cameras[2].matched, 9);
  const std::string warnings = JoinedWarnings(summary);
  EXPECT_THAT(warnings, HasSubstr("camera 'cam2': 4 frames missing from"));
  EXPECT_THAT(warnings, HasSubstr("(5-6, 8-9): restore the files, or list them under dropped_frames"));
  EXPECT_THAT(warnings, HasSubstr("frame counts differ between cameras (cam1 10, cam2 6, cam3 9 of 10 frames)"));
  EXPECT_THAT(warnings, ::testing::Not(HasSubstr("camera 'cam3'")));  // its gap was declared
  EXPECT_THAT(summary.FullReport(), HasSubstr("cam3 (images): 9 of 10 frames present, 1 dropped, 0 missing"));
}

TEST(ImageSession, FramesAreMatchedByTimeNotPosition) {
  const fs::path dir = TempDir("offsets");
  SessionConfig config = ThreeCameras();
  config.cameras[1].time_offset = 2.0 / 60.0;    // started two frames late
  config.cameras[2].time_offset = -0.3 / 60.0;   // 0.3 frame intervals early
  const FramePattern pattern = FramePattern::Parse(config.frame_pattern);
  for (const SessionCamera& camera : config.cameras) MakeFrames(dir / camera.name, pattern, 0, 9);

  const ImageSession session = ImageSession::Index(dir, config);
  EXPECT_EQ(session.camera("cam2").tick_shift, 2);
  EXPECT_NEAR(session.camera("cam3").residual_frames, -0.3, 1e-12);
  // Ticks 0..11: cam2's frame 0 is at tick 2.
  EXPECT_EQ(session.summary().num_ticks, 12);
  EXPECT_EQ(session.summary().ticks_all_cameras, 8);
  const MatchedFrame& tick5 = session.matches()[5];
  EXPECT_EQ(tick5.tick, 5);
  EXPECT_EQ(tick5.frames, (std::vector<int>{5, 3, 5}));
  EXPECT_NEAR(tick5.times[1], tick5.time, 1e-12);
  EXPECT_NEAR(tick5.times[2], tick5.time - 0.3 / 60.0, 1e-12);
  EXPECT_EQ(session.matches()[11].frames, (std::vector<int>{-1, 9, -1}));

  // A stricter tolerance leaves out the camera whose frames fall between the ticks, and says so.
  SessionIndexOptions strict;
  strict.match_tolerance = 0.25;
  const ImageSession strict_session = ImageSession::Index(dir, config, strict);
  EXPECT_FALSE(strict_session.camera("cam3").synchronised);
  EXPECT_EQ(strict_session.summary().cameras[2].matched, 0);
  EXPECT_THAT(JoinedWarnings(strict_session.summary()),
              HasSubstr("camera 'cam3': its time_offset -0.005 s puts its frames 0.300 frame intervals from the "
                        "session clock, more than match_tolerance 0.25: it is left out of every tick"));
  SessionIndexOptions bad;
  bad.match_tolerance = 0.7;
  EXPECT_THAT(ErrorOf([&] { ImageSession::Index(dir, config, bad); }), HasSubstr("SessionIndexOptions.match_tolerance = 0.7: must be in (0, 0.5]"));
}

TEST(ImageSession, PatternMismatchAndExtraFilesGetActionableWarnings) {
  const fs::path dir = TempDir("pattern");
  SessionConfig config = ThreeCameras();
  config.num_frames = 5;
  config.cameras[1].dropped_frames = {2};
  const FramePattern pattern = FramePattern::Parse(config.frame_pattern);
  const FramePattern other = FramePattern::Parse("img_{frame:04d}.png");
  MakeFrames(dir / "cam1", pattern, 0, 6);  // two frames beyond num_frames
  MakeFrames(dir / "cam2", pattern, 0, 4);  // frame 2 listed as dropped, but present
  MakeFrames(dir / "cam3", other, 0, 4);    // named differently
  const ImageSession session = ImageSession::Index(dir, config);
  const std::string warnings = JoinedWarnings(session.summary());
  EXPECT_THAT(session.camera("cam1").outside_range, ElementsAre(5, 6));
  EXPECT_THAT(warnings, HasSubstr("camera 'cam1': 2 frames outside the session's range 0-4 are not used (5-6): raise "
                                  "num_frames to 7 to use them"));
  EXPECT_THAT(session.camera("cam2").dropped_but_present, ElementsAre(2));
  EXPECT_TRUE(session.camera("cam2").HasFrame(2));
  EXPECT_THAT(warnings, HasSubstr("camera 'cam2': frames 2 are listed as dropped in session.yaml, yet their files exist"));
  EXPECT_EQ(session.camera("cam3").ignored_files, 5);
  EXPECT_THAT(warnings, HasSubstr("camera 'cam3': none of the 5 files in"));
  EXPECT_THAT(warnings, HasSubstr("is named like '{frame:06d}.png' (e.g. 'img_0000.png'): fix frame_pattern"));
  EXPECT_EQ(session.summary().ticks_all_cameras, 0);
  EXPECT_FALSE(session.summary().IsUsable());
}

TEST(ImageSession, CameraWithoutFramesOrVideoIsAnError) {
  const fs::path dir = TempDir("nothing");
  SessionConfig config = ThreeCameras();
  const FramePattern pattern = FramePattern::Parse(config.frame_pattern);
  MakeFrames(dir / "cam1", pattern, 0, 2);
  MakeFrames(dir / "cam2", pattern, 0, 2);
  WriteSessionConfig(dir / "session.yaml", config);
  const std::string message = ErrorOf([&] { ImageSession::Open(dir); });
  EXPECT_THAT(message, HasSubstr("session.yaml:"));
  EXPECT_THAT(message, HasSubstr("camera 'cam3' has neither an image folder"));
  EXPECT_THAT(ErrorOf([&] { ImageSession::Open(dir / "absent"); }), HasSubstr("no session.yaml in the session folder"));
}

TEST(ImageSession, VideoCamerasNeedTheIoLibraryAndAreNumberedInDecodeOrder) {
  const fs::path dir = TempDir("video");
  SessionConfig config = ThreeCameras();
  config.first_frame = 1;
  const FramePattern pattern = FramePattern::Parse(config.frame_pattern);
  MakeFrames(dir / "cam1", pattern, 1, 6);
  MakeFrames(dir / "cam2", pattern, 1, 6);
  std::ofstream(dir / "cam3.mkv").put('x');  // found by name, no 'video:' key
  EXPECT_THAT(ErrorOf([&] { ImageSession::Index(dir, config); }),
              HasSubstr("camera 'cam3' is recorded as video"));
  SessionIndexOptions options;
  options.count_video_frames = [](const fs::path&) { return 4; };
  const ImageSession session = ImageSession::Index(dir, config, options);
  const CameraFrames& cam3 = session.camera("cam3");
  EXPECT_EQ(cam3.source, FrameSourceKind::kVideo);
  EXPECT_EQ(cam3.location, dir / "cam3.mkv");
  EXPECT_THAT(cam3.present, ElementsAre(1, 2, 3, 4));
  EXPECT_THAT(cam3.missing, ElementsAre(5, 6));
  EXPECT_THAT(JoinedWarnings(session.summary()), HasSubstr("camera 'cam3': 2 frames missing"));
}

TEST(ImageSession, SessionCamerasAreCheckedAgainstTheRig) {
  const std::string text =
      "frame_rate: 60\nframe_pattern: \"{frame}.png\"\ncameras:\n  - name: cam1\n  - name: side\n";
  const SessionConfig config = ParseSessionConfig(text, "session.yaml");
  Rig rig;
  for (const char* name : {"cam1", "cam2"}) {
    Camera camera;
    camera.name = name;
    camera.width = 640;
    camera.height = 480;
    rig.cameras.push_back(camera);
  }
  EXPECT_THAT(ErrorOf([&] { CheckSessionCameras(config, rig); }),
              HasSubstr("session.yaml:5:5 (key 'cameras[1].name'): camera 'side' of the session is not in rig.yaml "
                        "(cameras there: cam1, cam2)"));
  rig.cameras[1].name = "side";
  rig.cameras.push_back(rig.cameras[0]);
  rig.cameras.back().name = "top";
  const std::vector<std::string> warnings = CheckSessionCameras(config, rig);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_THAT(warnings[0], HasSubstr("camera 'top' of rig.yaml is not in the session"));
}

TEST(FormatFrameRanges, CompressesRunsAndCapsTheList) {
  EXPECT_EQ(FormatFrameRanges({}), "");
  EXPECT_EQ(FormatFrameRanges({3, 4, 5, 9, 12, 13}), "3-5, 9, 12-13");
  EXPECT_EQ(FormatFrameRanges({1, 3, 5, 7, 8}, 2), "1, 3, ... (3 more frames in 2 ranges)");
}

TEST(Session, FrameSourceKindNamesRoundTrip) {
  test::ExpectEnumNamesRoundTrip({FrameSourceKind::kImages, FrameSourceKind::kVideo}, FrameSourceKindToString,
                                 StringToFrameSourceKind);
}

}  // namespace
}  // namespace legtrack
