#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <filesystem>

#include "calib/detector.h"
#include "calib/target.h"
#include "calib/target_generator.h"
#include "calib/target_quads.h"
#include "calib/point_target.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

using ::legtrack::test::ErrorOf;
using ::legtrack::test::TempDir;
using ::legtrack::test::WriteBytes;

TEST(TagFamily, NamesRoundTrip) {
  for (TagFamily f : {TagFamily::kTag36h11, TagFamily::kTag25h9, TagFamily::kTagStandard41h12,
                      TagFamily::kTag36h11Border2}) {
    EXPECT_EQ(StringToTagFamily(TagFamilyToString(f)), f);
  }
  EXPECT_EQ(ErrorOf([] { StringToTagFamily("tag99h1", "--family"); }),
            "--family: unknown tag family 'tag99h1'. Use one of: tag36h11, tag25h9, tagStandard41h12, tag36h11_border2");
  EXPECT_EQ(KnownTagFamilies(), "tag36h11, tag25h9, tagStandard41h12, tag36h11_border2");
}

TEST(TagFamily, Border2VariantHasTag36h11CodesInAWiderBorder) {
  const TagFamilyLayout a = GetTagFamilyLayout(TagFamily::kTag36h11);
  const TagFamilyLayout b = GetTagFamilyLayout(TagFamily::kTag36h11Border2);
  EXPECT_EQ(a.num_codes, 587);
  EXPECT_EQ(b.num_codes, 587);
  EXPECT_EQ(a.width_at_border, 8);
  EXPECT_EQ(b.width_at_border, 10);
  EXPECT_EQ(b.total_width, 12);
  // The printed border2 tag is the tag36h11 one with one more black ring inside the quiet zone.
  for (int id : {0, 17, 586}) {
    const auto small = TagCells(TagFamily::kTag36h11, id);
    const auto big = TagCells(TagFamily::kTag36h11Border2, id);
    for (int y = 0; y < 12; ++y) {
      for (int x = 0; x < 12; ++x) {
        uint8_t expected;
        if (x == 0 || y == 0 || x == 11 || y == 11) expected = 255;               // quiet zone
        else if (x == 1 || y == 1 || x == 10 || y == 10) expected = 0;            // outer black ring
        else expected = small[(y - 1) * 10 + (x - 1)];
        ASSERT_EQ(big[y * 12 + x], expected) << "id " << id << " cell " << x << "," << y;
      }
    }
  }
}

TEST(TargetGenerator, CubeHasUniqueIdsSquareTagsAndDocumentedFrame) {
  CubeTargetOptions o;
  o.edge_length = 0.5;
  o.tags_per_face = 2;
  o.margin = 0.025;
  const Target cube = MakeCubeTarget(o, 300);
  ASSERT_EQ(cube.tags.size(), 24u);
  ASSERT_EQ(cube.faces.size(), 6u);
  EXPECT_NO_THROW(ValidateTarget(cube, "cube"));
  for (const PrintedTag& tag : cube.tags) {
    EXPECT_NEAR((tag.corners[1] - tag.corners[0]).norm(), 0.2, 1e-12);
  }
  // Tag 0 is the top-left tag of "+x": its corners lie on x = +0.25, its top edge above its bottom.
  const PrintedTag& t0 = cube.tags[cube.FindTag(0)];
  EXPECT_EQ(t0.face, "+x");
  for (const auto& c : t0.corners) EXPECT_NEAR(c.x(), 0.25, 1e-12);
  EXPECT_GT(t0.corners[3].z(), t0.corners[0].z());  // p3 top-left above p0 bottom-left
  EXPECT_LT(t0.corners[0].y(), t0.corners[1].y());  // seen from +x, right is +y
  // The bottom face (-z) faces down.
  const PrintedTag& bottom = cube.tags[cube.FindTag(20)];
  EXPECT_EQ(bottom.face, "-z");
  for (const auto& c : bottom.corners) EXPECT_NEAR(c.z(), -0.25, 1e-12);
  // Corners run counter-clockwise seen from outside: (p1-p0) x (p3-p0) along the outward normal.
  for (const PrintedTag& tag : cube.tags) {
    const Eigen::Vector3d n = (tag.corners[1] - tag.corners[0]).cross(tag.corners[3] - tag.corners[0]);
    const Eigen::Vector3d centre = (tag.corners[0] + tag.corners[2]) / 2;
    EXPECT_GT(n.dot(centre), 0) << "tag " << tag.id;
  }
}

