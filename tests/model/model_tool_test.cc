// The legtrack-model tool: posed meshes from a motion, pictures, and the executable itself. A test
// executable of its own because the picture path links OpenCV's imgcodecs.
#include <algorithm>
#include <filesystem>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/atomic_file.h"
#include "core/cli.h"
#include "core/csv.h"
#include "core/error.h"
#include "core/image_file.h"
#include "core/option_cli.h"
#include "core/option_yaml.h"
#include "core/output_transaction.h"
#include "model/kinematics.h"
#include "model/mesh_ply.h"
#include "model/model_generator.h"
#include "model/model_io.h"
#include "model/model_tool.h"
#include "model/motion_io.h"
#include "tests/cli_help.h"
#include "tests/option_flags.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

using ::legtrack::test::ErrorOf;
using ::legtrack::test::TempDir;

using ::testing::HasSubstr;
namespace fs = std::filesystem;

const LegModel& Model() {
  static const LegModel model = GenerateLegModel(AnthropometricMeasures{});
  return model;
}

std::vector<std::string> AnglesHeader() {
  std::vector<std::string> header = {"frame", "time"};
  for (auto n : kRootParameterNames) header.emplace_back(n);
  for (auto n : kJointNames) header.emplace_back(n);
  return header;
}

TEST(ModelTool, DefaultOptionsValidateAndBadOnesAreNamed) {
  EXPECT_EQ(ErrorOf([] { PosedMeshOptions{}.Validate(); }), "(no error)");
  EXPECT_EQ(ErrorOf([] { PosePictureOptions{}.Validate(); }), "(no error)");
  EXPECT_EQ(ErrorOf([] { PoseFolderOptions{}.Validate(); }), "(no error)");
  PosePictureOptions bad;
  bad.num_poses = 0;
  const std::string error = ErrorOf([&] { bad.Validate(); });
  EXPECT_NE(error, "(no error)");
  EXPECT_THAT(error, HasSubstr("num_poses"));
  EXPECT_EQ(error, "PosePictureOptions.num_poses = 0: must be in [1, 64] (the poses drawn in poses.png, --picture-poses)");
  // The folder's options check the picture's only when it is drawn.
  PoseFolderOptions folder;
  folder.picture_options = bad;
  EXPECT_EQ(ErrorOf([&] { folder.Validate(); }), error);
  folder.picture = false;
  EXPECT_EQ(ErrorOf([&] { folder.Validate(); }), "(no error)");
  folder.meshes.every = 0;
  EXPECT_EQ(ErrorOf([&] { folder.Validate(); }), "PosedMeshOptions.every = 0: must be at least 1");
}

// Parses `args` over `options` as the tool's main does (tests/option_flags.h).
template <typename Options>
Options FromFlags(std::vector<std::string> args, Options options = {}) {
  return test::ParseOptionFlags(std::move(args), std::move(options));
}

template <typename Options>
Options FromYaml(const std::string& text) {
  Options options;
  ReadOptions(YamlFile::Parse(text, "options.yaml").RootMap(), &options);
  return options;
}

