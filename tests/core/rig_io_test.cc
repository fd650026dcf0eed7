#include "core/rig_io.h"

#include <filesystem>
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/atomic_file.h"
#include "core/error.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

using ::legtrack::test::ErrorOf;

using ::testing::HasSubstr;
namespace fs = std::filesystem;

Camera MakeCamera(const std::string& name, double angle) {
  Camera camera;
  camera.name = name;
  camera.width = 640;
  camera.height = 480;
  camera.fx = 659.2374812;
  camera.fy = 659.2374812 * (1.0 + 1e-4);
  camera.cx = 319.5 + 0.1 * angle;
  camera.cy = 239.5 - 1.0 / 3.0;
  camera.distortion = {-0.1, 0.05, 2e-4, -1e-4, 1.0 / 7.0e3};
  camera.cam_from_world = Rigid3d::FromRotationVector(Eigen::Vector3d(0.1, angle, -0.2), Eigen::Vector3d(0.3, -1.0 / 3.0, 3.5));
  return camera;
}

Rig MakeRig() {
  Rig rig;
  rig.cameras = {MakeCamera("cam1", 0.3), MakeCamera("cam2", 1.9), MakeCamera("cam3", -2.1)};
  rig.world = {WorldFrameKind::kFloor, "cube bottom face on the floor, origin at its centre"};
  rig.summary = {{"cam1", 0.213, 1234}, {"cam2", 1.0 / 3.0, 0}, {"cam3", 0.0, 17}};
  return rig;
}

void ExpectSameCamera(const Camera& a, const Camera& b) {
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.width, b.width);
  EXPECT_EQ(a.height, b.height);
  EXPECT_EQ(a.IntrinsicsVector(), b.IntrinsicsVector());
  EXPECT_EQ(a.cam_from_world.rotation, b.cam_from_world.rotation);
  EXPECT_EQ(a.cam_from_world.translation, b.cam_from_world.translation);
}

TEST(RigIo, RoundTripIsExactAndStable) {
  const Rig rig = MakeRig();
  const fs::path dir = ::legtrack::test::TempDir("rig");
  fs::remove_all(dir);
  WriteRig(dir / "rig.yaml", rig);
  const Rig back = ReadRig(dir / "rig.yaml");
  ASSERT_EQ(back.cameras.size(), rig.cameras.size());
  for (size_t i = 0; i < rig.cameras.size(); ++i) ExpectSameCamera(back.cameras[i], rig.cameras[i]);
  EXPECT_EQ(back.world, rig.world);
  EXPECT_EQ(back.summary, rig.summary);
  // Writing what was read gives the same bytes.
  EXPECT_EQ(RigToYaml(back), ReadFileToString(dir / "rig.yaml"));
}

TEST(RigIo, SummaryIsOptionalAndWorldDescriptionToo) {
  const Rig rig = ParseRig(
      "cameras:\n"
      "  - {name: a, image_size: [640, 480], K: [600, 600, 319.5, 239.5], dist: [0, 0, 0, 0, 0],\n"
      "     R: [1, 0, 0, 0, 1, 0, 0, 0, 1], t: [0, 0, 2]}\n"
      "world: {frame: target}\n",
      "rig.yaml");
  ASSERT_EQ(rig.cameras.size(), 1u);
  EXPECT_EQ(rig.world.kind, WorldFrameKind::kTarget);
  EXPECT_EQ(rig.world.description, "");
  EXPECT_TRUE(rig.summary.empty());
  EXPECT_EQ(rig.Find("a"), &rig.cameras[0]);
  EXPECT_EQ(rig.Find("b"), nullptr);
  // And without a summary the writer writes none.
  EXPECT_THAT(RigToYaml(rig), ::testing::Not(HasSubstr("summary")));
}

constexpr const char* kCameraA =
    "  - name: a\n"
    "    image_size: [640, 480]\n"
    "    K: [600, 600, 319.5, 239.5]\n"
    "    dist: [0, 0, 0, 0, 0]\n"
    "    R: [1, 0, 0, 0, 1, 0, 0, 0, 1]\n"
    "    t: [0, 0, 2]\n";

TEST(RigIo, DuplicateCameraNameNamesBothLines) {
  const std::string text = std::string("cameras:\n") + kCameraA + kCameraA + "world: {frame: floor}\n";
  const std::string message = ErrorOf([&] { ParseRig(text, "rig.yaml"); });
  EXPECT_THAT(message, HasSubstr("rig.yaml:8:"));  // the second entry's name
  EXPECT_THAT(message, HasSubstr("camera name 'a' is used twice (first at rig.yaml:2:"));
}