TEST(TargetGenerator, YamlRoundTripsExactly) {
  const auto dir = TempDir("roundtrip");
  const Target cube = MakeCubeTarget(CubeTargetOptions{}, 150);
  WriteTarget(dir / "cube.yaml", cube);
  EXPECT_EQ(ReadTarget(dir / "cube.yaml"), cube);
  BoardTargetOptions bo;
  bo.family = TagFamily::kTagStandard41h12;
  bo.spacing = 0.035;
  bo.margin = 0.02;
  const Target board = MakeBoardTarget(bo, 200);
  WriteTarget(dir / "board.yaml", board);
  EXPECT_EQ(ReadTarget(dir / "board.yaml"), board);
  const Target grid = MakeAprilGridTarget(AprilGridTargetOptions{}, 300);
  WriteTarget(dir / "grid.yaml", grid);
  const Target grid_back = ReadTarget(dir / "grid.yaml");
  EXPECT_EQ(grid_back, grid);
  EXPECT_EQ(grid_back.family, TagFamily::kTag36h11Border2);
  EXPECT_GT(grid_back.faces[0].corner_square_m, 0);
  std::filesystem::remove_all(dir);
}

// The printed face, decoded by the detector, gives the YAML's ids at the corners the DPI predicts.
// 3x3 binomial blur: what a camera's optics do to a print (a perfectly sharp frontal AprilGrid
// joins each corner square to its tags through one corner pixel, and the quad fit loses the tag).
ImageU8 Blur(const ImageU8& in) {
  ImageU8 out = in;
  for (int y = 1; y + 1 < in.height; ++y) {
    for (int x = 1; x + 1 < in.width; ++x) {
      int sum = 0;
      for (int j = -1; j <= 1; ++j)
        for (int i = -1; i <= 1; ++i) sum += in.At(x + i, y + j) * (2 - std::abs(i)) * (2 - std::abs(j));
      out.At(x, y) = static_cast<uint8_t>((sum + 8) / 16);
    }
  }
  return out;
}

void ExpectPrintMatchesYaml(const Target& target, double decimation, double tolerance_px,
                            CornerRefinement refinement = CornerRefinement::kEdgeLines, bool blur = false,
                            int allowed_missing = 0) {
  DetectorOptions options;
  options.decimation = decimation;
  options.refinement = refinement;
  TagDetector detector(target.family, options);
  for (const PrintedFace& face : target.faces) {
    const ImageU8 image = blur ? Blur(RenderFaceImage(target, face)) : RenderFaceImage(target, face);
    const double pixel = 0.0254 / face.dpi;
    const auto found = detector.Detect(image);
    int expected = 0;
    for (const PrintedTag& tag : target.tags) expected += tag.face == face.name;
    std::string ids;
    for (const auto& d : found) ids += std::to_string(d.id) + " ";
    std::cout << "face " << face.name << ": found ids " << ids << "of " << expected << " tags\n";
    ASSERT_GE(static_cast<int>(found.size()), expected - allowed_missing) << "face " << face.name;
    ASSERT_LE(static_cast<int>(found.size()), expected) << "face " << face.name;
    double worst = 0;
    for (const TagDetection& d : found) {
      const int index = target.FindTag(d.id);
      ASSERT_GE(index, 0) << "id " << d.id;
      ASSERT_EQ(target.tags[index].face, face.name);
      for (int k = 0; k < 4; ++k) {
        const Eigen::Vector3d rel = target.tags[index].corners[k] - face.origin;
        // Sheet metres -> pixel edges (/ pixel) -> OpenCV pixel coordinates (- 0.5).
        const Eigen::Vector2d expected_px(rel.dot(face.x_axis) / pixel - 0.5, rel.dot(face.y_axis) / pixel - 0.5);
        worst = std::max(worst, (d.corners[k] - expected_px).norm());
      }
    }
    std::cout << "face " << face.name << ": worst corner " << worst << " px from the DPI's prediction\n";
    EXPECT_LT(worst, tolerance_px) << "face " << face.name;
  }
}

