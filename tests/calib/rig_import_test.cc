// Rigs of other tools (calib/rig_import.h): each format's conventions against a projection computed by
// hand, the rig.yaml round trip, every error; on the shared Pose2Sim demo (REAL_DATA) the Qualisys file
// against Pose2Sim's own conversion of it and against the scene calibration, and the reference
// keypoints projected into every image; the tool (E2E).
#include "calib/rig_import.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "calib/calibration.h"
#include "capture/trc.h"
#include "core/data_dir.h"
#include "core/rig_io.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

using test::ErrorOf;

// ---------------------------------------------------------------------------------------------------
// Texts the tests write.

struct TomlCam {
  std::string table = "cam_01";
  std::string name_line = "name = \"left\"";
  std::string size = "[ 640.0, 480.0]";
  std::string matrix = "[ [ 800.0, 0.0, 320.5], [ 0.0, 790.0, 240.25], [ 0.0, 0.0, 1.0]]";
  std::string distortions = "[ -0.1, 0.05, 0.001, -0.002]";
  std::string rotation = "[ 0.3, -0.2, 0.1]";
  std::string translation = "[ 0.1, -0.2, 3.0]";
  std::string fisheye = "fisheye = false";
  std::string Text() const {
    std::string s = "[" + table + "]\n" + name_line + "\nsize = " + size + "\nmatrix = " + matrix +
                    "\ndistortions = " + distortions + "\nrotation = " + rotation;
    if (!translation.empty()) s += "\ntranslation = " + translation;
    return s + "\n" + fisheye + "\n\n";
  }
};
const char kTomlMetadata[] = "[metadata]\nadjusted = false\nerror = 0.0\n";

struct QcaCam {
  std::string serial = "cam01";
  std::string viewrotation = "0";
  std::string fov = "bottom=\"479\" left=\"0\" right=\"639\" top=\"0\"";
  // A rotation Q (rows) and a centre in mm.
  std::string transform =
      "r11=\"0.0\" r12=\"1.0\" r13=\"0.0\" r21=\"0.0\" r22=\"0.0\" r23=\"1.0\" r31=\"1.0\" r32=\"0.0\" r33=\"0.0\" "
      "x=\"3000\" y=\"500\" z=\"1200\"";
  std::string intrinsic =
      "centerPointU=\"20512\" centerPointV=\"15376\" focalLengthU=\"51200\" focalLengthV=\"50560\" "
      "radialDistortion1=\"-0.05\" radialDistortion2=\"0.14\" radialDistortion3=\"0.01\" skew=\"0\" "
      "tangentalDistortion1=\"0.0006\" tangentalDistortion2=\"-0.0007\"";
  std::string Text() const {
    return "    <camera active=\"1\" serial=\"" + serial + "\" viewrotation=\"" + viewrotation + "\">\n      <fov_video " + fov +
           "/>\n      <transform " + transform + "/>\n      <intrinsic " + intrinsic + "/>\n    </camera>\n";
  }
};
std::string Qca(const std::string& cameras) {
  return "<?xml version='1.0' encoding='ASCII'?>\n<calibration type=\"regular\">\n  <cameras>\n" + cameras +
         "  </cameras>\n</calibration>\n";
}

Eigen::Matrix3d RodriguesByHand(const Eigen::Vector3d& r) {
  const double theta = r.norm();
  const Eigen::Vector3d k = r / theta;
  Eigen::Matrix3d K;
  K << 0, -k.z(), k.y(), k.z(), 0, -k.x(), -k.y(), k.x(), 0;
  return std::cos(theta) * Eigen::Matrix3d::Identity() + (1 - std::cos(theta)) * k * k.transpose() + std::sin(theta) * K;
}

// OpenCV's projection written out: camera-frame point -> pixel.
Eigen::Vector2d OpenCvPixel(const Eigen::Vector3d& X, double fx, double fy, double cx, double cy, double k1,
                            double k2, double p1, double p2, double k3) {
  const double x = X.x() / X.z(), y = X.y() / X.z(), r2 = x * x + y * y;
  const double radial = 1 + k1 * r2 + k2 * r2 * r2 + k3 * r2 * r2 * r2;
  const double xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x);
  const double yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y;
  return {fx * xd + cx, fy * yd + cy};
}

Eigen::Vector2d Projected(const Camera& camera, const Eigen::Vector3d& X) {
  Eigen::Vector2d pixel;
  EXPECT_TRUE(camera.Project(X, &pixel));
  return pixel;
}

RigImportOptions Format(RigFileFormat format) {
  RigImportOptions o;
  o.format = format;
  return o;
}

// ---------------------------------------------------------------------------------------------------
// Conventions.