// The subcommands' options are declared fields: every flag they had keeps its name and sets the same
// field, no field gained a flag, and the same fields read from YAML.
TEST(ModelTool, CommandOptionsKeepTheirFlagsAndReadFromYaml) {
  const MeasuredModelOptions measured = FromFlags<MeasuredModelOptions>(
      {"--height", "1.72", "--mass", "65", "--thigh-length", "0.42", "--shank-length", "0.41", "--ankle-height",
       "0.07", "--foot-length", "0.26", "--foot-breadth", "0.1", "--hip-width", "0.17", "--pelvis-girth", "0.9",
       "--thigh-girth", "0.5", "--shank-girth", "0.36", "--name", "s1", "--points-around", "16", "--pelvis-rings",
       "5", "--thigh-rings", "6", "--shank-rings", "7", "--foot-rings", "8"});
  const AnthropometricMeasures& m = measured.measures;
  EXPECT_EQ(m.height, 1.72);
  EXPECT_EQ(m.mass, 65);
  EXPECT_EQ(m.thigh_length, 0.42);
  EXPECT_EQ(m.shank_length, 0.41);
  EXPECT_EQ(m.ankle_height, 0.07);
  EXPECT_EQ(m.foot_length, 0.26);
  EXPECT_EQ(m.foot_breadth, 0.1);
  EXPECT_EQ(m.hip_width, 0.17);
  EXPECT_EQ(m.pelvis_girth, 0.9);
  EXPECT_EQ(m.thigh_girth, 0.5);
  EXPECT_EQ(m.shank_girth, 0.36);
  EXPECT_EQ(measured.file.name, "s1");
  const MeshGeneratorOptions& mesh = measured.file.mesh;
  EXPECT_EQ(mesh.points_around, 16);
  EXPECT_EQ(mesh.pelvis_rings, 5);
  EXPECT_EQ(mesh.thigh_rings, 6);
  EXPECT_EQ(mesh.shank_rings, 7);
  EXPECT_EQ(mesh.foot_rings, 8);
  EXPECT_EQ(FromFlags<ModelFileOptions>({}).name, "generic");
  EXPECT_EQ(FromFlags<MeasuredModelOptions>({}).file.name, "measured");
  EXPECT_EQ(FromFlags<ModelFileOptions>({"--foot-rings", "4"}).mesh.foot_rings, 4);

  const PoseCommandOptions pose =
      FromFlags<PoseCommandOptions>({"--motion", "jumping_jack", "--cycles", "2", "--rate", "50", "--speed", "1.1",
                                     "--seed", "9", "--every", "3", "--picture-poses", "4", "--no-picture"});
  EXPECT_EQ(pose.motion, "jumping_jack");
  EXPECT_EQ(pose.generator.num_cycles, 2);
  EXPECT_EQ(pose.generator.sample_rate, 50);
  EXPECT_EQ(pose.generator.walking.speed, 1.1);
  EXPECT_EQ(pose.generator.random_seed, 9u);
  EXPECT_EQ(pose.folder.meshes.every, 3);
  EXPECT_EQ(pose.folder.picture_options.num_poses, 4);
  EXPECT_FALSE(pose.folder.picture);
  EXPECT_TRUE(FromFlags<PoseCommandOptions>({}).folder.picture);
  for (const char* flag : {"--cadence", "--num-cycles", "--kind", "--encoding", "--write-motion", "--legend"}) {
    EXPECT_THROW(FromFlags<PoseCommandOptions>({flag, "1"}), CLI::ParseError) << flag;
  }
  EXPECT_THAT(ErrorOf([] { FromFlags<MeasuredModelOptions>({"--height", "tall"}); }), HasSubstr("--height"));

  const PoseCommandOptions yaml = FromYaml<PoseCommandOptions>(
      "motion: walking\ngenerator:\n  num_cycles: 3\n  walking:\n    cadence: 100\nfolder:\n  meshes:\n"
      "    every: 5\n    encoding: ascii\n  picture: false\n");
  EXPECT_EQ(yaml.motion, "walking");
  EXPECT_EQ(yaml.generator.num_cycles, 3);
  EXPECT_EQ(yaml.generator.walking.cadence, 100);
  EXPECT_EQ(yaml.folder.meshes.every, 5);
  EXPECT_EQ(yaml.folder.meshes.encoding, PlyEncoding::kAscii);
  EXPECT_FALSE(yaml.folder.picture);
  YAML::Emitter out;
  out << YAML::BeginMap;
  EmitOptions(out, yaml);
  out << YAML::EndMap;
  YAML::Emitter again;
  again << YAML::BeginMap;
  EmitOptions(again, FromYaml<PoseCommandOptions>(out.c_str()));
  again << YAML::EndMap;
  EXPECT_EQ(std::string(again.c_str()), std::string(out.c_str()));
  EXPECT_EQ(FromYaml<MeasuredModelOptions>("measures:\n  height: 1.6\nname: x\nmesh:\n  thigh_rings: 9\n").measures.height,
            1.6);
}

