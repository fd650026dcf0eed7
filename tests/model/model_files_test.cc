// The generated surface, PLY and YAML files of the leg model.
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <cstdlib>

#include "core/atomic_file.h"
#include "core/cli.h"
#include "core/csv.h"
#include "core/error.h"
#include "model/kinematics.h"
#include "model/mesh.h"
#include "model/mesh_ply.h"
#include "model/model_generator.h"
#include "model/model_io.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

using ::legtrack::test::TempDir;
using ::legtrack::test::ErrorOf;

using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::Not;
namespace fs = std::filesystem;

const LegModel& Model() {
  static const LegModel model = GenerateLegModel(AnthropometricMeasures{});
  return model;
}

TEST(ModelGenerator, DefaultMeshHasAboutFiveThousandTrianglesAndEveryVertexBound) {
  const LegModel& model = Model();
  EXPECT_EQ(model.num_triangles(), 4992);
  EXPECT_EQ(model.num_vertices(), 2510);
  EXPECT_EQ(model.num_segments(), 9);
  EXPECT_EQ(model.num_markers(), 16);
  for (int s : model.vertex_segment()) {
    EXPECT_GE(s, 0);
    EXPECT_LT(s, model.num_segments());
  }
}

TEST(ModelGenerator, EverySegmentSurfaceIsClosedTwoManifoldAndOutwardOriented) {
  const LegModel& model = Model();
  int segments_with_surface = 0;
  for (int s = 0; s < model.num_segments(); ++s) {
    const SegmentMeshReport report = CheckSegmentMesh(model.definition().mesh, s);
    if (report.num_vertices == 0) {
      EXPECT_THAT(model.segment_name(s), HasSubstr("talus"));
      continue;
    }
    ++segments_with_surface;
    EXPECT_TRUE(report.IsClosedManifold()) << model.segment_name(s) << ": " << report.ToString();
    EXPECT_EQ(report.euler_characteristic, 2) << model.segment_name(s);
    EXPECT_GT(report.signed_volume, 1e-4) << model.segment_name(s);
  }
  EXPECT_EQ(segments_with_surface, 7);
}

TEST(ModelGenerator, MeshCheckFindsAHoleAndAFlippedTriangle) {
  SurfaceMesh mesh = Model().definition().mesh;
  SurfaceMesh holed = mesh;
  holed.triangles.pop_back();
  EXPECT_FALSE(CheckSegmentMesh(holed, holed.vertex_segment[holed.triangles.back()[0]]).IsClosedManifold());
  SurfaceMesh flipped = mesh;
  std::swap(flipped.triangles[0][1], flipped.triangles[0][2]);
  const SegmentMeshReport report = CheckSegmentMesh(flipped, flipped.vertex_segment[flipped.triangles[0][0]]);
  EXPECT_GT(report.num_inconsistent_edges, 0);
  EXPECT_FALSE(report.IsClosedManifold());
}

TEST(ModelGenerator, ExplicitMeasuresAreUsedAndTheRestDerivedFromHeight) {
  AnthropometricMeasures m;
  m.height = 1.60;
  m.mass = 55;
  m.thigh_length = 0.41;
  const LegModel model = GenerateLegModel(m);
  LegState state(model);
  UpdateKinematics(model, LegPose{}, &state);
  const Eigen::Vector3d hip = state.world_from_segment(model.SegmentIndex("thigh_r")).translation;
  const Eigen::Vector3d knee = state.world_from_segment(model.SegmentIndex("shank_r")).translation;
  const Eigen::Vector3d ankle = state.world_from_segment(model.SegmentIndex("talus_r")).translation;
  EXPECT_NEAR((hip - knee).norm(), 0.41, 1e-12);
  EXPECT_NEAR((knee - ankle).norm(), 0.246 * 1.60, 1e-12);
  EXPECT_NEAR(model.definition().standing_height, 0.41 + 0.246 * 1.6 + 0.039 * 1.6, 1e-12);
}