TEST(TargetGenerator, PrintedBoardDecodesToYamlIdsAndCorners) {
  BoardTargetOptions o;
  o.rows = 2;
  o.cols = 3;
  o.tag_size = 0.02;
  o.spacing = 0.006;
  o.margin = 0.005;
  o.first_id = 100;
  ExpectPrintMatchesYaml(MakeBoardTarget(o, 254), 1.0, 0.25);
}

// The same tags without corner squares all decode; in a sharp frontal view of the grid each corner
// square touches its tags' corners and the library's quad fit loses some tags (measured: ids 2 and 6
// of 9 here), as SOURCES.md notes for the real Kalibr grid. Corners of the tags found must match.
TEST(TargetGenerator, PrintedAprilGridDecodesWithTheBorder2Family) {
  AprilGridTargetOptions o;
  o.rows = 3;
  o.cols = 3;
  o.tag_size = 0.025;
  o.margin = 0.03;
  ExpectPrintMatchesYaml(MakeAprilGridTarget(o, 254), 2.0, 0.25, CornerRefinement::kEdgeLines, true, 2);
}

TEST(TargetGenerator, PrintedCubeFacesDecode) {
  CubeTargetOptions o;
  o.edge_length = 0.06;
  o.tags_per_face = 2;
  o.margin = 0.003;
  o.first_id = 7;
  ExpectPrintMatchesYaml(MakeCubeTarget(o, 200), 1.0, 0.25);
}

TEST(TargetGenerator, RejectsBadOptions) {
  CubeTargetOptions o;
  o.margin = 0.001;  // narrower than one cell of quiet zone (0.2 m / 8 = 0.025 m)
  EXPECT_NE(ErrorOf([&] { MakeCubeTarget(o); }).find("margin"), std::string::npos);
  CubeTargetOptions too_many;
  too_many.family = TagFamily::kTag25h9;  // 35 codes
  too_many.tags_per_face = 3;             // 54 tags
  too_many.margin = 0.02;
  EXPECT_NE(ErrorOf([&] { MakeCubeTarget(too_many); }).find("first_id"), std::string::npos);
}

const char kTagA[] = "  - id: 3\n    corners: [[0, 0, 0], [0.1, 0, 0], [0.1, 0.1, 0], [0, 0.1, 0]]\n";

TEST(TargetYaml, DuplicateIdNamesFileAndLine) {
  const auto dir = TempDir("dup");
  WriteBytes(dir / "t.yaml", std::string("family: tag36h11\ntags:\n") + kTagA +
                                "  - id: 3\n    corners: [[1, 0, 0], [1.1, 0, 0], [1.1, 0.1, 0], [1, 0.1, 0]]\n");
  const std::string error = ErrorOf([&] { ReadTarget(dir / "t.yaml"); });
  EXPECT_NE(error.find("t.yaml:5:"), std::string::npos) << error;
  EXPECT_NE(error.find("duplicate tag id 3"), std::string::npos) << error;
  std::filesystem::remove_all(dir);
}

TEST(TargetYaml, NonPlanarCornersNameTheTag) {
  const auto dir = TempDir("planar");
  WriteBytes(dir / "t.yaml", std::string("family: tag36h11\ntags:\n") + kTagA +
                                "  - id: 9\n    corners: [[1, 0, 0], [1.1, 0, 0], [1.1, 0.1, 0.02], [1, 0.1, 0]]\n");
  const std::string error = ErrorOf([&] { ReadTarget(dir / "t.yaml"); });
  EXPECT_NE(error.find("tag id 9"), std::string::npos) << error;
  EXPECT_NE(error.find("not coplanar"), std::string::npos) << error;
  EXPECT_NE(error.find("t.yaml:6:"), std::string::npos) << error;
  std::filesystem::remove_all(dir);
}

TEST(TargetYaml, UnknownFamilyListsTheKnownOnes) {
  const auto dir = TempDir("family");
  WriteBytes(dir / "t.yaml", std::string("family: tag36h12\ntags:\n") + kTagA);
  const std::string error = ErrorOf([&] { ReadTarget(dir / "t.yaml"); });
  EXPECT_NE(error.find("unknown tag family 'tag36h12'"), std::string::npos) << error;
  EXPECT_NE(error.find("tag36h11_border2"), std::string::npos) << error;
  std::filesystem::remove_all(dir);
}