TEST(RigImport, TomlCameraProjectsAsOpenCvWithItsKAndRodriguesPose) {
  const TomlCam cam;
  const Rig rig = ParseImportedRig(cam.Text() + kTomlMetadata, "calib.toml");
  ASSERT_EQ(rig.cameras.size(), 1u);  // [metadata] is no camera
  const Camera& c = rig.cameras[0];
  EXPECT_EQ(c.name, "left");
  EXPECT_EQ(c.width, 640);
  EXPECT_EQ(c.height, 480);
  EXPECT_EQ(c.cx, 320.5);  // K unchanged: no half-pixel shift
  EXPECT_EQ(c.cy, 240.25);
  EXPECT_EQ(c.distortion.k3, 0.0);
  const Eigen::Matrix3d R = RodriguesByHand({0.3, -0.2, 0.1});
  for (const Eigen::Vector3d& X : {Eigen::Vector3d(0.2, 0.1, 0.5), Eigen::Vector3d(-0.6, 0.4, -0.3)}) {
    const Eigen::Vector2d expected =
        OpenCvPixel(R * X + Eigen::Vector3d(0.1, -0.2, 3.0), 800, 790, 320.5, 240.25, -0.1, 0.05, 0.001, -0.002, 0);
    EXPECT_LT((Projected(c, X) - expected).norm(), 1e-9);
  }
  EXPECT_EQ(rig.world.kind, WorldFrameKind::kFloor);
  EXPECT_NE(rig.world.description.find("imported from calib.toml (Anipose / Pose2Sim TOML)"), std::string::npos)
      << rig.world.description;
}

TEST(RigImport, TomlTakesFiveDistortionsTheTableNameAndALengthUnit) {
  TomlCam cam;
  cam.name_line = "";
  cam.distortions = "[ -0.1, 0.05, 0.001, -0.002, 0.02]";
  cam.translation = "[ 100, -200, 3000]";  // mm, integers
  RigImportOptions options;
  options.toml_length_unit_m = 0.001;
  options.world_frame = WorldFrameKind::kCamera;
  const Rig rig = ParseImportedRig(cam.Text(), "anipose.toml", options);
  const Camera& c = rig.cameras.at(0);
  EXPECT_EQ(c.name, "cam_01");
  EXPECT_EQ(c.distortion.k3, 0.02);
  EXPECT_LT((c.cam_from_world.translation - Eigen::Vector3d(0.1, -0.2, 3.0)).norm(), 1e-15);
  EXPECT_EQ(rig.world.kind, WorldFrameKind::kCamera);
  EXPECT_NE(rig.world.description.find("translations x 0.001 m"), std::string::npos) << rig.world.description;
}

TEST(RigImport, QualisysCameraLooksAlongMinusZOfItsRotationWithSubpixelIntrinsics) {
  const Rig rig = ParseImportedRig(Qca(QcaCam().Text()), "lab.qca.txt");
  ASSERT_EQ(rig.cameras.size(), 1u);
  const Camera& c = rig.cameras[0];
  EXPECT_EQ(c.name, "cam01");
  EXPECT_EQ(c.width, 640);
  EXPECT_EQ(c.height, 480);
  EXPECT_EQ(c.fx, 800.0);  // 51200 / 64
  EXPECT_EQ(c.fy, 790.0);
  EXPECT_EQ(c.cx, 320.5);  // 20512 / 64: sub-pixels put pixel centres at integers, as OpenCV: no shift
  EXPECT_EQ(c.cy, 240.25);
  // The file's distortion, undivided, in OpenCV's order (radial 1 2, tangential 1 2, radial 3).
  EXPECT_EQ(c.distortion.ToVector(), Vector5d(-0.05, 0.14, 0.0006, -0.0007, 0.01));
  const Eigen::Vector3d centre(3.0, 0.5, 1.2);
  EXPECT_LT((c.CentreInWorld() - centre).norm(), 1e-12);
  Eigen::Matrix3d Q;
  Q << 0, 1, 0, 0, 0, 1, 1, 0, 0;
  // By hand: Q maps world directions into QTM's camera frame, whose camera looks along -z with y up
  // the image; OpenCV's x = x_q, y = -y_q, z = -z_q.
  for (const Eigen::Vector3d& X : {Eigen::Vector3d(0.0, 0.6, 1.0), Eigen::Vector3d(-1.0, 0.2, 1.5)}) {
    const Eigen::Vector3d q = Q * (X - centre);
    ASSERT_LT(q.z(), 0.0);  // in front of a QTM camera
    const Eigen::Vector3d cv(q.x(), -q.y(), -q.z());
    const Eigen::Vector2d expected = OpenCvPixel(cv, 800, 790, 320.5, 240.25, -0.05, 0.14, 0.0006, -0.0007, 0.01);
    EXPECT_LT((Projected(c, X) - expected).norm(), 1e-9);
  }
  EXPECT_NE(rig.world.description.find("imported from lab.qca.txt (Qualisys QTM .qca.txt)"), std::string::npos);
  EXPECT_NE(rig.world.description.find("distortion as in the file"), std::string::npos);
}