TEST(ModelGenerator, InvalidMeasuresAndOptionsNameTheField) {
  AnthropometricMeasures m;
  m.height = 3.0;
  EXPECT_THAT(ErrorOf([&] { GenerateLegModel(m); }), HasSubstr("height"));
  m = AnthropometricMeasures{};
  m.shank_length = -0.2;
  EXPECT_THAT(ErrorOf([&] { GenerateLegModel(m); }), HasSubstr("shank_length"));
  MeshGeneratorOptions o;
  o.points_around = 2;
  EXPECT_THAT(ErrorOf([&] { GenerateLegModel(AnthropometricMeasures{}, o); }), HasSubstr("points_around"));
  EXPECT_EQ(ErrorOf([] { MeshGeneratorOptions{}.Validate(); }), "(no error)");
  EXPECT_EQ(ErrorOf([] { AnthropometricMeasures{}.Validate(); }), "(no error)");
  // The house format, "<Struct>.<field> = <value>: <rule>", after the caller's `where` when given.
  EXPECT_EQ(ErrorOf([&] { o.Validate(); }), "MeshGeneratorOptions.points_around = 2: must be in [6, 256]");
  EXPECT_EQ(ErrorOf([&] { o.Validate("model.yaml:4:3"); }),
            "model.yaml:4:3: MeshGeneratorOptions.points_around = 2: must be in [6, 256]");
  m.shank_length = 0;
  m.height = 166;
  EXPECT_EQ(ErrorOf([&] { m.Validate("s.yaml:2:9"); }),
            "s.yaml:2:9: AnthropometricMeasures.height = 166 m: must be in (0.5, 2.5) m. It looks like centimetres: "
            "give metres (1.66 m)");
}

// Each plausibility bound of a measured length against the height (anthropometry.cc): the error
// names the field, the value and the bound, and a value that is a length in cm or inches says so.
TEST(Anthropometry, MeasuresImplausibleForTheHeightAreRejectedNamingFieldValueAndBound) {
  auto error_of = [](auto change) {
    AnthropometricMeasures m;
    m.height = 1.7;
    m.mass = 65;
    change(m);
    const std::string error = ErrorOf([&] { m.Validate(); });
    return error == "(no error)" ? std::string("valid") : error;
  };
  using M = AnthropometricMeasures;
  // Upper bounds, 2 x the proportion (the four bad-input cases, then the others).
  EXPECT_THAT(error_of([](M& m) { m.thigh_length = 2; }), AllOf(HasSubstr("thigh_length = 2 m"), HasSubstr("above 0.833 m"), HasSubstr("cm or inches")));
  EXPECT_THAT(error_of([](M& m) { m.foot_length = 1; }), AllOf(HasSubstr("foot_length = 1 m"), HasSubstr("above 0.5168 m")));
  EXPECT_THAT(error_of([](M& m) { m.hip_width = 2; }), AllOf(HasSubstr("hip_width = 2 m"), HasSubstr("above 0.3377 m")));
  EXPECT_THAT(error_of([](M& m) { m.ankle_height = 0.9; }), AllOf(HasSubstr("ankle_height = 0.9 m"), HasSubstr("above 0.1326 m")));
  EXPECT_THAT(error_of([](M& m) { m.shank_length = 0.9; }), AllOf(HasSubstr("shank_length"), HasSubstr("above 0.8364 m")));
  EXPECT_THAT(error_of([](M& m) { m.foot_breadth = 0.2; }), AllOf(HasSubstr("foot_breadth"), HasSubstr("above 0.187 m")));
  // Lower bounds, 0.5 x the proportion.
  EXPECT_THAT(error_of([](M& m) { m.thigh_length = 0.2; }), AllOf(HasSubstr("thigh_length = 0.2 m"), HasSubstr("below 0.2083 m")));
  EXPECT_THAT(error_of([](M& m) { m.shank_length = 0.2; }), AllOf(HasSubstr("shank_length"), HasSubstr("below 0.2091 m")));
  EXPECT_THAT(error_of([](M& m) { m.ankle_height = 0.03; }), AllOf(HasSubstr("ankle_height"), HasSubstr("below 0.03315 m")));
  EXPECT_THAT(error_of([](M& m) { m.foot_length = 0.12; }), AllOf(HasSubstr("foot_length"), HasSubstr("below 0.1292 m")));
  EXPECT_THAT(error_of([](M& m) { m.foot_breadth = 0.04; }), AllOf(HasSubstr("foot_breadth"), HasSubstr("below 0.04675 m")));
  EXPECT_THAT(error_of([](M& m) { m.hip_width = 0.08; }), AllOf(HasSubstr("hip_width"), HasSubstr("below 0.08442 m")));
  // The likely slip: centimetres, inches.
  EXPECT_THAT(error_of([](M& m) { m.thigh_length = 42; }), HasSubstr("looks like centimetres: give metres (0.42 m)"));
  EXPECT_THAT(error_of([](M& m) { m.thigh_length = 16.5; }), HasSubstr("looks like inches: give metres (0.4191 m)"));
  // Against each other: the hip height they add up to, the foot's breadth against its length.
  EXPECT_THAT(error_of([](M& m) { m.thigh_length = m.shank_length = 0.8; }),
              AllOf(HasSubstr("thigh_length + shank_length + ankle_height = 1.666 m"), HasSubstr("above 1.171 m")));
  EXPECT_THAT(error_of([](M& m) { m.thigh_length = m.shank_length = 0.22; }),
              AllOf(HasSubstr("thigh_length + shank_length + ankle_height = 0.5063 m"), HasSubstr("below 0.6307 m")));
  EXPECT_THAT(error_of([](M& m) {
                m.foot_length = 0.15;
                m.foot_breadth = 0.16;
              }),
              HasSubstr("foot_breadth 0.16 m is not below foot_length 0.15 m"));
  // Long-legged measures of a short and of a tall adult are accepted.
  EXPECT_EQ(error_of([](M& m) {
              m.height = 1.5;
              m.thigh_length = 0.40, m.shank_length = 0.38, m.ankle_height = 0.07;
              m.foot_length = 0.24, m.foot_breadth = 0.09, m.hip_width = 0.2;
            }),
            "valid");
  EXPECT_EQ(error_of([](M& m) {
              m.height = 2.0;
              m.thigh_length = 0.5, m.shank_length = 0.5, m.ankle_height = 0.08;
              m.foot_length = 0.3, m.foot_breadth = 0.11, m.hip_width = 0.18;
            }),
            "valid");
}