// The pose command's checks, in the library: the motion and the options before the model is read.
TEST(ModelTool, PoseModelChecksTheMotionAndOptionsBeforeReadingAnything) {
  const fs::path dir = TempDir("pose_model");
  PoseCommandOptions options;
  auto pose = [&](const fs::path& csv) { return ErrorOf([&] { PoseModel(dir / "none.yaml", csv, dir / "out", options); }); };
  EXPECT_THAT(pose({}), HasSubstr("give the motion with --pose-csv FILE or --motion walking|jumping_jack"));
  options.motion = "running";
  EXPECT_THAT(pose({}), HasSubstr("--motion: unknown motion kind 'running'. Use one of: walking, jumping_jack"));
  options.motion = "walking";
  EXPECT_THAT(pose(dir / "a.csv"), HasSubstr("not both"));
  options.folder.picture_options.num_poses = 0;
  EXPECT_THAT(pose({}), HasSubstr("PosePictureOptions.num_poses = 0: must be in [1, 64]"));
  EXPECT_THAT(pose({}), HasSubstr("--picture-poses"));
  options.folder.picture_options.num_poses = 8;
  options.folder.meshes.every = 0;
  EXPECT_THAT(pose({}), HasSubstr("PosedMeshOptions.every = 0: must be at least 1"));
  options.folder.meshes.every = 1;
  EXPECT_THAT(pose({}), HasSubstr((dir / "none.yaml").string()));  // all checked: the model is read
  EXPECT_FALSE(fs::exists(dir / "out"));
}

TEST(ModelTool, PosedMeshesFollowTheAnglesCsv) {
  const fs::path dir = TempDir("tool");
  const LegModel& model = Model();
  std::vector<std::vector<double>> rows;
  for (int f = 0; f < 5; ++f) {
    std::vector<double> row = {double(f), f / 60.0, 0.01 * f, 0.0, 0.93, 0.0, 0.0, 0.05 * f};
    for (int j = 0; j < kNumJoints; ++j) row.push_back(j == kKneeAngleR ? 0.2 * f : 0.0);
    rows.push_back(row);
  }
  WriteNumericCsv(dir / "angles.csv", AnglesHeader(), rows);
  const Motion motion = ReadMotionCsv(dir / "angles.csv");
  ASSERT_EQ(motion.NumFrames(), 5u);
  EXPECT_EQ(motion.poses[3].angles[kKneeAngleR], 0.2 * 3);
  PosedMeshOptions options;
  options.every = 2;
  const auto written = WritePosedMeshes(model, motion, dir / "out", options);
  ASSERT_EQ(written.size(), 3u);
  EXPECT_EQ(written[2], dir / "out" / "frame_000004.ply");
  EXPECT_TRUE(fs::exists(dir / "out" / "pose_meshes.yaml"));
  const PlyMesh mesh = ReadPlyMesh(written[1]);
  LegState state(model);
  UpdateKinematics(model, motion.poses[2], &state);
  PoseVertices(model, &state);
  ASSERT_EQ(mesh.vertices.size(), state.vertices_in_world().size());
  for (size_t v = 0; v < mesh.vertices.size(); ++v) {
    EXPECT_LT((mesh.vertices[v] - state.vertices_in_world()[v]).norm(), 1e-6);
  }
  EXPECT_EQ(mesh.vertex_segment, model.vertex_segment());
}

TEST(ModelTool, GeneratedWalkingKeepsTheModelsFeetNearTheFloor) {
  // The motion takes its pelvis height from the model's standing pose, so over a gait cycle the
  // lowest point of the posed surface stays within a few centimetres of the floor (z = 0).
  MotionOptions options;
  options.num_cycles = 1;
  const Motion motion = GenerateMotionForModel(Model(), options);
  ASSERT_GT(motion.NumFrames(), 30u);
  LegState state(Model());
  double lowest_over_cycle = 1e9, highest_lowest = -1e9;
  for (const LegPose& pose : motion.poses) {
    UpdateKinematics(Model(), pose, &state);
    PoseVertices(Model(), &state);
    double lowest = 1e9;
    for (const auto& v : state.vertices_in_world()) lowest = std::min(lowest, v.z());
    lowest_over_cycle = std::min(lowest_over_cycle, lowest);
    highest_lowest = std::max(highest_lowest, lowest);
    EXPECT_TRUE(Model().WithinLimits(pose.angles));
  }
  EXPECT_GT(lowest_over_cycle, -0.05);
  EXPECT_LT(highest_lowest, 0.05);
}

// One walking cycle of the test's model, for the pose pictures.
Motion OneWalkingCycle() {
  MotionOptions options;
  options.num_cycles = 1;
  return GenerateMotionForModel(Model(), options);
}

// Picture options of `poses` panels of width x height px, not supersampled (fast), legend as given.
PosePictureOptions SmallPicture(int poses, int width, int height, bool legend = true) {
  PosePictureOptions picture;
  picture.num_poses = poses;
  picture.panel_width = width;
  picture.panel_height = height;
  picture.supersample = 1;
  picture.legend = legend;
  return picture;
}