TEST(RigImport, QualisysPrincipalPointIsRelativeToTheVideoWindowAndDistortionMayFollowPose2Sim) {
  QcaCam cam;
  cam.fov = "bottom=\"499\" left=\"8\" right=\"647\" top=\"20\"";
  RigImportOptions options;
  options.qca_distortion_as_pose2sim = true;
  const Rig rig = ParseImportedRig(Qca(cam.Text()), "lab.qca.txt", options);
  const Camera& c = rig.cameras.at(0);
  EXPECT_EQ(c.width, 640);
  EXPECT_EQ(c.height, 480);
  EXPECT_EQ(c.cx, 320.5 - 8);
  EXPECT_EQ(c.cy, 240.25 - 20);
  EXPECT_EQ(c.distortion.k1, -0.05 / 64);
  EXPECT_EQ(c.distortion.p2, -0.0007 / 64);
  EXPECT_NE(rig.world.description.find("divided by 64"), std::string::npos);
}

TEST(RigImport, QualisysLeavesInactiveCamerasOutAndAutoTellsFormatsByNameAndContent) {
  QcaCam off;
  off.serial = "cam02";
  std::string text = Qca(QcaCam().Text() + off.Text());
  const std::string active = "active=\"1\" serial=\"cam02\"";
  text.replace(text.find(active), active.size(), "active=\"0\" serial=\"cam02\"");
  EXPECT_EQ(ParseImportedRig(text, "x.qca.txt").CameraNames(), std::vector<std::string>{"cam01"});
  EXPECT_EQ(DetectRigFileFormat("a.TOML", "<"), RigFileFormat::kPose2SimToml);
  EXPECT_EQ(DetectRigFileFormat("a.qca", ""), RigFileFormat::kQualisysQca);
  EXPECT_EQ(DetectRigFileFormat("calib", "  <?xml"), RigFileFormat::kQualisysQca);
  EXPECT_EQ(DetectRigFileFormat("calib", "[cam_1]"), RigFileFormat::kPose2SimToml);
  EXPECT_NE(ErrorOf([] { DetectRigFileFormat("calib.txt", "hello"); }).find("give --format"), std::string::npos);
  test::ExpectEnumNamesRoundTrip({RigFileFormat::kAuto, RigFileFormat::kPose2SimToml, RigFileFormat::kQualisysQca},
                                 RigFileFormatToString, StringToRigFileFormat);
}

TEST(RigImport, ImportedRigsRoundTripThroughRigYaml) {
  for (const Rig& rig : {ParseImportedRig(TomlCam().Text(), "c.toml"), ParseImportedRig(Qca(QcaCam().Text()), "c.qca.txt")}) {
    const Rig back = ParseRig(RigToYaml(rig), "rig.yaml");
    ASSERT_EQ(back.cameras.size(), rig.cameras.size());
    for (size_t i = 0; i < rig.cameras.size(); ++i) {
      EXPECT_EQ(back.cameras[i].IntrinsicsVector(), rig.cameras[i].IntrinsicsVector());
      EXPECT_EQ(back.cameras[i].cam_from_world.rotation, rig.cameras[i].cam_from_world.rotation);
      EXPECT_EQ(back.cameras[i].cam_from_world.translation, rig.cameras[i].cam_from_world.translation);
      EXPECT_EQ(back.cameras[i].width, rig.cameras[i].width);
    }
    EXPECT_EQ(back.world, rig.world);
  }
}

// ---------------------------------------------------------------------------------------------------
// Errors.

std::string TomlError(const TomlCam& cam) {
  return ErrorOf([&] { ParseImportedRig(cam.Text(), "bad.toml"); });
}

TEST(RigImport, TomlErrorsNameTheLineTheCameraAndTheKey) {
  EXPECT_NE(ErrorOf([] { ParseImportedRig("[cam_1]\nmatrix = [1, 2\n", "bad.toml"); }).find("bad.toml:2:"),
            std::string::npos);
  EXPECT_NE(ErrorOf([] { ParseImportedRig("[cam_1]\nmatrix = [1, 2\n", "bad.toml"); }).find("TOML syntax error"),
            std::string::npos);
  TomlCam cam;
  cam.translation = "";
  std::string e = TomlError(cam);
  EXPECT_NE(e.find("bad.toml:1:1: camera 'left': the key 'translation' is missing"), std::string::npos) << e;
  cam = TomlCam();
  cam.fisheye = "fisheye = true";
  e = TomlError(cam);
  EXPECT_NE(e.find("bad.toml:8:"), std::string::npos) << e;
  EXPECT_NE(e.find("camera 'left': a fisheye camera"), std::string::npos) << e;
  cam = TomlCam();
  cam.distortions = "[ -0.1, 0.05, 0.001]";
  e = TomlError(cam);
  EXPECT_NE(e.find("bad.toml:5:"), std::string::npos) << e;
  EXPECT_NE(e.find("'distortions' has 3 numbers, expected 4 or 5"), std::string::npos) << e;
  cam = TomlCam();
  cam.size = "[ 640.5, 480.0]";
  EXPECT_NE(TomlError(cam).find("size[0] (width) = 640.5: an image size must be a whole number"), std::string::npos);
  cam = TomlCam();
  cam.matrix = "[ [ 800.0, 2.0, 320.5], [ 0.0, 790.0, 240.25], [ 0.0, 0.0, 1.0]]";
  EXPECT_NE(TomlError(cam).find("(no skew)"), std::string::npos);
  cam = TomlCam();
  cam.matrix = "[ [ -800.0, 0.0, 320.5], [ 0.0, 790.0, 240.25], [ 0.0, 0.0, 1.0]]";
  EXPECT_NE(TomlError(cam).find("focal length fx = -800"), std::string::npos);
  cam = TomlCam();
  cam.rotation = "[ 0.3, \"a\", 0.1]";
  EXPECT_NE(TomlError(cam).find("'rotation' must hold numbers only"), std::string::npos);
  cam = TomlCam();
  cam.matrix = "[ [ 800.0, 0.0], [ 0.0, 790.0, 240.25], [ 0.0, 0.0, 1.0]]";
  EXPECT_NE(TomlError(cam).find("'matrix' must be 3 rows of 3 numbers"), std::string::npos);
  EXPECT_NE(ErrorOf([] { ParseImportedRig(kTomlMetadata, "empty.toml"); }).find("empty.toml: no cameras"),
            std::string::npos);
  TomlCam second;
  second.table = "cam_02";
  EXPECT_NE(ErrorOf([&] { ParseImportedRig(TomlCam().Text() + second.Text(), "two.toml"); })
                .find("the camera name 'left' is used twice"),
            std::string::npos);
}