TEST(TargetYaml, NotASquareAndWrongCornerCountAreErrors) {
  const auto dir = TempDir("square");
  WriteBytes(dir / "a.yaml", "family: tag36h11\ntags:\n  - id: 1\n    corners: [[0, 0, 0], [0.2, 0, 0], [0.2, 0.1, 0], [0, 0.1, 0]]\n");
  EXPECT_NE(ErrorOf([&] { ReadTarget(dir / "a.yaml"); }).find("square"), std::string::npos);
  WriteBytes(dir / "b.yaml", "family: tag36h11\ntags:\n  - id: 1\n    corners: [[0, 0, 0], [0.2, 0, 0], [0.2, 0.1, 0]]\n");
  EXPECT_NE(ErrorOf([&] { ReadTarget(dir / "b.yaml"); }).find("4 corners"), std::string::npos);
  std::filesystem::remove_all(dir);
}

// Issue 16: face names are optional, and where given they must agree with the geometry: a named face whose
// tags lie in different planes, or two names on one plane, is an error naming the file and the tag ids.
TEST(TargetYaml, FaceNamesMustAgreeWithTheTagsPlanes) {
  const auto dir = TempDir("faces");
  const std::string tag_b = "  - id: 4\n    corners: [[0.2, 0, 0], [0.3, 0, 0], [0.3, 0.1, 0], [0.2, 0.1, 0]]\n";
  const std::string tag_side = "  - id: 5\n    corners: [[0.4, 0, 0], [0.4, 0, 0.1], [0.4, 0.1, 0.1], [0.4, 0.1, 0]]\n";
  auto named = [](std::string tag, const std::string& face) { return tag.insert(tag.find("\n") + 1, "    face: " + face + "\n"); };
  WriteBytes(dir / "ok.yaml", "family: tag36h11\ntags:\n" + named(kTagA, "front") + tag_b + named(tag_side, "side"));
  const Target ok = ReadTarget(dir / "ok.yaml");
  const TargetPlanes planes = FindTargetPlanes(ok);
  EXPECT_EQ(planes.num_planes, 2);
  EXPECT_EQ(planes.plane_of_tag, (std::vector<int>{0, 0, 1}));
  WriteBytes(dir / "bent.yaml", "family: tag36h11\ntags:\n" + named(kTagA, "front") + named(tag_side, "front"));
  EXPECT_EQ(ErrorOf([&] { ReadTarget(dir / "bent.yaml"); }),
            (dir / "bent.yaml").string() + ": face 'front' is not flat: its tags 3 and 5 lie in different planes. A face "
                                           "is one flat sheet: check these tags' corners, or give tags on different planes "
                                           "different face names (or none: tags are grouped by their geometry)");
  WriteBytes(dir / "two.yaml", "family: tag36h11\ntags:\n" + named(kTagA, "front") + named(tag_b, "back"));
  EXPECT_NE(ErrorOf([&] { ReadTarget(dir / "two.yaml"); })
                .find((dir / "two.yaml").string() + ": faces 'front' and 'back' lie in one plane (tags 3 and 4)"),
            std::string::npos);
  // The generated targets agree with their names.
  for (const Target& t : {MakeCubeTarget(CubeTargetOptions{}), MakeAprilGridTarget(AprilGridTargetOptions{})}) {
    EXPECT_EQ(ErrorOf([&] { ValidateTarget(t, "generated"); }), "(no error)");
  }
  EXPECT_EQ(FindTargetPlanes(MakeAprilGridTarget(AprilGridTargetOptions{})).num_planes, 1);
  std::filesystem::remove_all(dir);
}

// Issue 16 (the same pattern as a target given as a rig): a rig given as the target says so.
TEST(TargetYaml, ARigGivenAsTheTargetIsNamedAsSuch) {
  const auto dir = TempDir("rig_as_target");
  WriteBytes(dir / "rig.yaml", "cameras:\n  - name: a\nworld: {frame: floor}\n");
  EXPECT_EQ(ErrorOf([&] { ReadTarget(dir / "rig.yaml"); }).rfind(
                (dir / "rig.yaml").string() + ": this is a rig file (it has 'cameras:'), not a calibration target file", 0),
            0u);
  std::filesystem::remove_all(dir);
}