TEST(ModelTool, PosePictureShowsTheSubjectInEveryPanel) {
  const fs::path dir = TempDir("picture");
  const Motion motion = OneWalkingCycle();
  const PosePictureOptions picture = SmallPicture(4, 80, 120);
  WritePosePicture(Model(), motion, dir / "poses.png", picture);
  const ImageU8 image = ReadStoredImageU8(dir / "poses.png", 3);
  // 4 columns x 2 rows of 80 x 120 panels with 4 px gaps around and between them, the legend below.
  EXPECT_EQ(image.width, 4 * 80 + 5 * 4);
  EXPECT_GT(image.height, 2 * 120 + 3 * 4);
  for (int row = 0; row < 2; ++row) {
    for (int col = 0; col < 4; ++col) {
      int subject = 0;
      for (int y = 0; y < 120; ++y) {
        for (int x = 0; x < 80; ++x) {
          const Bgr8 p = image.Bgr(4 + col * 84 + x, 4 + row * 124 + y);
          const Bgr8 background = image.Bgr(4 + col * 84, 4 + row * 124);
          if (p.r != background.r || p.g != background.g || p.b != background.b) ++subject;
        }
      }
      EXPECT_GT(subject, 80 * 120 / 20) << "panel row " << row << " column " << col;
      EXPECT_LT(subject, 80 * 120 * 9 / 10) << "panel row " << row << " column " << col;
    }
  }
}

// Pixels of `image` in the rectangle [x0, x1) x [y0, y1) equal to `colour`.
int CountColour(const ImageU8& image, Bgr8 colour, int x0, int y0, int x1, int y1) {
  int n = 0;
  for (int y = y0; y < y1; ++y) {
    for (int x = x0; x < x1; ++x) n += image.Bgr(x, y) == colour;
  }
  return n;
}

TEST(ModelTool, PosePictureLegendNamesTheLegColoursAndFitsAtEverySize) {
  const fs::path dir = TempDir("legend");
  const Motion motion = OneWalkingCycle();
  struct Size {
    int poses, width, height;
  };
  // The smallest panels the options allow (the legend is wider than the picture), the test's usual
  // ones, and large ones (larger labels).
  for (const Size size : {Size{1, 16, 16}, Size{4, 80, 120}, Size{1, 400, 1200}}) {
    SCOPED_TRACE(std::to_string(size.poses) + " poses of " + std::to_string(size.width) + " x " +
                 std::to_string(size.height));
    PosePictureOptions picture = SmallPicture(size.poses, size.width, size.height, /*legend=*/false);
    WritePosePicture(Model(), motion, dir / "without.png", picture);
    picture.legend = true;
    WritePosePicture(Model(), motion, dir / "with.png", picture);
    const ImageU8 without = ReadStoredImageU8(dir / "without.png", 3);
    const ImageU8 with = ReadStoredImageU8(dir / "with.png", 3);
    const int tiles_width = size.poses * size.width + (size.poses + 1) * 4, tiles_height = 2 * size.height + 3 * 4;
    ASSERT_EQ(without.width, tiles_width);
    ASSERT_EQ(without.height, tiles_height);
    ASSERT_GE(with.width, tiles_width);
    ASSERT_GT(with.height, tiles_height);
    // The panels are the same; the legend is all below them.
    EXPECT_EQ(CountColour(with, Bgr8::FromRgb(255, 255, 255), 0, 0, tiles_width, tiles_height),
              CountColour(without, Bgr8::FromRgb(255, 255, 255), 0, 0, tiles_width, tiles_height));
    int differing = 0;
    for (int y = 0; y < tiles_height; ++y) {
      for (int x = 0; x < tiles_width; ++x) differing += !(with.Bgr(x, y) == without.Bgr(x, y));
    }
    EXPECT_EQ(differing, 0);
    // Under them: a swatch of each leg colour and the pelvis' (at least 6 x 6 pixels), and the labels' ink.
    for (const Bgr8 colour : {kPoseRightLegColour, kPoseLeftLegColour, kPoseBodyColour}) {
      EXPECT_GE(CountColour(with, colour, 0, tiles_height, with.width, with.height), 36)
          << int(colour.r) << "," << int(colour.g) << "," << int(colour.b);
    }
    int ink = 0;
    for (int y = tiles_height; y < with.height; ++y) {
      for (int x = 0; x < with.width; ++x) {
        const Bgr8 p = with.Bgr(x, y);
        ink += p.r < 100 && p.g < 100 && p.b < 100;
      }
    }
    EXPECT_GT(ink, 4 * size.height / 16 + 20);  // labels grow with the panels
    // Nothing cut off: the last column and the last row are the margin.
    EXPECT_EQ(CountColour(with, Bgr8::FromRgb(255, 255, 255), with.width - 1, 0, with.width, with.height), with.height);
    EXPECT_EQ(CountColour(with, Bgr8::FromRgb(255, 255, 255), 0, with.height - 1, with.width, with.height), with.width);
  }
}