std::string QcaError(const QcaCam& cam) {
  return ErrorOf([&] { ParseImportedRig(Qca(cam.Text()), "bad.qca.txt"); });
}

TEST(RigImport, QualisysErrorsNameTheLineTheCameraAndTheAttribute) {
  QcaCam cam;
  cam.transform.replace(cam.transform.find("r11=\"0.0\""), 9, "r11=\"0.5\"");
  std::string e = QcaError(cam);
  EXPECT_NE(e.find("bad.qca.txt:6: camera 'cam01': <transform> r11..r33 is not a rotation: max |R^T R - I| = 0.5"),
            std::string::npos)
      << e;
  cam = QcaCam();  // a mirror (det -1) is no rotation either
  cam.transform.replace(cam.transform.find("r31=\"1.0\""), 9, "r31=\"-1.0\"");
  EXPECT_NE(QcaError(cam).find("det = -1"), std::string::npos);
  cam = QcaCam();
  cam.intrinsic.replace(cam.intrinsic.find("focalLengthU=\"51200\""), 20, "");
  e = QcaError(cam);
  EXPECT_NE(e.find("bad.qca.txt:7: camera 'cam01', <intrinsic> focalLengthU: the attribute is missing"),
            std::string::npos)
      << e;
  cam = QcaCam();
  cam.intrinsic.replace(cam.intrinsic.find("focalLengthV=\"50560\""), 20, "focalLengthV=\"5e0x\"");
  EXPECT_NE(QcaError(cam).find("<intrinsic> focalLengthV: '5e0x' is not a finite number"), std::string::npos);
  cam = QcaCam();
  cam.fov = "bottom=\"479\" left=\"0\" right=\"-1\" top=\"0\"";
  EXPECT_NE(QcaError(cam).find("<fov_video> right - left + 1 = 0"), std::string::npos);
  cam = QcaCam();
  cam.intrinsic.replace(cam.intrinsic.find("skew=\"0\""), 8, "skew=\"2\"");
  EXPECT_NE(QcaError(cam).find("a non-zero skew"), std::string::npos);
  cam = QcaCam();
  cam.viewrotation = "90";
  e = QcaError(cam);
  EXPECT_NE(e.find("viewrotation = 90: a rotated camera view is not supported"), std::string::npos) << e;
  e = ErrorOf([] { ParseImportedRig("<calibration>\n<cameras>\n<camera>\n</cameras>", "bad.qca.txt"); });
  EXPECT_NE(e.find("bad.qca.txt:4: XML syntax error"), std::string::npos) << e;
  EXPECT_NE(ErrorOf([] { ParseImportedRig("<calibration/>", "x.qca.txt"); }).find("no <calibration><cameras>"),
            std::string::npos);
  EXPECT_NE(ErrorOf([] { ParseImportedRig(Qca(""), "x.qca.txt"); }).find("no cameras in the file"), std::string::npos);
  EXPECT_NE(ErrorOf([] { ParseImportedRig(Qca(QcaCam().Text() + QcaCam().Text()), "x.qca.txt"); })
                .find("'cam01' is used twice"),
            std::string::npos);
}