TEST(RigIo, BadInputNamesPositionAndWhatToDo) {
  const std::string cameras = std::string("cameras:\n") + kCameraA;
  EXPECT_THAT(ErrorOf([&] { ParseRig(cameras, "rig.yaml"); }), HasSubstr("missing key 'world'"));
  EXPECT_THAT(ErrorOf([&] { ParseRig(cameras + "world: {frame: ceiling}\n", "rig.yaml"); }),
              HasSubstr("rig.yaml:8:9 (key 'world.frame'): unknown world frame 'ceiling'. Use one of: floor"));
  EXPECT_THAT(ErrorOf([&] { ParseRig("cameras: []\nworld: {frame: floor}\n", "rig.yaml"); }),
              HasSubstr("the camera list is empty"));
  EXPECT_THAT(ErrorOf([&] {
                ParseRig(cameras + "world: {frame: floor}\nsummary:\n  b: {rms_px: 0.2, observations: 3}\n", "rig.yaml");
              }),
              HasSubstr("rig.yaml:10:3 (key 'summary.b'): summary for camera 'b', which is not in the camera list"));
  EXPECT_THAT(ErrorOf([&] {
                ParseRig(cameras + "world: {frame: floor}\nsummary:\n  a: {rms_px: -1, observations: 3}\n", "rig.yaml");
              }),
              HasSubstr("(key 'summary.a.rms_px'): rms_px must be a finite number >= 0"));
  EXPECT_THAT(ErrorOf([&] {
                ParseRig(cameras + "world: {frame: floor}\nsummary:\n  a: {rms_px: 1, observations: -3}\n", "rig.yaml");
              }),
              HasSubstr("observations must be >= 0"));
  EXPECT_THAT(ErrorOf([&] { ParseRig(cameras + "world: {frame: floor}\nextra: 1\n", "rig.yaml"); }),
              HasSubstr("rig.yaml:9:1: unknown key 'extra'"));
  EXPECT_THAT(ErrorOf([&] { ParseRig(cameras + "world: {frame: floor, up: z}\n", "rig.yaml"); }),
              HasSubstr("unknown key 'world.up'"));
}

// Issue 16: a focal length of 1e300 (or in millimetres), an image size, a principal point or a
// rotation no camera has are named with the field's position; so is every implausible field.
TEST(RigIo, ImplausibleCameraFieldsAreNamedWithTheirPosition) {
  auto with = [](const std::string& from, const std::string& to) {
    std::string camera = kCameraA;
    const size_t at = camera.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    camera.replace(at, from.size(), to);
    return "cameras:\n" + camera + "world: {frame: floor}\n";
  };
  EXPECT_EQ(ErrorOf([&] { ParseRig(with("K: [600, 600", "K: [600, 600"), "rig.yaml"); }), "(no error)");
  const std::string huge = ErrorOf([&] { ParseRig(with("K: [600, 600", "K: [1e300, 600"), "rig.yaml"); });
  EXPECT_THAT(huge, HasSubstr("rig.yaml:4:"));
  EXPECT_THAT(huge, HasSubstr("fx = 1e+300 px is implausible for a 640x480 image (expected 6.4 .. 640000 px)"));
  EXPECT_THAT(ErrorOf([&] { ParseRig(with("K: [600, 600", "K: [600, 0.004"), "rig.yaml"); }),
              HasSubstr("fy = 0.004 px is implausible"));
  EXPECT_THAT(ErrorOf([&] { ParseRig(with("319.5, 239.5", "1e6, 239.5"), "rig.yaml"); }),
              HasSubstr("principal point (1e+06, 239.5) px lies far outside the 640x480 image"));
  EXPECT_THAT(ErrorOf([&] { ParseRig(with("319.5, 239.5", "nan, 239.5"), "rig.yaml"); }),
              HasSubstr("rig.yaml:4:"));
  EXPECT_THAT(ErrorOf([&] { ParseRig(with("[640, 480]", "[640, 0]"), "rig.yaml"); }),
              HasSubstr("rig.yaml:3:"));
  EXPECT_THAT(ErrorOf([&] { ParseRig(with("[640, 480]", "[6400000, 480]"), "rig.yaml"); }),
              HasSubstr("larger than any camera's"));
  EXPECT_THAT(ErrorOf([&] { ParseRig(with("R: [1, 0, 0", "R: [2, 0, 0"), "rig.yaml"); }),
              HasSubstr("rig.yaml:6:"));
  EXPECT_THAT(ErrorOf([&] { ParseRig(with("t: [0, 0, 2]", "t: [0, .inf, 2]"), "rig.yaml"); }),
              HasSubstr("rig.yaml:7:"));
}

// Issue 16: a target YAML given where a rig is expected says so, not "missing key 'cameras'".
TEST(RigIo, ATargetFileIsNamedAsSuchNotAsARigMissingCameras) {
  const std::string message = ErrorOf([&] {
    ParseRig("family: tag36h11\nkind: cube\ntags:\n  - id: 0\n    corners: [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]\n",
             "cube.yaml");
  });
  EXPECT_THAT(message, HasSubstr("cube.yaml: this is a calibration target file (it has 'family:' and 'tags:'), "
                                 "not a rig file"));
  EXPECT_THAT(message, ::testing::Not(HasSubstr("missing key")));
}

TEST(Rig, ValidateFindsDuplicatesAndBadSummaries) {
  Rig rig = MakeRig();
  EXPECT_EQ(rig.Validate(), "");
  EXPECT_EQ(rig.IndexOf("cam3"), 2);
  EXPECT_EQ(rig.CameraNames(), (std::vector<std::string>{"cam1", "cam2", "cam3"}));
  rig.cameras[2].name = "cam1";
  EXPECT_THAT(rig.Validate(), HasSubstr("duplicate camera name 'cam1'"));
  rig = MakeRig();
  rig.summary.push_back({"cam1", 0.1, 1});
  EXPECT_THAT(rig.Validate(), HasSubstr("two summary entries for camera 'cam1'"));
  EXPECT_THAT(Rig().Validate(), HasSubstr("no cameras"));
}

TEST(Rig, WorldFrameKindStringsRoundTrip) {
  for (WorldFrameKind kind : {WorldFrameKind::kFloor, WorldFrameKind::kTarget, WorldFrameKind::kCamera}) {
    EXPECT_EQ(StringToWorldFrameKind(WorldFrameKindToString(kind)), kind);
  }
  EXPECT_THROW(StringToWorldFrameKind("up"), InputError);
}

}  // namespace
}  // namespace legtrack