TEST(TargetYaml, WriteRefusesAnInvalidTargetAndLeavesNoFile) {
  const auto dir = TempDir("write");
  Target target = MakeBoardTarget(BoardTargetOptions{}, 100);
  target.tags[1].id = target.tags[0].id;
  EXPECT_THROW(WriteTarget(dir / "t.yaml", target), InputError);
  EXPECT_FALSE(std::filesystem::exists(dir / "t.yaml"));
  std::filesystem::remove_all(dir);
}

// Targets as textured quads (calib/target_quads.h): the texel grid runs through every edge of the
// print, so every texel is one colour of the sheet: its value equals the pattern anywhere inside it.
TEST(TargetQuads, TexturesAreThePrintExactlyOnAGridThroughEveryEdge) {
  BoardTargetOptions board;
  board.rows = 2;
  board.cols = 2;
  board.tag_size = 0.05;
  board.spacing = 0.02;
  for (const Target& t : {MakeBoardTarget(board, 300), MakeCubeTarget({}, 50), MakeAprilGridTarget({}, 100),
                          MakeChessboardTarget({}, 100), MakeCharucoTarget({}, 100)}) {
    const Rigid3d pose(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()).toRotationMatrix(), Eigen::Vector3d(1, 2, 3));
    const std::vector<TexturedQuad> quads = TargetQuads(t, pose);
    ASSERT_EQ(quads.size(), t.faces.size()) << t.kind;
    for (size_t f = 0; f < quads.size(); ++f) {
      const PrintedFace& face = t.faces[f];
      const FacePattern pattern(t, face);
      const double texel = PrintTexelSize(t, face);
      const ImageU8& tex = quads[f].texture;
      EXPECT_GE(tex.width * texel, face.size_m.x() - 1e-9) << t.kind;
      EXPECT_LT((tex.width - 1) * texel, face.size_m.x()) << t.kind;
      EXPECT_LT((quads[f].corners_in_world[0] - pose * face.origin).norm(), 1e-12);
      EXPECT_LT((quads[f].corners_in_world[1] - pose * (face.origin + tex.width * texel * face.x_axis)).norm(), 1e-12);
      int black = 0;
      for (int j = 0; j < tex.height; ++j) {
        for (int i = 0; i < tex.width; ++i) {
          const uint8_t value = tex.At(i, j);
          black += value == 25;
          EXPECT_TRUE(value == 25 || value == 225);
          for (const auto& [du, dv] : {std::pair{0.02, 0.03}, std::pair{0.97, 0.5}, std::pair{0.4, 0.98}}) {
            ASSERT_EQ(pattern.IsBlack((i + du) * texel, (j + dv) * texel), value == 25)
                << t.kind << " face " << face.name << " texel " << i << ", " << j;
          }
        }
      }
      EXPECT_GT(black, 0) << t.kind;
    }
  }
  // The 2 x 2 board: tags of 8 code cells of 6.25 mm, 20 mm apart: texels of a fifth of a code cell.
  const Target b = MakeBoardTarget(board, 300);
  EXPECT_NEAR(PrintTexelSize(b, b.faces[0]), 0.05 / 8 / 5, 1e-15);
  TargetQuadOptions o;
  o.face_edge_m = -1;
  EXPECT_NE(ErrorOf([&] { TargetQuads(b, Rigid3d(), o); }).find("TargetQuadOptions.face_edge_m = -1"), std::string::npos);
  o = TargetQuadOptions();
  o.black = 230;
  EXPECT_NE(ErrorOf([&] { TargetQuads(b, Rigid3d(), o); }).find("TargetQuadOptions.black = 230: must be darker"),
            std::string::npos);
  o = TargetQuadOptions();
  o.texel_m = 1e-6;
  EXPECT_NE(ErrorOf([&] { TargetQuads(b, Rigid3d(), o); }).find("at most 4096"), std::string::npos);
}

}  // namespace
}  // namespace legtrack