TEST(RigImport, LetterboxedCameraProjectsWhereTheScaledAndPaddedImageHasThePoint) {
  TomlCam cam;
  cam.size = "[ 1088.0, 1920.0]";
  cam.matrix = "[ [ 1670.0, 0.0, 560.5], [ 0.0, 1668.0, 930.25], [ 0.0, 0.0, 1.0]]";
  const Rig original = ParseImportedRig(cam.Text(), "calib.toml");
  RigImportOptions options;
  options.resize_cameras = {"left=1080x1920:letterbox"};
  const Rig rig = ParseImportedRig(cam.Text(), "calib.toml", options);
  const Camera& a = original.cameras.at(0);
  const Camera& c = rig.cameras.at(0);
  EXPECT_EQ(c.width, 1080);
  EXPECT_EQ(c.height, 1920);
  // 1088x1920 scaled by 1080/1088 is 1080x1905.9, 1906 rows: 7 black rows above and below.
  const double s = 1080.0 / 1088.0;
  EXPECT_DOUBLE_EQ(c.fx, 1670.0 * s);
  EXPECT_DOUBLE_EQ(c.fy, 1668.0 * s);
  EXPECT_DOUBLE_EQ(c.cx, s * (560.5 + 0.5) - 0.5);
  EXPECT_DOUBLE_EQ(c.cy, s * (930.25 + 0.5) - 0.5 + 7);
  EXPECT_EQ(c.distortion.ToVector(), a.distortion.ToVector());
  EXPECT_EQ(c.cam_from_world.rotation, a.cam_from_world.rotation);
  // Every point lands where scaling the original image (pixel edges at -0.5) and padding puts it;
  // the image's corners go to the corners of the picture inside the borders.
  for (const Eigen::Vector3d& X : {Eigen::Vector3d(0.2, 0.1, 0.5), Eigen::Vector3d(-0.6, 0.4, -0.3)}) {
    const Eigen::Vector2d p = Projected(a, X);
    const Eigen::Vector2d expected(s * (p.x() + 0.5) - 0.5, s * (p.y() + 0.5) - 0.5 + 7);
    EXPECT_LT((Projected(c, X) - expected).norm(), 1e-9);
  }
  EXPECT_NE(rig.world.description.find("left letterboxed from 1088x1920 to 1080x1920 (scale 0.99264"), std::string::npos)
      << rig.world.description;
  EXPECT_NE(rig.world.description.find("7 px top and bottom"), std::string::npos) << rig.world.description;
  // A wider target pads left and right instead.
  options.resize_cameras = {"left=1200x1920:letterbox"};
  const Camera wide = ParseImportedRig(cam.Text(), "calib.toml", options).cameras.at(0);
  EXPECT_DOUBLE_EQ(wide.fx, 1670.0);
  EXPECT_DOUBLE_EQ(wide.cx, 560.5 + 56);
  EXPECT_DOUBLE_EQ(wide.cy, 930.25);
}

TEST(RigImport, ResizeErrorsNameTheEntryAndTheCameras) {
  RigImportOptions o;
  auto error = [&](const std::string& spec) {
    o.resize_cameras = {spec};
    return ErrorOf([&] { ParseImportedRig(TomlCam().Text(), "c.toml", o); });
  };
  EXPECT_NE(error("right=640x480:letterbox").find("RigImportOptions.resize_cameras = \"right=640x480:letterbox\": no camera "
                                                  "'right' in c.toml (its cameras: left)"),
            std::string::npos)
      << error("right=640x480:letterbox");
  EXPECT_NE(error("left=640x480").find("not NAME=WIDTHxHEIGHT:MODE"), std::string::npos);
  EXPECT_NE(error("left=640x480:stretch").find("unknown resize mode 'stretch' (known: letterbox)"), std::string::npos);
  EXPECT_NE(error("left=0x480:letterbox").find("the width '0' is not a positive whole number"), std::string::npos);
  EXPECT_NE(error("left=640xabc:letterbox").find("the height 'abc'"), std::string::npos);
  o.resize_cameras = {"left=640x480:letterbox", "left=320x240:letterbox"};
  EXPECT_NE(ErrorOf([&] { ParseImportedRig(TomlCam().Text(), "c.toml", o); }).find("camera 'left' resized twice"),
            std::string::npos);
  o.resize_cameras = {"bad"};
  EXPECT_NE(ErrorOf([&] { o.Validate(); }).find("resize_cameras = \"bad\""), std::string::npos);
}

TEST(RigImport, OptionsAreValidatedAndAMissingFileIsNamed) {
  RigImportOptions o;
  o.toml_length_unit_m = 0;
  EXPECT_NE(ErrorOf([&] { o.Validate(); }).find("RigImportOptions.toml_length_unit_m = 0"), std::string::npos);
  o = RigImportOptions();
  o.rotation_tolerance = 0.5;
  EXPECT_NE(ErrorOf([&] { ParseImportedRig(TomlCam().Text(), "c.toml", o); }).find("rotation_tolerance = 0.5"),
            std::string::npos);
  const std::filesystem::path missing = test::TempDir("missing") / "none.toml";
  EXPECT_NE(ErrorOf([&] { ImportRig(missing); }).find(missing.string() + ": cannot read the rig file"), std::string::npos);
  // A format given explicitly wins over the name.
  EXPECT_NE(ErrorOf([] { ParseImportedRig(TomlCam().Text(), "c.toml", Format(RigFileFormat::kQualisysQca)); })
                .find("XML syntax error"),
            std::string::npos);
}

// ---------------------------------------------------------------------------------------------------
// The tool.