TEST(ModelTool, PosePictureColoursTheRightLegRedAndTheLeftBlue) {
  const fs::path dir = TempDir("sides");
  const Motion motion = OneWalkingCycle();
  const PosePictureOptions picture = SmallPicture(1, 160, 240, /*legend=*/false);
  WritePosePicture(Model(), motion, dir / "poses.png", picture);
  const ImageU8 image = ReadStoredImageU8(dir / "poses.png", 3);
  // The front view (second row) looks at the subject's front: its right leg on the image's left.
  double red_x = 0, blue_x = 0;
  int red = 0, blue = 0;
  for (int y = 4 + 240 + 4; y < 4 + 2 * 240 + 4; ++y) {
    for (int x = 4; x < 4 + 160; ++x) {
      const Bgr8 p = image.Bgr(x, y);
      if (p.r > 2 * p.g && p.r > 2 * p.b && p.r > 30) {
        red_x += x;
        ++red;
      } else if (p.b > p.r + 40 && p.b > p.g) {
        blue_x += x;
        ++blue;
      }
    }
  }
  ASSERT_GT(red, 200);
  ASSERT_GT(blue, 200);
  EXPECT_LT(red_x / red + 10, blue_x / blue);
}

// A rerun into the same folder replaced nothing: the earlier run's frames stayed beside the new ones.
// Now the folder is replaced whole; a folder holding a user's files is refused and left as it was.
TEST(ModelTool, APoseRerunReplacesTheEarlierFramesAndAUsersFolderIsRefused) {
  const fs::path dir = TempDir("rerun");
  const Motion motion = OneWalkingCycle();
  PosedMeshOptions options;
  options.every = 10;
  ASSERT_GE(WritePosedMeshes(Model(), motion, dir / "out", options).size(), 4u);
  EXPECT_TRUE(fs::exists(dir / "out" / "frame_000010.ply"));
  options.every = 20;
  const auto written = WritePosedMeshes(Model(), motion, dir / "out", options);
  std::vector<fs::path> meshes;
  for (const auto& entry : fs::directory_iterator(dir / "out")) {
    if (entry.path().extension() == ".ply") meshes.push_back(entry.path());
  }
  EXPECT_EQ(meshes.size(), written.size());
  EXPECT_FALSE(fs::exists(dir / "out" / "frame_000010.ply")) << "a stale frame of the earlier run";
  EXPECT_FALSE(fs::exists(dir / "out.partial"));
  // A folder of an earlier version (no marker) is ours too; with a user's file in it, it is not.
  fs::remove(dir / "out" / kOutputFolderMarker);
  options.every = 30;
  EXPECT_EQ(WritePosedMeshes(Model(), motion, dir / "out", options).size(), (motion.NumFrames() + 29) / 30);
  fs::remove(dir / "out" / kOutputFolderMarker);
  WriteFileAtomically(dir / "out" / "notes.txt", "x");
  EXPECT_THAT(ErrorOf([&] { WritePosedMeshes(Model(), motion, dir / "out", options); }),
              HasSubstr("holds files this program did not write"));
  EXPECT_TRUE(fs::exists(dir / "out" / "notes.txt"));

  fs::create_directories(dir / "mine");
  WriteFileAtomically(dir / "mine" / "notes.txt", "x");
  EXPECT_THAT(ErrorOf([&] { WritePosedMeshes(Model(), motion, dir / "mine", options); }),
              HasSubstr("holds files this program did not write"));
  EXPECT_EQ(ReadFileToString(dir / "mine" / "notes.txt"), "x");
  EXPECT_FALSE(fs::exists(dir / "mine" / "frame_000000.ply"));
}

