// Whole synthetic sessions: determinism, the ground truth against independent computations from the
// written files (rig.yaml, truth/subject.yaml, truth/angles.csv and core's camera), the disturbance
// fractions on the written images, and bad input.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <string>
#include <unistd.h>

#include <yaml-cpp/yaml.h>

#include "calib/detector.h"
#include "calib/image.h"
#include "calib/target.h"
#include "capture/session.h"
#include "capture/trc.h"
#include "core/atomic_file.h"
#include "core/cli.h"
#include "core/error.h"
#include "core/hash.h"
#include "core/image_file.h"
#include "core/output_transaction.h"
#include "core/rig_io.h"
#include "model/kinematics.h"
#include "model/model_generator.h"
#include "model/model_io.h"
#include "model/motion_io.h"
#include "sim/body.h"
#include "sim/scan.h"
#include "sim/scenario.h"
#include "sim/session_simulator.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

using ::legtrack::test::ErrorOf;
using ::legtrack::test::OutputPath;

namespace fs = std::filesystem;

// A fast session: the small preset with 2 cameras.
ScenarioOptions TinyScenario(int frames = 4) {
  ScenarioOptions s = ScenarioForPreset(ScenarioPreset::kSmall);
  s.num_frames = frames;
  s.ring.num_cameras = 2;
  s.num_threads = 1;
  s.outputs.calibration = false;
  return s;
}

SimulateRunOptions Quiet() {
  SimulateRunOptions run;
  run.progress.mode = ProgressOptions::Mode::kNever;
  return run;
}

std::map<std::string, std::string> FileHashes(const fs::path& dir) {
  std::map<std::string, std::string> hashes;
  for (const auto& entry : fs::recursive_directory_iterator(dir)) {
    if (entry.is_regular_file()) hashes[fs::relative(entry.path(), dir).string()] = Sha256OfFile(entry.path());
  }
  return hashes;
}

std::string WithoutLine(const std::string& text, const std::string& prefix) {
  std::string out, line;
  std::istringstream in(text);
  while (std::getline(in, line)) {
    if (line.rfind(prefix, 0) != 0) out += line + "\n";
  }
  return out;
}

// Posed vertices of the truth model at a truth frame, from the written files only.
std::vector<Eigen::Vector3d> PosedTruth(const LegModel& model, const Motion& truth, int frame) {
  LegState state(model);
  UpdateKinematics(model, truth.poses[frame], &state);
  PoseVertices(model, &state);
  return state.vertices_in_world();
}

TEST(Simulate, SameSeedGivesByteIdenticalSessionsWhateverTheThreadCount) {
  ScenarioOptions s = TinyScenario(3);
  s.outputs.calibration = true;
  s.disturbances = ScenarioOptions::DefaultDisturbances(DisturbancePreset::kBoxes50);
  const fs::path a = OutputPath("seed_a"), b = OutputPath("seed_b"), c = OutputPath("seed_c");
  SimulateSession(s, a, Quiet());
  s.num_threads = 2;
  SimulateSession(s, b, Quiet());
  const auto ha = FileHashes(a), hb = FileHashes(b);
  ASSERT_EQ(ha.size(), hb.size());
  EXPECT_GT(ha.size(), 30u);
  for (const auto& [file, hash] : ha) {
    if (file == "scenario.yaml") continue;  // records num_threads
    EXPECT_EQ(hash, hb.at(file)) << file;
  }
  EXPECT_EQ(WithoutLine(ReadFileToString(a / "scenario.yaml"), "num_threads"),
            WithoutLine(ReadFileToString(b / "scenario.yaml"), "num_threads"));
  // Another seed: other images.
  s.random_seed = 2;
  SimulateSession(s, c, Quiet());
  EXPECT_NE(Sha256OfFile(a / "cam1" / "000001.png"), Sha256OfFile(c / "cam1" / "000001.png"));
}

TEST(Simulate, MasksAgreeWithTheRenderedImages) {
  ScenarioOptions s = TinyScenario(2);
  s.disturbances.sensor_noise.sigma = 0;
  const fs::path dir = OutputPath("masks");
  SimulateSession(s, dir, Quiet());
  // The lab alone, from the same scenario (deterministic): where the written image differs from it,
  // the subject must be (up to the anti-aliased edge); where the mask is solid, the suit must be.
  const SessionScene scene(s);
  auto ws = scene.NewWorkspace();
  for (int c = 0; c < 2; ++c) {
    const std::string cam = scene.rig().cameras[c].name;
    for (int f = 0; f < 2; ++f) {
      RenderedView view;
      ImageU8 disturbed;
      DisturbanceReport report;
      scene.RenderView(c, f, ws.get(), &view, &disturbed, &report);
      char stem[16];
      std::snprintf(stem, sizeof stem, "%06d", f);
      const ImageU8 image = ReadStoredImageU8(dir / cam / (std::string(stem) + ".png"), 3);
      const ImageU8 legs = ReadStoredImageU8(dir / "truth" / cam / (std::string(stem) + "_leg_mask.png"), 1);
      const ImageU8 body = ReadStoredImageU8(dir / "truth" / cam / (std::string(stem) + "_body_mask.png"), 1);
      int changed = 0, changed_outside = 0, solid_leg = 0, solid_leg_dark = 0;
      for (int y = 1; y + 1 < image.height; ++y) {
        for (int x = 1; x + 1 < image.width; ++x) {
          bool any_body = false, all_legs = true;
          for (int dy = -1; dy <= 1; ++dy) {
            for (int dx = -1; dx <= 1; ++dx) {
              any_body |= body.At(x + dx, y + dy) != 0;
              all_legs &= legs.At(x + dx, y + dy) != 0;
            }
          }
          const Bgr8 p = image.Bgr(x, y), q = view.background.Bgr(x, y);
          const int diff = std::max({std::abs(p.r - q.r), std::abs(p.g - q.g), std::abs(p.b - q.b)});
          if (diff > 2) {
            ++changed;
            if (!any_body) ++changed_outside;
          }
          if (all_legs) {
            ++solid_leg;
            if (std::max({p.r, p.g, p.b}) < 70) ++solid_leg_dark;
          }
        }
      }
      EXPECT_GT(changed, 200) << cam << " frame " << f;
      EXPECT_EQ(changed_outside, 0) << cam << " frame " << f;
      EXPECT_GT(solid_leg, 100);
      EXPECT_EQ(solid_leg_dark, solid_leg) << "the suit is dark inside the leg mask";
    }
  }
}