TEST(RigImport, ToolWritesNothingOnBadInputAndKeepsAnExistingRig) {
  const std::filesystem::path dir = test::TempDir("tool");
  TomlCam bad;
  bad.fisheye = "fisheye = true";
  test::WriteBytes(dir / "bad.toml", bad.Text());
  const std::filesystem::path out = dir / "rig.yaml";
  ASSERT_EQ(test::RunTool("legtrack-calibrate", "import --from " + (dir / "bad.toml").string() + " --out " + out.string(),
                          dir / "err.txt"),
            2);
  EXPECT_NE(test::ReadBytes(dir / "err.txt").find("bad.toml:8:11: camera 'left': a fisheye camera"), std::string::npos)
      << test::ReadBytes(dir / "err.txt");
  EXPECT_FALSE(std::filesystem::exists(out));
  test::WriteBytes(dir / "good.toml", TomlCam().Text());
  ASSERT_EQ(test::RunTool("legtrack-calibrate", "import --from " + (dir / "good.toml").string() + " --out " + out.string(),
                          dir / "err.txt"),
            0)
      << test::ReadBytes(dir / "err.txt");
  const std::string written = test::ReadBytes(out);
  ASSERT_EQ(test::RunTool("legtrack-calibrate", "import --from " + (dir / "bad.toml").string() + " --out " + out.string(),
                          dir / "err.txt"),
            2);
  EXPECT_EQ(test::ReadBytes(out), written);
  EXPECT_EQ(test::RunTool("legtrack-calibrate",
                          "import --from " + (dir / "good.toml").string() + " --format qualisys_qca --out " + out.string(),
                          dir / "err.txt"),
            2);
  EXPECT_EQ(test::ReadBytes(out), written);
  EXPECT_EQ(test::RunTool("legtrack-calibrate", "import --from " + (dir / "good.toml").string() + " --out " + dir.string(),
                          dir / "err.txt"),
            2);  // --out is a folder
}

// ---------------------------------------------------------------------------------------------------
// The shared Pose2Sim demo.

std::filesystem::path DemoDir() {
  test::ExpectLabel({"real_data"}, "reads the shared data");
  const auto root = SharedDataDir();
  return root ? *root / "video" / "pose2sim_balancing" : std::filesystem::path();
}
#define LEGTRACK_REQUIRE_DEMO_DIR(var)                                                       \
  const std::filesystem::path var = DemoDir();                                               \
  if (var.empty() || !std::filesystem::is_directory(var / "calibration")) {                  \
    GTEST_SKIP() << "shared data not found: video/pose2sim_balancing below " << SharedDataDirSearched(); \
  }

double AngleDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return LogSO3(a * b.transpose()).norm() * 180.0 / M_PI;
}

TEST(RigImportReal, QualisysFileAgreesWithPose2SimsConversionOfIt) {
  LEGTRACK_REQUIRE_DEMO_DIR(demo);
  RigImportOptions as_pose2sim;
  as_pose2sim.qca_distortion_as_pose2sim = true;
  const Rig qca = ImportRig(demo / "calibration/Calib.qca.txt", as_pose2sim);
  const Rig toml = ImportRig(demo / "calibration/Calib_qualisys.toml");
  ASSERT_EQ(qca.cameras.size(), 4u);
  ASSERT_EQ(toml.cameras.size(), 4u);
  for (size_t i = 0; i < 4; ++i) {
    const Camera& a = qca.cameras[i];
    const Camera& b = toml.cameras[i];
    SCOPED_TRACE(a.name + " / " + b.name);
    EXPECT_EQ(a.width, 1088);
    EXPECT_EQ(a.height, 1920);
    EXPECT_EQ(b.width, a.width);
    EXPECT_EQ(b.height, a.height);
    EXPECT_EQ(a.fx, b.fx);
    EXPECT_EQ(a.fy, b.fy);
    EXPECT_EQ(a.cx, b.cx);
    EXPECT_EQ(a.cy, b.cy);
    for (int k = 0; k < 5; ++k) EXPECT_DOUBLE_EQ(a.distortion.ToVector()(k), b.distortion.ToVector()(k));
    const double centre_mm = 1000 * (a.CentreInWorld() - b.CentreInWorld()).norm();
    const double angle_deg = AngleDeg(a.cam_from_world.rotation, b.cam_from_world.rotation);
    std::printf("%s: centres %.2g mm apart, rotations %.2g deg\n", a.name.c_str(), centre_mm, angle_deg);
    EXPECT_LT(centre_mm, 1e-6);  // measured 1e-12 mm and 3e-14 degrees: the same conversion
    EXPECT_LT(angle_deg, 1e-9);
  }
  const Rig undivided = ImportRig(demo / "calibration/Calib.qca.txt");
  EXPECT_EQ(undivided.cameras[0].distortion.k1, -0.046183);  // the file's value
}