// A run that fails midway (here the disk fills at the picture, after the meshes) leaves no frames
// under the output folder; a request larger than the free space is refused before writing.
TEST(ModelTool, AFailedPoseRunLeavesNothingAndATooLargeOneIsRefusedUpFront) {
  const fs::path dir = TempDir("pose_full");
  Motion motion = OneWalkingCycle();
  motion.poses.resize(3);
  motion.times.resize(3);
  const size_t mesh_pages =
      (PlyMeshBinaryBytes(Model().num_vertices(), Model().triangles().size(), true) + 4095) / 4096;
  // Room for the staging marker, the 3 meshes and pose_meshes.yaml, and one page more: not the picture.
  const int code = test::RunWithSmallFilesystem(dir, (3 * mesh_pages + 3) * 4096, /*read_only=*/false, [&] {
    PoseFolderOptions options;
    const std::string error = ErrorOf([&] { WritePoseFolder(Model(), motion, dir / "out", options); });
    if (error.find("poses.png: writing failed") == std::string::npos) return 1;
    if (!fs::is_empty(dir)) return 2;
    motion = OneWalkingCycle();
    const std::string refused = ErrorOf([&] { WritePoseFolder(Model(), motion, dir / "out", options); });
    if (refused.find((dir / "out").string() + ": " + std::to_string(motion.NumFrames()) + " meshes of ") == std::string::npos ||
        refused.find("MB free") == std::string::npos) {
      return 3;
    }
    return fs::is_empty(dir) ? 0 : 4;
  });
  if (code == test::kNoMount) GTEST_SKIP() << "this machine does not let the test mount a small file system";
  EXPECT_EQ(code, 0) << "1: the failure's message, 2: files left, 3: the refusal's message, 4: files left";
}

// The executable itself (test::RunTool finds it where the build put it).
TEST(ModelTool, CommandLineWritesModelsAndMeshesAndRejectsBadInput) {
  const fs::path dir = TempDir("cli");
  auto run = [&](const std::string& args) {
    return ::legtrack::test::RunTool("legtrack-model", "--quiet " + args, dir / "stderr.txt");
  };
  const int generic = run("generic --out " + (dir / "generic.yaml").string());
  if (generic == -2) GTEST_SKIP() << "legtrack-model not built";
  ASSERT_EQ(generic, 0);
  EXPECT_TRUE(ReadLegModel(dir / "generic.yaml").definition().mesh == Model().definition().mesh);
  ASSERT_EQ(run("measured --height 1.72 --mass 65 --thigh-length 0.42 --out " + (dir / "s.yaml").string()), 0);
  const LegModel subject = ReadLegModel(dir / "s.yaml");
  EXPECT_EQ(subject.name(), "measured");
  EXPECT_EQ(subject.definition().segments[1].scaling->length, 0.42);
  std::vector<double> row0(AnglesHeader().size(), 0.0), row1 = row0;
  row1[0] = 1;
  row1[1] = 1.0 / 60;
  WriteNumericCsv(dir / "a.csv", AnglesHeader(), {row0, row1});
  ASSERT_EQ(run("pose --model " + (dir / "s.yaml").string() + " --pose-csv " + (dir / "a.csv").string() + " --out " +
                (dir / "posed").string()),
            0);
  EXPECT_TRUE(fs::exists(dir / "posed" / "frame_000000.ply"));
  EXPECT_TRUE(fs::exists(dir / "posed" / "poses.png"));
  ASSERT_EQ(run("pose --model " + (dir / "s.yaml").string() + " --motion jumping_jack --cycles 1 --every 10 --out " +
                (dir / "jump").string()),
            0);
  const Motion jump = ReadMotionCsv(dir / "jump" / "angles.csv");
  EXPECT_GT(jump.NumFrames(), 30u);
  EXPECT_TRUE(fs::exists(dir / "jump" / "angles.mot"));
  EXPECT_TRUE(fs::exists(dir / "jump" / "frame_000000.ply"));
  EXPECT_EQ(run("measured --height 3 --mass 65 --out " + (dir / "x.yaml").string()), kExitInputError);
  EXPECT_THAT(ReadFileToString(dir / "stderr.txt"), HasSubstr("height"));
  EXPECT_EQ(run("pose --model " + (dir / "s.yaml").string() + " --pose-csv " + (dir / "a.csv").string() +
                " --out " + (dir / "p").string() + " --every 0"),
            kExitInputError);
  EXPECT_EQ(run("pose --model " + (dir / "s.yaml").string() + " --motion running --out " + (dir / "r").string()),
            kExitInputError);
  EXPECT_THAT(ReadFileToString(dir / "stderr.txt"),
              HasSubstr("--motion: unknown motion kind 'running'. Use one of: walking, jumping_jack"));
  EXPECT_FALSE(fs::exists(dir / "r" / "angles.csv"));
}