TEST(Simulate, IdBuffersNameTheTruthModelsSegmentsAndTriangles) {
  const ScenarioOptions s = TinyScenario(2);
  const fs::path dir = OutputPath("ids");
  SimulateSession(s, dir, Quiet());
  const Rig rig = ReadRig(dir / "rig.yaml");
  const LegModel model = ReadLegModel(dir / "truth" / "subject.yaml");
  const Motion truth = ReadMotionCsv(dir / "truth" / "angles.csv");
  const int thigh_r = model.SegmentIndex("thigh_r");
  for (int f = 0; f < 2; ++f) {
    const std::vector<Eigen::Vector3d> vertices = PosedTruth(model, truth, f);
    for (const Camera& cam : rig.cameras) {
      char stem[16];
      std::snprintf(stem, sizeof stem, "%06d", f);
      const ImageU16 segments = ReadStoredImageU16(dir / "truth" / cam.name / (std::string(stem) + "_segment_id.png"));
      const ImageU16 triangles = ReadStoredImageU16(dir / "truth" / cam.name / (std::string(stem) + "_triangle_id.png"));
      const ImageU8 legs = ReadStoredImageU8(dir / "truth" / cam.name / (std::string(stem) + "_leg_mask.png"), 1);
      int leg_pixels = 0, consistent = 0, reprojects = 0, thigh_pixels = 0;
      for (int y = 0; y < segments.height; ++y) {
        for (int x = 0; x < segments.width; ++x) {
          const int segment = segments.At(x, y) - 1, triangle = triangles.At(x, y) - 1;
          EXPECT_EQ(segment < 0, triangle < 0);
          const bool leg = segment >= 0 && segment < model.num_segments();
          EXPECT_EQ(leg, legs.At(x, y) != 0);
          if (!leg) continue;
          ++leg_pixels;
          if (segment == thigh_r) ++thigh_pixels;
          ASSERT_LT(triangle, model.num_triangles());
          const auto& t = model.triangles()[triangle];
          if (model.vertex_segment()[t[0]] == segment) ++consistent;
          // The pixel centre lies in the projection of that triangle (through the distorted camera).
          Eigen::Vector2d p[3];
          for (int k = 0; k < 3; ++k) cam.Project(vertices[t[k]], &p[k]);
          const Eigen::Vector2d q(x, y);
          auto edge = [](const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
            return (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
          };
          const double area = edge(p[0], p[1], p[2]);
          double inside = 1e9;
          for (int k = 0; k < 3; ++k) {
            const Eigen::Vector2d& a = p[k];
            const Eigen::Vector2d& b = p[(k + 1) % 3];
            // Signed distance of q from the edge, positive inside.
            inside = std::min(inside, edge(a, b, q) / area * std::abs(area) / (b - a).norm());
          }
          if (inside > -0.05) ++reprojects;
        }
      }
      EXPECT_GT(leg_pixels, 300) << cam.name;
      EXPECT_EQ(consistent, leg_pixels) << cam.name;
      EXPECT_GE(reprojects, 0.995 * leg_pixels) << cam.name;
      if (cam.name == "cam1") {
        EXPECT_GT(thigh_pixels, 20);
      }
    }
  }
}

TEST(Simulate, TruthAnglesRereadEqualTheMotion) {
  const ScenarioOptions s = TinyScenario(5);
  const fs::path dir = OutputPath("angles");
  SimulateSession(s, dir, Quiet());
  const Motion expected = SessionScene(s).TruthMotion();
  const Motion read = ReadMotionCsv(dir / "truth" / "angles.csv");
  ASSERT_EQ(read.NumFrames(), expected.NumFrames());
  for (size_t f = 0; f < read.NumFrames(); ++f) {
    EXPECT_EQ(read.times[f], expected.times[f]);
    EXPECT_EQ(read.poses[f].angles, expected.poses[f].angles);
    EXPECT_EQ(read.poses[f].world_from_pelvis.translation, expected.poses[f].world_from_pelvis.translation);
    EXPECT_LT((read.poses[f].world_from_pelvis.rotation - expected.poses[f].world_from_pelvis.rotation).norm(), 1e-12);
  }
  // The motion moves: a walk, not a statue.
  EXPECT_GT((read.poses.back().angles - read.poses.front().angles).norm(), 0.05);
  const SessionConfig session = ReadSessionConfig(dir / "session.yaml");
  EXPECT_EQ(session.num_frames, 5);
  EXPECT_EQ(session.cameras.size(), 2u);
}

TEST(Simulate, MarkerTrialsRereadAndProjectOntoTheLegs) {
  ScenarioOptions s = TinyScenario(4);
  s.markers.frame_rate = 180;
  s.disturbances.sensor_noise.sigma = 0;
  const fs::path dir = OutputPath("markers");
  SimulateSession(s, dir, Quiet());
  const LegModel model = ReadLegModel(dir / "truth" / "subject.yaml");
  const MarkerRecording motion = ReadTrc(dir / "markers" / "motion.trc");
  const MarkerRecording still = ReadTrc(dir / "markers" / "static.trc");
  EXPECT_EQ(motion.NumMarkers(), model.num_markers());
  EXPECT_EQ(still.NumMarkers(), model.num_markers());
  EXPECT_EQ(motion.frame_rate(), 180);
  EXPECT_EQ(still.frame_rate(), 180);
  EXPECT_EQ(motion.NumFrames(), 10);  // 3 frame intervals at 60 Hz = 9 at 180 Hz, + 1
  EXPECT_EQ(still.NumFrames(), 90);   // 0.5 s
  EXPECT_EQ(motion.NumMissingSamples(), 0);
  // Marker sample 3f is session frame f (same clock); markers sit on the skin, so most project into
  // the leg mask (some hide behind the trunk or arms, or sit a few mm off the silhouette).
  const Rig rig = ReadRig(dir / "rig.yaml");
  int total = 0, inside = 0;
  for (int f = 0; f < 4; ++f) {
    for (const Camera& cam : rig.cameras) {
      char stem[16];
      std::snprintf(stem, sizeof stem, "%06d", f);
      const ImageU8 legs = ReadStoredImageU8(dir / "truth" / cam.name / (std::string(stem) + "_leg_mask.png"), 1);
      for (int m = 0; m < motion.NumMarkers(); ++m) {
        Eigen::Vector2d pixel;
        if (!cam.Project(motion.Position(3 * f, m), &pixel)) continue;
        ++total;
        const int x = static_cast<int>(std::lround(pixel.x())), y = static_cast<int>(std::lround(pixel.y()));
        bool hit = false;
        for (int dy = -1; dy <= 1; ++dy) {
          for (int dx = -1; dx <= 1; ++dx) hit |= legs.Contains(x + dx, y + dy) && legs.At(x + dx, y + dy) != 0;
        }
        inside += hit;
      }
    }
  }
  EXPECT_GE(inside, 0.85 * total) << inside << " of " << total;
  // Soft-tissue artefact: the static trial wobbles by a few mm, not by centimetres.
  for (int m = 0; m < still.NumMarkers(); ++m) {
    double spread = 0;
    for (int k = 0; k < still.NumFrames(); ++k) spread = std::max(spread, (still.Position(k, m) - still.Position(0, m)).norm());
    EXPECT_GT(spread, 0.0005) << still.marker_names()[m];
    EXPECT_LT(spread, 0.02) << still.marker_names()[m];
  }
}

TEST(Simulate, SubjectDiffersFromTheGenericTemplate) {
  const ScenarioOptions s = TinyScenario(1);
  const fs::path dir = OutputPath("subject");
  SimulateSession(s, dir, Quiet());
  const LegModel subject = ReadLegModel(dir / "truth" / "subject.yaml");
  const LegModel generic = GenerateLegModel(AnthropometricMeasures{});
  ASSERT_EQ(subject.shape_parameter_names(), generic.shape_parameter_names());
  const Eigen::VectorXd a = subject.reference_shape(), b = generic.reference_shape();
  // Every thigh and shank length and girth, and the pelvis girth, differ by at least 3%.
  for (int i = 0; i < a.size(); ++i) {
    const std::string& name = subject.shape_parameter_names()[i];
    if (name.rfind("thigh", 0) == 0 || name.rfind("shank", 0) == 0 || name == "pelvis.girth") {
      EXPECT_GT(std::abs(a[i] / b[i] - 1.0), 0.03) << name << ": " << a[i] << " vs " << b[i];
    }
  }
  EXPECT_NE(subject.num_triangles(), generic.num_triangles());
  // The default subject's mesh is finer than the template's.
  EXPECT_GT(GenerateLegModel(DefaultSubjectMeasures(), DefaultSubjectMesh()).num_triangles(), 2 * generic.num_triangles());
}

TEST(Simulate, EveryDisturbancePresetChangesTheFractionItPromises) {
  ScenarioOptions clean = TinyScenario(4);
  clean.ring.image_width = 160;
  clean.ring.image_height = 120;
  clean.outputs.truth_buffers = false;
  clean.outputs.markers = clean.outputs.scan = false;
  const fs::path clean_dir = OutputPath("preset_clean");
  SimulateSession(clean, clean_dir, Quiet());
  for (DisturbancePreset preset : {DisturbancePreset::kNoise25, DisturbancePreset::kBoxes50, DisturbancePreset::kBars3,
                                   DisturbancePreset::kDropout}) {
    ScenarioOptions s = clean;
    s.disturbances = ScenarioOptions::DefaultDisturbances(preset);
    const fs::path dir = OutputPath(std::string("preset_") + DisturbancePresetToString(preset));
    SimulateSession(s, dir, Quiet());
    const SessionScene scene(s);
    auto ws = scene.NewWorkspace();
    for (int c = 0; c < 2; ++c) {
      const std::string cam = scene.rig().cameras[c].name;
      for (int f = 0; f < 4; ++f) {
        RenderedView view;
        ImageU8 disturbed;
        DisturbanceReport report;
        scene.RenderView(c, f, ws.get(), &view, &disturbed, &report);
        char name[16];
        std::snprintf(name, sizeof name, "%06d.png", f);
        const ImageU8 a = ReadImageU8(clean_dir / cam / name), b = ReadImageU8(dir / cam / name);
        const size_t n = a.NumPixels();
        size_t changed = 0, promised = 0, changed_unpromised = 0;
        for (size_t i = 0; i < n; ++i) {
          bool promise = report.noise_mask.data[i] != 0;
          if (!report.box_mask.empty()) promise |= report.box_mask.data[i] != 0;
          if (!report.bar_mask.empty()) promise |= report.bar_mask.data[i] != 0;
          if (!report.dropout_mask.empty()) promise |= report.dropout_mask.data[i] != 0;
          const bool diff = a.data[3 * i] != b.data[3 * i] || a.data[3 * i + 1] != b.data[3 * i + 1] ||
                            a.data[3 * i + 2] != b.data[3 * i + 2];
          changed += diff;
          promised += promise;
          changed_unpromised += diff && !promise;
        }
        const std::string what = std::string(DisturbancePresetToString(preset)) + " " + cam + " frame " + std::to_string(f);
        // Nothing changes where no disturbance wrote, and almost everything changes where one did
        // (a replacement value may equal the original by chance).
        EXPECT_EQ(changed_unpromised, 0u) << what;
        EXPECT_GE(changed, 0.97 * promised) << what;
        // The paper's 25% noise in every preset.
        size_t noise = 0;
        for (uint8_t v : report.noise_mask.data) noise += v != 0;
        EXPECT_EQ(noise, static_cast<size_t>(std::llround(0.25 * n))) << what;
        if (preset == DisturbancePreset::kBoxes50) {
          EXPECT_EQ(report.boxes.size(), 50u);
        }
        if (preset == DisturbancePreset::kBars3) {
          EXPECT_EQ(report.bars.size(), 3u);
          size_t bar = 0;
          for (uint8_t v : report.bar_mask.data) bar += v != 0;
          EXPECT_GT(bar, 0.06 * n) << what;  // 3 bars of 6% height, overlaps allowed
        }
        if (preset == DisturbancePreset::kDropout) {
          // The person vanishes from the first camera in the last quarter (frame 3 of 4), only there.
          EXPECT_EQ(report.person_removed, c == 0 && f == 3) << what;
        }
      }
    }
  }
}

// A recorded walk shorter than the session, from legtrack's .mot, with motion.loop: repeated in place
// (the pelvis held near the ring centre), never its last pose held.
TEST(Simulate, MotFileIsLoopedInPlaceToCoverTheSession) {
  const fs::path dir = OutputPath("looped");
  MotionOptions walk;
  walk.num_cycles = 1;  // about 1.06 s, walking 1.4 m over ground
  const Motion recorded = GenerateMotion(walk);
  WriteMotionMot(dir.parent_path() / "walk.mot", recorded, "walk");
  ScenarioOptions s = TinyScenario(12);
  s.frame_rate = 4.0;  // 2.75 s: more than two loops
  s.outputs.images = false;
  s.outputs.truth_buffers = false;
  s.outputs.markers = false;
  s.outputs.scan = false;
  s.motion.source = MotionSource::kFile;
  s.motion.file = dir.parent_path() / "walk.mot";
  s.motion.start_time = 0.0;
  s.motion.loop = true;
  SimulateSession(s, dir, Quiet());
  const Motion truth = ReadMotionCsv(dir / "truth" / "angles.csv");
  ASSERT_EQ(truth.NumFrames(), 12u);
  for (size_t i = 0; i < truth.NumFrames(); ++i) {
    EXPECT_LT(truth.poses[i].world_from_pelvis.translation.head<2>().norm(), 0.3) << "frame " << i;
  }
  EXPECT_GT((truth.poses[11].angles - truth.poses[10].angles).norm(), 0.05) << "the last pose is not held";
  EXPECT_THAT(ReadFileToString(dir / "scenario.yaml"), ::testing::HasSubstr("loop: true"));
}

TEST(Simulate, AnglesFileWithWrongJointsIsNamedAndNothingIsWritten) {
  const fs::path dir = OutputPath("bad_angles");
  const fs::path csv = dir.parent_path() / "bad_angles.csv";
  WriteFileAtomically(csv,
                      "frame,time,pelvis_tx,pelvis_ty,pelvis_tz,pelvis_rx,pelvis_ry,pelvis_rz,hip_flexion_r,hip_adduction_r,"
                      "hip_rotation_r,knee_r,ankle_angle_r,subtalar_angle_r,hip_flexion_l,hip_adduction_l,hip_rotation_l,"
                      "knee_angle_l,ankle_angle_l,subtalar_angle_l\n"
                      "0,0,0,0,0.9,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0\n");
  ScenarioOptions s = TinyScenario(2);
  s.motion.source = MotionSource::kFile;
  s.motion.file = csv;
  const std::string error = ErrorOf([&] { SimulateSession(s, dir, Quiet()); });
  EXPECT_NE(error.find("knee_angle_r"), std::string::npos) << error;
  EXPECT_FALSE(fs::exists(dir));
  EXPECT_FALSE(fs::exists(dir.string() + ".partial"));
}

// --overwrite deleted whatever was at --out (a folder of a user's files, a regular file). Now it
// replaces only a session this program wrote; sessions of earlier versions (simulation.yaml and only
// the simulator's files, no marker) count as ours.
TEST(Simulate, OverwriteReplacesOnlyASessionThisProgramWrote) {
  const fs::path out = OutputPath("overwrite");
  const fs::path dir = out.parent_path();
  SimulateRunOptions run = Quiet();
  run.overwrite = true;
  SimulateSession(TinyScenario(1), out, run);
  EXPECT_TRUE(IsOurOutputFolder(out));
  EXPECT_THAT(ErrorOf([&] { SimulateSession(TinyScenario(1), out, Quiet()); }),
              ::testing::HasSubstr("holds an earlier session"));
  SimulateSession(TinyScenario(2), out, run);
  EXPECT_TRUE(fs::exists(out / "cam1" / "000001.png"));
  // A session of an earlier version: no marker.
  fs::remove(out / kOutputFolderMarker);
  SimulateSession(TinyScenario(1), out, run);
  EXPECT_FALSE(fs::exists(out / "cam1" / "000001.png")) << "the earlier session was replaced whole";
  EXPECT_TRUE(IsOurOutputFolder(out));

  // A user's file beside an earlier version's session, a user's folder, a user's file: never deleted.
  fs::remove(out / kOutputFolderMarker);
  WriteFileAtomically(out / "notes.txt", "mine");
  const std::string beside = ErrorOf([&] { SimulateSession(TinyScenario(1), out, run); });
  EXPECT_THAT(beside, ::testing::HasSubstr(out.string() + ": the output folder exists and holds files this program did not write"));
  EXPECT_EQ(ReadFileToString(out / "notes.txt"), "mine");
  fs::create_directories(dir / "thesis");
  WriteFileAtomically(dir / "thesis" / "main.tex", "x");
  EXPECT_THAT(ErrorOf([&] { SimulateSession(TinyScenario(1), dir / "thesis", run); }),
              ::testing::HasSubstr("holds files this program did not write"));
  EXPECT_EQ(ReadFileToString(dir / "thesis" / "main.tex"), "x");
  WriteFileAtomically(dir / "file.txt", "y");
  EXPECT_THAT(ErrorOf([&] { SimulateSession(TinyScenario(1), dir / "file.txt", run); }),
              ::testing::HasSubstr("is a file, where a folder is to be written"));
  EXPECT_EQ(ReadFileToString(dir / "file.txt"), "y");
  // A "<out>.partial" that is not ours is not removed either.
  fs::create_directories(dir / "new.partial");
  WriteFileAtomically(dir / "new.partial" / "keep.txt", "z");
  EXPECT_THAT(ErrorOf([&] { SimulateSession(TinyScenario(1), dir / "new", run); }),
              ::testing::HasSubstr("was not made by this program"));
  EXPECT_EQ(ReadFileToString(dir / "new.partial" / "keep.txt"), "z");
  EXPECT_FALSE(fs::exists(dir / "new"));
}

// --frames 0 was ignored (the scenario's frames simulated); an output path that is a file or on a
// read-only file system ended in "unexpected failure" (exit 1). Each is a located message, exit 2,
// before any work.
TEST(Simulate, TheToolRefusesBadOverridesAndOutputPathsWithExitTwo) {
  const fs::path dir = test::TempDir("tool");
  auto run = [&](const std::string& args) { return test::RunTool("legtrack-simulate", "--quiet " + args, dir / "err.txt"); };
  const int frames = run("--preset small --frames 0 --out " + (dir / "s").string());
  if (frames == -2) GTEST_SKIP() << "legtrack-simulate not built";
  EXPECT_EQ(frames, kExitInputError);
  EXPECT_THAT(ReadFileToString(dir / "err.txt"), ::testing::HasSubstr("--frames: 0 is out of range"));
  EXPECT_EQ(run("--preset small --frames -3 --out " + (dir / "s").string()), kExitInputError);
  EXPECT_EQ(run("--preset small --threads -1 --out " + (dir / "s").string()), kExitInputError);
  EXPECT_THAT(ReadFileToString(dir / "err.txt"), ::testing::HasSubstr("--threads: -1 is out of range"));
  EXPECT_FALSE(fs::exists(dir / "s"));
  WriteFileAtomically(dir / "file", "data");
  EXPECT_EQ(run("--preset small --overwrite --out " + (dir / "file").string()), kExitInputError);
  EXPECT_THAT(ReadFileToString(dir / "err.txt"),
              ::testing::HasSubstr("--out " + (dir / "file").string() + ": is a file, where a folder is to be written"));
  EXPECT_EQ(ReadFileToString(dir / "file"), "data");
  const fs::path readonly = test::TempDir("readonly");
  const int code = test::RunWithSmallFilesystem(readonly, 64 * 1024, /*read_only=*/true, [&] {
    if (run("--preset small --out " + (readonly / "s").string()) != kExitInputError) return 1;
    return ReadFileToString(dir / "err.txt").find("Read-only file system") == std::string::npos ? 2 : 0;
  });
  if (code == test::kNoMount) GTEST_SKIP() << "this machine does not let the test mount a small file system";
  EXPECT_EQ(code, 0) << "1: the exit code, 2: the message";
}

// Sizes are bounded before anything is allocated or rendered, with what the request would cost.
TEST(Simulate, HugeRequestsAreRefusedWithTheirCost) {
  ScenarioOptions s = TinyScenario(2);
  ScenarioOverrides overrides;
  overrides.num_frames = 2000000000;
  EXPECT_THAT(ErrorOf([&] { ApplyOverrides(overrides, &s); }),
              ::testing::HasSubstr("--frames: 2000000000 is out of range. Give a number of frames in [1, 100000]"));
  s.num_frames = 2000000000;
  EXPECT_THAT(s.Problem(), ::testing::HasSubstr("scenario option 'frames' = 2000000000: at most 100000 frames are simulated "
                                                 "(the request is 9259.26 hours at 60 Hz, about "));
  EXPECT_THAT(ErrorOf([&] { ParseScenario("preset: small\nframes: 2000000000\n", "big.yaml"); }),
              ::testing::HasSubstr("big.yaml:2:"));
  s = TinyScenario(2);
  s.ring.image_width = 100000;
  EXPECT_THAT(s.Problem(), ::testing::HasSubstr("image_width' = 100000: must be in [16, 8192] px"));
  s = TinyScenario(2);
  s.scan.num_points = 2000000000;
  EXPECT_THAT(s.Problem(), ::testing::HasSubstr("scan.num_points"));
  s = TinyScenario(100000);
  s.frame_rate = 100;
  s.ring.num_cameras = 64;
  const std::string views = ErrorOf([&] { SessionScene scene(s); });
  EXPECT_THAT(views, ::testing::HasSubstr("100000 frames x 64 cameras are 6400000 views to render, about "));
  EXPECT_THAT(views, ::testing::HasSubstr("at most 1000000 views are simulated"));
}

// Another legtrack file given as the scenario says what it is (a model file: not "unknown key 'format'").
TEST(Simulate, AModelFileGivenAsTheScenarioIsNamedAsAModel) {
  EXPECT_THAT(ErrorOf([&] { ParseScenario("format: legtrack_leg_model\nversion: 1\nsegments: []\n", "m.yaml"); }),
              ::testing::HasSubstr("m.yaml: this is a leg model file (format: legtrack_leg_model), not a scenario file"));
}

// The scan on a full disk: named, nothing left (PCL's writer left a truncated file without error).
TEST(Simulate, AScanOnAFullDiskIsNamedAndLeavesNoFile) {
  const fs::path dir = test::TempDir("scan_full");
  const LegModel model = GenerateLegModel(AnthropometricMeasures{});
  ScanOptions options;
  const std::vector<ScanPoint> points = SimulateSurfaceScan(model, model.StandingPose().world_from_pelvis, options, 1);
  ASSERT_GT(points.size() * 32, 64u * 1024);
  const int code = test::RunWithSmallFilesystem(dir, 64 * 1024, /*read_only=*/false, [&] {
    const std::string error = ErrorOf([&] { WriteScanPly(dir / "scan.ply", points); });
    if (error.find((dir / "scan.ply").string() + ": writing failed") == std::string::npos) return 1;
    return fs::is_empty(dir) ? 0 : 2;
  });
  if (code == test::kNoMount) GTEST_SKIP() << "this machine does not let the test mount a small file system";
  EXPECT_EQ(code, 0) << "1: the message, 2: a file was left";
}

TEST(Simulate, CameraThatSeesNothingOfTheSubjectIsWarnedByName) {
  const fs::path dir = OutputPath("blind_camera");
  RingRigOptions ring;
  ring.num_cameras = 2;
  ring.image_width = 160;
  ring.image_height = 120;
  Rig rig = GenerateRingRig(ring);
  // Turn cam2 to look straight up at the ceiling.
  Camera& blind = rig.cameras[1];
  const Eigen::Vector3d centre = blind.CentreInWorld();
  blind.name = "ceiling_cam";
  blind.cam_from_world.rotation << 1, 0, 0, 0, -1, 0, 0, 0, -1;  // z_cam = +z_world
  blind.cam_from_world.translation = -blind.cam_from_world.rotation * centre;
  const fs::path rig_file = dir.parent_path() / "blind_rig.yaml";
  WriteRig(rig_file, rig);
  ScenarioOptions s = TinyScenario(2);
  s.rig_file = rig_file;
  const SimulationSummary summary = SimulateSession(s, dir, Quiet());
  ASSERT_EQ(summary.warnings.size(), 1u);
  EXPECT_NE(summary.warnings[0].find("'ceiling_cam'"), std::string::npos) << summary.warnings[0];
  EXPECT_NE(ReadFileToString(dir / "simulation.yaml").find("ceiling_cam"), std::string::npos);
  EXPECT_TRUE(fs::exists(dir / "ceiling_cam" / "000001.png"));
}

TEST(Simulate, ImpossibleDisturbanceFractionIsNamedWithItsLine) {
  const std::string text =
      "preset: small\n"
      "disturbances:\n"
      "  pixel_noise: {fraction: 1.5}\n";
  const std::string error = ErrorOf([&] { ParseScenario(text, "scenario.yaml"); });
  EXPECT_NE(error.find("scenario.yaml:3"), std::string::npos) << error;
  EXPECT_NE(error.find("pixel_noise.fraction"), std::string::npos) << error;
  EXPECT_NE(error.find("1.5"), std::string::npos) << error;
  // The same through the library: nothing written.
  ScenarioOptions s = TinyScenario(2);
  s.disturbances.pixel_noise.fraction = -0.1;
  const fs::path dir = OutputPath("bad_fraction");
  EXPECT_NE(ErrorOf([&] { SimulateSession(s, dir, Quiet()); }).find("pixel_noise.fraction"), std::string::npos);
  EXPECT_FALSE(fs::exists(dir));
  // Unknown keys and cameras are errors too.
  EXPECT_NE(ErrorOf([&] { ParseScenario("scene: {supersampel: 3}\n", "s.yaml"); }).find("supersampel"), std::string::npos);
  ScenarioOptions unknown_camera = TinyScenario(2);
  unknown_camera.timing.time_offsets["cam9"] = 0.001;
  const std::string camera_error = ErrorOf([&] { SessionScene scene(unknown_camera); });
  EXPECT_NE(camera_error.find("cam9"), std::string::npos) << camera_error;
  EXPECT_NE(camera_error.find("cam1, cam2"), std::string::npos) << camera_error;
}

// The subject's measures and mesh options: named at their mapping's line and column, with the
// struct's field, its value and the rule (model/anthropometry.h, model/model_generator.h Validate);
// the same through ScenarioOptions::Validate, under the scenario's key.
TEST(Simulate, BadSubjectMeasuresAndMeshAreNamedAtTheirLine) {
  const std::string measures =
      ErrorOf([&] { ParseScenario("preset: small\nsubject:\n  anthropometry: {height: 166, mass: 60}\n", "s.yaml"); });
  EXPECT_EQ(measures.rfind("s.yaml:3:", 0), 0u) << measures;
  EXPECT_THAT(measures, ::testing::HasSubstr("(key 'subject.anthropometry'): AnthropometricMeasures.height = 166 m: "
                                             "must be in (0.5, 2.5) m. It looks like centimetres: give metres (1.66 m)"));
  const std::string mesh = ErrorOf([&] { ParseScenario("preset: small\nsubject:\n\n  mesh: {points_around: 2}\n", "s.yaml"); });
  EXPECT_EQ(mesh.rfind("s.yaml:4:", 0), 0u) << mesh;
  EXPECT_THAT(mesh, ::testing::HasSubstr("(key 'subject.mesh'): MeshGeneratorOptions.points_around = 2: must be in [6, 256]"));
  ScenarioOptions s = TinyScenario(2);
  s.subject.mesh.thigh_rings = 1;
  EXPECT_EQ(s.Problem(), "scenario option 'subject.mesh': MeshGeneratorOptions.thigh_rings = 1: must be in [3, 200]");
  s = TinyScenario(2);
  s.subject.measures.mass = 5;
  EXPECT_THAT(s.Problem(), ::testing::HasSubstr("scenario option 'subject.anthropometry': AnthropometricMeasures.mass = 5 kg"));
}

TEST(Simulate, ScenarioYamlRoundTripsAndPresetsValidate) {
  for (const std::string& name : ScenarioPresetNames()) {
    const ScenarioOptions s = ScenarioForPreset(StringToScenarioPreset(name));
    EXPECT_EQ(s.Problem(), "") << name;
    const std::string yaml = ScenarioToYaml(s);
    EXPECT_EQ(ScenarioToYaml(ParseScenario(yaml, name + ".yaml")), yaml) << name;
  }
  EXPECT_EQ(ScenarioForPreset(ScenarioPreset::kJumping).motion.source, MotionSource::kJumpingJack);
  EXPECT_EQ(ScenarioForPreset(ScenarioPreset::kJumping).disturbances.pixel_noise.fraction, 0.25);
  EXPECT_EQ(ScenarioForPreset(ScenarioPreset::kBars3).disturbances.bars.count, 3);
  const ScenarioOptions s = ParseScenario("preset: noise25\nframes: 7\ntiming: {time_offsets: {cam2: 0.004}}\n", "x.yaml");
  EXPECT_EQ(s.num_frames, 7);
  EXPECT_EQ(s.timing.time_offsets.at("cam2"), 0.004);
  EXPECT_EQ(s.disturbances.pixel_noise.fraction, 0.25);
}

// ParseScenario and ScenarioToYaml share one list of keys: changing any single number or flag in the
// written YAML changes the scenario read back (or is rejected as invalid); none is written and ignored.
TEST(Simulate, EveryValueScenarioToYamlWritesIsReadBack) {
  const std::regex value(R"(([\s\[{,:])(-?\d+(\.\d+)?(e[-+]?\d+)?|true|false)(?=[\s,\]}]))");
  for (const std::string& name : ScenarioPresetNames()) {
    const std::string yaml = ScenarioToYaml(ScenarioForPreset(StringToScenarioPreset(name)));
    int values = 0, rejected = 0;
    for (auto it = std::sregex_iterator(yaml.begin(), yaml.end(), value); it != std::sregex_iterator(); ++it, ++values) {
      const std::string token = (*it)[2].str();
      std::ostringstream changed;
      changed.precision(17);
      if (token == "true" || token == "false") {
        changed << (token == "true" ? "false" : "true");
      } else if (token.find_first_of(".e") == std::string::npos) {
        changed << std::stoll(token) + 1;
      } else {
        changed << std::stod(token) * 0.9 + 0.001;
      }
      const std::string text = yaml.substr(0, it->position(2)) + changed.str() + yaml.substr(it->position(2) + token.size());
      const std::string line = text.substr(0, text.find('\n', it->position(2))).substr(text.rfind('\n', it->position(2)) + 1);
      try {
        EXPECT_NE(ScenarioToYaml(ParseScenario(text, name + ".yaml")), yaml) << name << ": " << line;
      } catch (const InputError&) {
        ++rejected;
      }
    }
    EXPECT_GT(values, 100) << name;  // every field of the written scenario
    EXPECT_LT(rejected, values / 4) << name;
  }
}

// The cube's centre stays in the volume the scenario gives (calibration.volume_half_width, min_height,
// max_height), except the last view on the floor; an empty height range is named.
TEST(Simulate, CubeViewsStayInTheGivenVolume) {
  ScenarioOptions s = TinyScenario(1);
  s.outputs.images = s.outputs.truth_buffers = s.outputs.markers = s.outputs.scan = s.outputs.preview = false;
  s.outputs.calibration = true;
  s.calibration.num_views = 25;
  s.calibration.samples_per_axis = 1;
  s.calibration.volume_half_width = 1.3;
  s.calibration.min_height = 1.5;
  s.calibration.max_height = 2.0;
  const fs::path dir = OutputPath("cube_volume");
  SimulateSession(s, dir, Quiet());
  const YAML::Node views = YAML::LoadFile((dir / "calibration" / "cube_poses.yaml").string())["views"];
  ASSERT_EQ(views.size(), 25u);
  double widest = 0;
  for (size_t k = 0; k + 1 < views.size(); ++k) {
    const auto t = views[k]["world_from_cube"]["t"].as<std::vector<double>>();
    const Eigen::Vector2d offset = Eigen::Vector2d(t[0], t[1]) - s.ring.ring_centre;
    EXPECT_LE(offset.cwiseAbs().maxCoeff(), 1.3) << k;
    EXPECT_GE(t[2], 1.5) << k;
    EXPECT_LE(t[2], 2.0) << k;
    widest = std::max(widest, offset.cwiseAbs().maxCoeff());
  }
  EXPECT_GT(widest, 0.9);  // beyond the default 0.6 m: the option is used
  EXPECT_TRUE(views[24]["on_floor"].as<bool>());
  s.calibration.max_height = 1.0;
  const std::string error = ErrorOf([&] { SimulateSession(s, OutputPath("cube_volume_bad"), Quiet()); });
  EXPECT_NE(error.find("calibration.max_height"), std::string::npos) << error;
}

TEST(Simulate, TimeOffsetsAndDroppedFramesAreSimulated) {
  ScenarioOptions s = TinyScenario(4);
  s.timing.time_offsets["cam2"] = 0.5 / 60;  // half a frame late
  s.timing.dropped_frames["cam1"] = {2};
  s.outputs.truth_buffers = false;
  const fs::path dir = OutputPath("timing");
  SimulateSession(s, dir, Quiet());
  const ImageSession session = ImageSession::Open(dir);
  EXPECT_FALSE(session.camera("cam1").HasFrame(2));
  EXPECT_EQ(session.camera("cam1").dropped, std::vector<int>{2});
  EXPECT_TRUE(session.camera("cam2").HasFrame(2));
  EXPECT_DOUBLE_EQ(session.config().Find("cam2")->time_offset, 0.5 / 60);
  // cam2's frame shows the motion half a frame later than cam1's would.
  const SessionScene scene(s);
  EXPECT_EQ(scene.session().cameras[1].time_offset, 0.5 / 60);
}

struct CubeCornerErrors {
  int corners = 0;
  double mean_px = 0, worst_px = 0;
};

// Renders `num_views` cube views of the default cube (2 x 2 tags per face) at width x height for two
// cameras, detects them at decimation 1 with the edge-line refinement and compares every corner with
// the true rig's projection of the target's corner.
CubeCornerErrors MeasureCubeCorners(int width, int height, int num_views, const std::string& name) {
  ScenarioOptions s = TinyScenario(1);
  s.ring.image_width = width;
  s.ring.image_height = height;
  s.scene.supersample = 1;
  s.num_threads = 0;
  s.outputs.calibration = true;
  s.outputs.truth_buffers = s.outputs.markers = s.outputs.scan = false;
  s.calibration.num_views = num_views;
  s.calibration.tags_per_face = 2;  // the issue's default cube
  const fs::path dir = OutputPath(name);
  SimulateSession(s, dir, Quiet());
  const Rig rig = ReadRig(dir / "rig.yaml");
  const Target target = ReadTarget(dir / "calibration" / "cube.yaml");
  const YAML::Node poses = YAML::LoadFile((dir / "calibration" / "cube_poses.yaml").string());
  EXPECT_EQ(poses["views"].size(), static_cast<size_t>(num_views));
  EXPECT_TRUE(poses["views"][num_views - 1]["on_floor"].as<bool>());
  DetectorOptions options;
  options.decimation = 1;
  options.refinement = CornerRefinement::kEdgeLines;
  const TagDetector detector(target.family, options);
  CubeCornerErrors e;
  double sum = 0;
  for (const Camera& cam : rig.cameras) {
    for (size_t k = 0; k < poses["views"].size(); ++k) {
      const YAML::Node pose = poses["views"][k]["world_from_cube"];
      const auto R = pose["R"].as<std::vector<double>>();
      const auto t = pose["t"].as<std::vector<double>>();
      Rigid3d world_from_cube;
      world_from_cube.rotation << R[0], R[1], R[2], R[3], R[4], R[5], R[6], R[7], R[8];
      world_from_cube.translation << t[0], t[1], t[2];
      char file[32];
      std::snprintf(file, sizeof file, "view_%03zu.png", k);
      const ImageU8 image = ReadGrayImage(dir / "calibration" / cam.name / file);
      const auto detections = detector.Detect(image);
      EXPECT_GE(detections.size(), 1u) << cam.name << " " << file;
      for (const TagDetection& d : detections) {
        const int index = target.FindTag(d.id);
        EXPECT_GE(index, 0) << "unknown id " << d.id;
        if (index < 0) continue;
        for (int c = 0; c < 4; ++c) {
          Eigen::Vector2d expected;
          EXPECT_TRUE(cam.Project(world_from_cube * target.tags[index].corners[c], &expected));
          const double error = (d.corners[c] - expected).norm();
          sum += error;
          e.worst_px = std::max(e.worst_px, error);
          ++e.corners;
        }
      }
    }
  }
  e.mean_px = e.corners > 0 ? sum / e.corners : 1e9;
  std::printf("cube corners at %dx%d (2x2 tags per face): %d, mean error %.4f px, worst %.4f px\n", width,
              height, e.corners, e.mean_px, e.worst_px);
  return e;
}

// The calibration issue's resolution: tags 20-90 px wide. Measured 0.015 px mean (the library's own
// corners: 0.10 px).
TEST(Simulate, CubeViewsAreDetectedWhereTheTrueRigProjectsTheCorners) {
  const CubeCornerErrors e = MeasureCubeCorners(1280, 1024, 4, "cube_1280");
  ASSERT_GT(e.corners, 100);  // 2 cameras x 4 views x 2-3 faces x 4 tags x 4 corners
  EXPECT_LE(e.mean_px, 0.1);
}

// At 640x480 the same cube's tags are 10-45 px wide: measured 0.055 px mean (library: 0.18 px); the
// tags below ~13 px keep the library's corners.
TEST(Simulate, CubeViewsAt640x480AreDetectedWhereTheTrueRigProjectsTheCorners) {
  const CubeCornerErrors e = MeasureCubeCorners(640, 480, 4, "cube_640");
  ASSERT_GT(e.corners, 100);
  EXPECT_LE(e.mean_px, 0.1);
}

TEST(Body, UpperBodyPartNamesRoundTrip) {
  test::ExpectEnumNamesRoundTrip({UpperBodyPart::kTrunk, UpperBodyPart::kNeck, UpperBodyPart::kHead, UpperBodyPart::kUpperArmR,
                                  UpperBodyPart::kForearmR, UpperBodyPart::kHandR, UpperBodyPart::kUpperArmL,
                                  UpperBodyPart::kForearmL, UpperBodyPart::kHandL},
                                 UpperBodyPartToString, StringToUpperBodyPart);
}

}  // namespace
}  // namespace legtrack