TEST(RigImportReal, SceneCalibrationIsWhereSourcesSaysFromTheQualisysOne) {
  LEGTRACK_REQUIRE_DEMO_DIR(demo);
  const Rig qca = ImportRig(demo / "calibration/Calib.qca.txt");
  const Rig scene = ImportRig(demo / "calibration/Calib_scene.toml");
  ASSERT_EQ(scene.cameras.size(), 4u);
  for (size_t i = 0; i < 4; ++i) {
    SCOPED_TRACE(scene.cameras[i].name);
    const double centre_m = (qca.cameras[i].CentreInWorld() - scene.cameras[i].CentreInWorld()).norm();
    const double angle_deg = AngleDeg(qca.cameras[i].cam_from_world.rotation, scene.cameras[i].cam_from_world.rotation);
    std::printf("%s: centres %.1f cm apart, rotations %.2f deg\n", scene.cameras[i].name.c_str(), 100 * centre_m,
                angle_deg);
    // SOURCES.md's "5-14 cm and 0.9-2.7 degrees", as rounded there.
    EXPECT_GE(centre_m, 0.045);
    EXPECT_LT(centre_m, 0.145);
    EXPECT_GE(angle_deg, 0.85);
    EXPECT_LT(angle_deg, 2.75);
  }
}

TEST(RigImportReal, ReferenceKeypointsProjectInsideEveryImageInEveryFrame) {
  LEGTRACK_REQUIRE_DEMO_DIR(demo);
  TrcReadOptions read;
  read.up_axis = UpAxis::kZ;  // unrotated: the file's (X, Y, Z), mapped below as SOURCES.md says
  const MarkerRecording trc = ReadTrc(demo / "reference/pose-3d/S00_P00_T01_BalancingTrial_0-100.trc", read);
  ASSERT_EQ(trc.NumFrames(), 100);
  for (const char* file : {"Calib.qca.txt", "Calib_qualisys.toml", "Calib_scene.toml"}) {
    const Rig rig = ImportRig(demo / "calibration" / file);
    int projected = 0;
    for (const Camera& c : rig.cameras) {
      for (int f = 0; f < trc.NumFrames(); ++f) {
        for (int m = 0; m < trc.NumMarkers(); ++m) {
          if (!trc.IsValid(f, m)) continue;
          const Eigen::Vector3d p = trc.Position(f, m);
          const Eigen::Vector3d world(p.z(), p.x(), p.y());  // Y up: world (X, Y, Z) = TRC (Z, X, Y)
          Eigen::Vector2d pixel;
          ASSERT_TRUE(c.Project(world, &pixel)) << file << " " << c.name << " frame " << f << " " << trc.marker_names()[m];
          ASSERT_TRUE(c.InImage(pixel)) << file << " " << c.name << " frame " << f << " " << trc.marker_names()[m]
                                        << " at " << pixel.transpose();
          ++projected;
        }
      }
    }
    EXPECT_GE(projected, 4 * 100 * 21 * 9 / 10) << file;
  }
  // The check has teeth: the transposed Qualisys rotation (the other direction) puts them elsewhere.
  Rig wrong = ImportRig(demo / "calibration/Calib.qca.txt");
  for (Camera& c : wrong.cameras) {
    const Eigen::Vector3d centre = c.CentreInWorld();
    const Eigen::Matrix3d F = Eigen::Vector3d(1, -1, -1).asDiagonal();
    c.cam_from_world.rotation = F * (F * c.cam_from_world.rotation).transpose();
    c.cam_from_world.translation = -c.cam_from_world.rotation * centre;
    int inside = 0;
    for (int f = 0; f < trc.NumFrames(); ++f) {
      const Eigen::Vector3d p = trc.Position(f, 0);
      Eigen::Vector2d pixel;
      inside += c.Project(Eigen::Vector3d(p.z(), p.x(), p.y()), &pixel) && c.InImage(pixel);
    }
    EXPECT_EQ(inside, 0) << c.name;
  }
}

// Pose2Sim's demo triangulates its keypoints with the Qualisys calibration (its Config.toml:
// calibration_type 'convert', convert_from 'qualisys'), while bench/track_pose2sim.sh tracks with
// Calib_scene.toml (it reprojects the keypoints better). The two put the same image points 3-4.5 cm
// apart at the subject's legs: the keypoints projected through Calib_qualisys.toml and triangulated
// again through Calib_scene.toml (the points the tracked run's world would give them) move by that
// much, in one direction for all of them. That is the tracked run's mean offset from the raw
// keypoints (docs/VALIDATION.md, "Tracking real footage": knee and ankle centres 4.4-5.2 cm from the
// raw keypoints, 3.2-4.7 cm from the moved ones).
TEST(RigImportReal, TheReferenceKeypointsMoveCentimetresBetweenTheTwoCalibrationsWorlds) {
  LEGTRACK_REQUIRE_DEMO_DIR(demo);
  TrcReadOptions read;
  read.up_axis = UpAxis::kZ;
  const MarkerRecording trc =
      ReadTrc(demo / "reference/pose-3d/S00_P00_T01_BalancingTrial_0-100_filt_butterworth.trc", read);
  const Rig qualisys = ImportRig(demo / "calibration/Calib_qualisys.toml");
  const Rig scene = ImportRig(demo / "calibration/Calib_scene.toml");
  ASSERT_EQ(qualisys.cameras.size(), scene.cameras.size());
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  int n = 0;
  for (int f = 0; f < trc.NumFrames(); f += 10) {
    for (const char* name : {"RKnee", "RAnkle", "LKnee", "LAnkle"}) {
      const Eigen::Vector3d p = trc.Position(f, trc.RequireMarker(name));
      const Eigen::Vector3d world(p.z(), p.x(), p.y());
      std::vector<const Camera*> cameras;
      std::vector<Eigen::Vector2d> pixels;
      for (size_t c = 0; c < qualisys.cameras.size(); ++c) {
        Eigen::Vector2d pixel;
        ASSERT_TRUE(qualisys.cameras[c].Project(world, &pixel));
        cameras.push_back(&scene.cameras[c]);
        pixels.push_back(pixel);
      }
      Eigen::Vector3d moved;
      ASSERT_TRUE(TriangulatePoint(cameras, pixels, &moved));
      const Eigen::Vector3d d = moved - world;
      SCOPED_TRACE(std::string(name) + " frame " + std::to_string(f));
      EXPECT_GT(d.norm(), 0.025);
      EXPECT_LT(d.norm(), 0.05);
      sum += d;
      ++n;
    }
  }
  const Eigen::Vector3d mean = sum / n;
  std::printf("keypoints moved from Calib_qualisys's world to Calib_scene's: mean (%.1f, %.1f, %.1f) cm\n",
              100 * mean.x(), 100 * mean.y(), 100 * mean.z());
  // One direction for all: the mean is nearly as long as the typical move (a frame difference, not
  // scatter).
  EXPECT_GT(mean.norm(), 0.025);
}