// Every option is checked before anything is written (a bad --picture-poses came after the meshes),
// and a full disk names the mesh and leaves neither the model nor its mesh.
TEST(ModelTool, TheToolValidatesBeforeWritingAndAFullDiskLeavesNothing) {
  const fs::path dir = TempDir("cli_bad");
  auto run = [&](const std::string& args) {
    return ::legtrack::test::RunTool("legtrack-model", "--quiet " + args, dir / "stderr.txt");
  };
  const int bad_picture = run("generic --out " + (dir / "m.yaml").string());
  if (bad_picture == -2) GTEST_SKIP() << "legtrack-model not built";
  ASSERT_EQ(bad_picture, 0);
  EXPECT_EQ(run("pose --model " + (dir / "m.yaml").string() + " --motion walking --cycles 1 --picture-poses 0 --out " +
                (dir / "p").string()),
            kExitInputError);
  EXPECT_THAT(ReadFileToString(dir / "stderr.txt"),
              HasSubstr("PosePictureOptions.num_poses = 0: must be in [1, 64] (the poses drawn in poses.png, "
                        "--picture-poses)"));
  EXPECT_FALSE(fs::exists(dir / "p"));
  EXPECT_FALSE(fs::exists(dir / "p.partial"));
  // A model path ending in .ply aborted (a check failure); a folder at --out wrote the mesh first.
  EXPECT_EQ(run("generic --out " + (dir / "model.ply").string()), kExitInputError);
  EXPECT_THAT(ReadFileToString(dir / "stderr.txt"), HasSubstr("ends in .ply"));
  fs::create_directories(dir / "folder.yaml");
  EXPECT_EQ(run("generic --out " + (dir / "folder.yaml").string()), kExitInputError);
  EXPECT_FALSE(fs::exists(dir / "folder.ply"));

  const fs::path small = TempDir("cli_full");
  const int code = test::RunWithSmallFilesystem(small, 64 * 1024, /*read_only=*/false, [&] {
    if (run("measured --height 1.7 --mass 60 --out " + (small / "s.yaml").string()) != kExitInputError) return 1;
    if (ReadFileToString(dir / "stderr.txt").find((small / "s.ply").string() + ": writing failed") == std::string::npos) return 2;
    return fs::is_empty(small) ? 0 : 3;
  });
  if (code == test::kNoMount) GTEST_SKIP() << "this machine does not let the test mount a small file system";
  EXPECT_EQ(code, 0) << "1: the exit code, 2: the message, 3: a file was left";
}

// --help describes every option, and the tool's flags (--quiet, --ascii) also follow a subcommand.
TEST(ModelTool, HelpDescribesEveryOptionAndToolFlagsMayFollowTheSubcommand) {
  const fs::path dir = TempDir("help");
  for (const char* command : {"", "generic", "measured", "pose"}) {
    const std::string help = ::legtrack::test::ToolStdout("legtrack-model", std::string(command) + " --help", dir);
    if (help.empty() && !fs::exists(dir / "legtrack-model_stderr.txt")) GTEST_SKIP() << "legtrack-model not built";
    ASSERT_THAT(help, HasSubstr("--help")) << command;
    EXPECT_EQ(::legtrack::test::OptionsWithoutDescription(help), std::vector<std::string>{}) << command << ":\n" << help;
  }
  ASSERT_EQ(::legtrack::test::RunTool("legtrack-model", "generic --out " + (dir / "g.yaml").string() + " --ascii --quiet",
                                      dir / "stderr.txt"),
            0)
      << ReadFileToString(dir / "stderr.txt");
  EXPECT_EQ(ReadFileToString(dir / "stderr.txt"), "");
  EXPECT_EQ(ReadFileToString(dir / "g.ply").rfind("ply\nformat ascii", 0), 0u);
}

}  // namespace
}  // namespace legtrack