TEST(MeshPly, PaletteColoursAreDistinct) {
  std::set<std::array<unsigned char, 3>> colours;
  for (int s = 0; s < 64; ++s) colours.insert(SegmentColour(s));
  EXPECT_EQ(colours.size(), 64u);
}

// A full disk while the mesh is written: PCL's writer left a truncated mesh with a valid header and no
// error. Now the error names the mesh and nothing is left.
TEST(MeshPly, AFullDiskIsNamedAndLeavesNoMesh) {
  const fs::path dir = TempDir("ply_full");
  const SurfaceMesh& mesh = Model().definition().mesh;
  ASSERT_GT(PlyMeshBinaryBytes(mesh.vertices.size(), mesh.triangles.size(), true), 64u * 1024);
  const int code = test::RunWithSmallFilesystem(dir, 64 * 1024, /*read_only=*/false, [&] {
    const std::string error = ErrorOf([&] {
      WritePlyMesh(dir / "mesh.ply", mesh.vertices, mesh.triangles, mesh.vertex_segment, PlyEncoding::kBinary);
    });
    if (error.find((dir / "mesh.ply").string() + ": writing failed") == std::string::npos) return 1;
    return fs::is_empty(dir) ? 0 : 2;
  });
  if (code == test::kNoMount) GTEST_SKIP() << "this machine does not let the test mount a small file system";
  EXPECT_EQ(code, 0) << "1: the message, 2: a file was left";
}

// The whole model (YAML + mesh) on a full disk: the mesh is named, and neither file is left.
TEST(ModelIo, AFullDiskLeavesNeitherTheModelNorItsMesh) {
  const fs::path dir = TempDir("model_full");
  const int code = test::RunWithSmallFilesystem(dir, 64 * 1024, /*read_only=*/false, [&] {
    const std::string error = ErrorOf([&] { WriteLegModel(dir / "model.yaml", Model()); });
    if (error.find((dir / "model.ply").string() + ": writing failed") == std::string::npos) return 1;
    return fs::is_empty(dir) ? 0 : 2;
  });
  if (code == test::kNoMount) GTEST_SKIP() << "this machine does not let the test mount a small file system";
  EXPECT_EQ(code, 0) << "1: the message, 2: a file was left";
}

// The model path an existing folder: nothing written (the mesh used to be written first); a model
// path ending in .ply is an error, not an abort.
TEST(ModelIo, ABadModelPathIsNamedBeforeAnythingIsWritten) {
  const fs::path dir = TempDir("model_folder");
  fs::create_directories(dir / "model.yaml");
  EXPECT_THAT(ErrorOf([&] { WriteLegModel(dir / "model.yaml", Model()); }),
              HasSubstr((dir / "model.yaml").string() + ": is a folder"));
  EXPECT_FALSE(fs::exists(dir / "model.ply"));
  EXPECT_THAT(ErrorOf([&] { WriteLegModel(dir / "model.ply", Model()); }), HasSubstr("ends in .ply"));
  EXPECT_FALSE(fs::exists(dir / "model.ply"));
}

// Another legtrack file given as a model says what it is, not "missing key 'format'. Add it".
TEST(ModelIo, ATargetFileGivenAsAModelIsNamedAsATargetFile) {
  const std::string error = ErrorOf([&] {
    ParseLegModelDefinition("family: tag36h11\ntag_size: 0.1\ntags:\n  - {id: 0, corners: []}\n", "cube.yaml", nullptr);
  });
  EXPECT_THAT(error, HasSubstr("cube.yaml: this is a calibration target file (it has 'family:' and 'tags:'), not a leg model file"));
  EXPECT_THAT(error, Not(HasSubstr("Add it")));
}