TEST(RigImportReal, ToolImportsPose2SimsTomlAndTheRigReadsBack) {
  LEGTRACK_REQUIRE_DEMO_DIR(demo);
  const std::filesystem::path out = test::OutputPath("rig.yaml");
  const std::filesystem::path from = demo / "calibration/Calib_qualisys.toml";
  ASSERT_EQ(test::RunTool("legtrack-calibrate", "import --from " + from.string() + " --out " + out.string(),
                          out.parent_path() / "err.txt"),
            0)
      << test::ReadBytes(out.parent_path() / "err.txt");
  const Rig back = ReadRig(out);
  const Rig direct = ImportRig(from);
  EXPECT_EQ(back.CameraNames(), (std::vector<std::string>{"cam_01", "cam_02", "cam_03", "cam_04"}));
  for (size_t i = 0; i < back.cameras.size(); ++i) {
    EXPECT_EQ(back.cameras[i].IntrinsicsVector(), direct.cameras[i].IntrinsicsVector());
    EXPECT_EQ(back.cameras[i].cam_from_world.rotation, direct.cameras[i].cam_from_world.rotation);
    EXPECT_EQ(back.cameras[i].width, 1088);
  }
  EXPECT_EQ(back.world.kind, WorldFrameKind::kFloor);
  EXPECT_NE(back.world.description.find("Calib_qualisys.toml"), std::string::npos);
}

TEST(RigImportReal, ToolLetterboxesTheNarrowVideosOfTheSceneCalibration) {
  LEGTRACK_REQUIRE_DEMO_DIR(demo);
  // cam01 and cam02 are 1080x1920 videos of the 1088x1920 calibrated image (SOURCES.md): scaled by
  // 1080/1088 and padded with 7 rows above and below.
  const std::filesystem::path out = test::OutputPath("rig.yaml");
  const std::filesystem::path from = demo / "calibration/Calib_scene.toml";
  const std::filesystem::path err = out.parent_path() / "err.txt";
  ASSERT_EQ(test::RunTool("legtrack-calibrate", "import --from " + from.string() + " --out " + out.string() +
                                                    " --resize-camera int_cam01_img=1080x1920:letterbox"
                                                    " --resize-camera int_cam02_img=1080x1920:letterbox",
                          err),
            0)
      << test::ReadBytes(err);
  const Rig back = ReadRig(out);
  const Rig direct = ImportRig(from);
  ASSERT_EQ(back.cameras.size(), 4u);
  const double s = 1080.0 / 1088.0;
  for (size_t i = 0; i < 4; ++i) {
    const Camera& a = direct.cameras[i];
    const Camera& b = back.cameras[i];
    SCOPED_TRACE(b.name);
    const bool resized = i < 2;
    EXPECT_EQ(b.width, resized ? 1080 : 1088);
    EXPECT_EQ(b.height, 1920);
    EXPECT_DOUBLE_EQ(b.fx, resized ? s * a.fx : a.fx);
    EXPECT_DOUBLE_EQ(b.fy, resized ? s * a.fy : a.fy);
    EXPECT_DOUBLE_EQ(b.cx, resized ? s * (a.cx + 0.5) - 0.5 : a.cx);
    EXPECT_DOUBLE_EQ(b.cy, resized ? s * (a.cy + 0.5) - 0.5 + 7 : a.cy);
    EXPECT_EQ(b.distortion.ToVector(), a.distortion.ToVector());
  }
  EXPECT_NE(back.world.description.find("int_cam02_img letterboxed from 1088x1920 to 1080x1920"), std::string::npos)
      << back.world.description;
  EXPECT_NE(test::ReadBytes(err).find("int_cam01_img letterboxed"), std::string::npos) << test::ReadBytes(err);
}

}  // namespace
}  // namespace legtrack