TEST(MeshPly, BinaryAndAsciiRereadEqualToWritten) {
  const fs::path dir = TempDir("ply");
  const SurfaceMesh& mesh = Model().definition().mesh;
  for (PlyEncoding encoding : {PlyEncoding::kBinary, PlyEncoding::kAscii}) {
    const fs::path path = dir / ("mesh_" + PlyEncodingToString(encoding) + ".ply");
    WritePlyMesh(path, mesh.vertices, mesh.triangles, mesh.vertex_segment, encoding);
    const std::string head = ReadFileToString(path).substr(0, 400);
    EXPECT_THAT(head, HasSubstr("element face 4992"));
    EXPECT_THAT(head, HasSubstr("property list uchar int vertex_indices"));
    const PlyMesh back = ReadPlyMesh(path);
    ASSERT_EQ(back.vertices.size(), mesh.vertices.size());
    for (size_t v = 0; v < mesh.vertices.size(); ++v) {
      ASSERT_EQ(back.vertices[v], mesh.vertices[v]) << "vertex " << v << " " << back.vertices[v].transpose() - mesh.vertices[v].transpose();
    }
    EXPECT_EQ(back.vertices, mesh.vertices) << PlyEncodingToString(encoding);
    EXPECT_EQ(back.triangles, mesh.triangles);
    EXPECT_EQ(back.vertex_segment, mesh.vertex_segment);
  }
  // Without segment ids: no colours, none read back.
  WritePlyMesh(dir / "plain.ply", mesh.vertices, mesh.triangles, {}, PlyEncoding::kBinary);
  const PlyMesh plain = ReadPlyMesh(dir / "plain.ply");
  EXPECT_TRUE(plain.vertex_segment.empty());
  ASSERT_EQ(plain.triangles.size(), mesh.triangles.size());
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    ASSERT_EQ(plain.triangles[t].vertices, mesh.triangles[t].vertices) << "triangle " << t;
    ASSERT_EQ(plain.triangles[t].segment, 0) << "triangle " << t << ": no segment ids in the file";
  }
}

TEST(MeshPly, ReadsASegmentPropertyAndRejectsQuadsAndMissingFiles) {
  const fs::path dir = TempDir("ply_foreign");
  WriteFileAtomically(dir / "seg.ply",
                      "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
                      "property int segment\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n"
                      "0 0 0 2\n1 0 0 2\n0 1 0 2\n0 0 1 2\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n");
  const PlyMesh m = ReadPlyMesh(dir / "seg.ply");
  EXPECT_EQ(m.vertex_segment, (std::vector<int>{2, 2, 2, 2}));
  EXPECT_EQ(m.triangles.size(), 4u);
  WriteFileAtomically(dir / "quad.ply",
                      "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
                      "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
                      "0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n");
  EXPECT_THAT(ErrorOf([&] { ReadPlyMesh(dir / "quad.ply"); }), HasSubstr("quad.ply: face 0 has 4 vertices"));
  EXPECT_THAT(ErrorOf([&] { ReadPlyMesh(dir / "none.ply"); }), HasSubstr("none.ply"));
}

TEST(ModelIo, WrittenModelRereadsEqualAndRewritesIdentically) {
  const fs::path dir = TempDir("roundtrip");
  const LegModel& model = Model();
  const fs::path mesh_path = WriteLegModel(dir / "model.yaml", model);
  EXPECT_EQ(mesh_path, dir / "model.ply");
  const LegModel back = ReadLegModel(dir / "model.yaml");
  EXPECT_TRUE(back.definition() == model.definition());
  WriteLegModel(dir / "again.yaml", back);
  std::string a = ReadFileToString(dir / "model.yaml"), b = ReadFileToString(dir / "again.yaml");
  a = std::regex_replace(a, std::regex("mesh: model.ply"), "mesh: again.ply");
  EXPECT_EQ(a, b);
  EXPECT_EQ(ReadFileToString(dir / "model.ply"), ReadFileToString(dir / "again.ply"));
  // ASCII meshes too.
  WriteLegModel(dir / "ascii.yaml", model, PlyEncoding::kAscii);
  EXPECT_TRUE(ReadLegModel(dir / "ascii.yaml").definition() == model.definition());
}

// The YAML text of the default model with one line edited.
class BadModelYaml : public ::testing::Test {
 protected:
  void SetUp() override { text_ = LegModelDefinitionToYaml(Model().definition(), "m.ply"); }
  // 1-based line of the first line containing `needle`.
  int LineOf(const std::string& needle) const {
    std::istringstream in(text_);
    std::string line;
    for (int n = 1; std::getline(in, line); ++n) {
      if (line.find(needle) != std::string::npos) return n;
    }
    return -1;
  }
  void Replace(const std::string& from, const std::string& to) {
    const size_t at = text_.find(from);
    ASSERT_NE(at, std::string::npos) << from;
    text_.replace(at, from.size(), to);
  }
  std::string Error() const {
    return ErrorOf([&] { ParseLegModelDefinition(text_, "subject.yaml", nullptr); });
  }
  std::string text_;
};

TEST_F(BadModelYaml, TheUnmodifiedTextParses) { EXPECT_EQ(Error(), "(no error)"); }

TEST_F(BadModelYaml, MissingKeyNamesFileLineAndKey) {
  Replace("{name: knee_angle_r, axis: [0, 1, 0], ", "{name: knee_angle_r, ");
  const int line = LineOf("name: knee_angle_r");
  const std::string e = Error();
  EXPECT_THAT(e, HasSubstr("subject.yaml:" + std::to_string(line) + ":"));
  EXPECT_THAT(e, HasSubstr("missing key 'segments[2].joints[0].axis'"));
}

TEST_F(BadModelYaml, WrongTypeNamesFileLineAndKey) {
  Replace("[0, 0, -1], length: 0.43049999999999994", "[0, 0, -1], length: long");
  const int line = LineOf("length: long");
  const std::string e = Error();
  EXPECT_THAT(e, HasSubstr("subject.yaml:" + std::to_string(line) + ":"));
  EXPECT_THAT(e, HasSubstr("segments[2].scaling.length"));
  EXPECT_THAT(e, HasSubstr("expected a number, got 'long'"));
}

TEST_F(BadModelYaml, UnknownKeyNamesFileLineAndKey) {
  Replace("  - name: shank_r\n", "  - name: shank_r\n    colour: red\n");
  const int line = LineOf("colour: red");
  const std::string e = Error();
  EXPECT_THAT(e, HasSubstr("subject.yaml:" + std::to_string(line) + ":"));
  EXPECT_THAT(e, HasSubstr("unknown key 'segments[2].colour'"));
}

TEST_F(BadModelYaml, NegativeLengthNamesFileLineAndKey) {
  Replace("[0, 0, -1], length: 0.43049999999999994", "[0, 0, -1], length: -0.43");
  const int line = LineOf("length: -0.43");
  const std::string e = Error();
  EXPECT_THAT(e, HasSubstr("subject.yaml:" + std::to_string(line) + ":"));
  EXPECT_THAT(e, HasSubstr("segments[2].scaling.length"));
  EXPECT_THAT(e, HasSubstr("must be a positive length"));
}

TEST_F(BadModelYaml, UnknownJointAndMisorderedParentAreErrors) {
  std::string saved = text_;
  Replace("name: knee_angle_r", "name: knee_r");
  EXPECT_THAT(Error(), HasSubstr("unknown joint 'knee_r'"));
  text_ = saved;
  Replace("parent: thigh_r", "parent: foot_r");
  EXPECT_THAT(Error(), HasSubstr("parent 'foot_r' is not a segment listed above"));
}

TEST_F(BadModelYaml, JointLimitsInDegreesAreNamed) {
  Replace("{name: knee_angle_r, axis: [0, 1, 0], limits: [", "{name: knee_angle_r, axis: [0, 1, 0], limits: [-10, 135], old: [");
  const int line = LineOf("limits: [-10, 135]");
  const std::string e = Error();
  EXPECT_THAT(e, HasSubstr("subject.yaml:" + std::to_string(line) + ":"));
  EXPECT_THAT(e, HasSubstr("limit -10 of 'knee_angle_r' is -573 degrees read as radians"));
  EXPECT_THAT(e, HasSubstr("probably in degrees"));
}

TEST_F(BadModelYaml, MeshFileWithoutSegmentIdsIsAnError) {
  const fs::path dir = TempDir("bad_mesh");
  WriteFileAtomically(dir / "m.yaml", text_);
  const SurfaceMesh& mesh = Model().definition().mesh;
  WritePlyMesh(dir / "m.ply", mesh.vertices, mesh.triangles, {}, PlyEncoding::kBinary);
  EXPECT_THAT(ErrorOf([&] { ReadLegModel(dir / "m.yaml"); }), HasSubstr("no segment ids"));
}

}  // namespace
}  // namespace legtrack
