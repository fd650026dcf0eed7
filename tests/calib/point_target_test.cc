// Chessboard and ChArUco targets: generators, target YAML, detection on the printed faces (pixel
// convention), detection files, and the calibration over identified points (synthetic truth).
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <random>

#include "calib/calibration.h"
#include "calib/detections.h"
#include "calib/point_detector.h"
#include "calib/point_target.h"
#include "calib/target.h"
#include "calib/target_generator.h"
#include "calib/target_quads.h"
#include "core/camera.h"
#include "render/textured_scene.h"
#include "core/error.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

using ::legtrack::test::ErrorOf;
using ::legtrack::test::TempDir;

// Pixel (OpenCV convention) of a board point in its own printed face image: pixel u covers the
// sheet's [u, u + 1) * pixel_size, so its centre is at (u + 0.5) * pixel_size.
Eigen::Vector2d FacePixel(const PrintedFace& face, const Eigen::Vector3d& point) {
  const double pixel = 0.0254 / face.dpi;
  const Eigen::Vector3d d = point - face.origin;
  return Eigen::Vector2d(d.dot(face.x_axis) / pixel - 0.5, d.dot(face.y_axis) / pixel - 0.5);
}

TEST(PointTarget, ChessboardGeneratorGivesOpenCvOrderedCorners) {
  ChessboardTargetOptions o;  // 9 x 6 inner corners, 25 mm
  const Target t = MakeChessboardTarget(o, 300);
  ASSERT_TRUE(t.IsPointTarget());
  EXPECT_EQ(t.kind, "chessboard");
  EXPECT_TRUE(t.tags.empty());
  ASSERT_EQ(t.points.size(), 54u);
  EXPECT_EQ(t.board->squares_x, 10);
  EXPECT_EQ(t.board->squares_y, 7);
  // Row by row, 9 per row (OpenCV patternSize (9, 6)).
  EXPECT_EQ(t.points[0].position, Eigen::Vector3d(0.025, 0.025, 0));
  EXPECT_EQ(t.points[8].position, Eigen::Vector3d(9 * 0.025, 0.025, 0));
  EXPECT_EQ(t.points[9].position, Eigen::Vector3d(0.025, 0.05, 0));
  EXPECT_EQ(t.points[53].id, 53);
  ASSERT_EQ(t.faces.size(), 1u);
  EXPECT_NEAR(t.faces[0].size_m.x(), 0.25 + 0.02, 0.0254 / 300);
  EXPECT_NEAR(t.faces[0].size_m.y(), 0.175 + 0.02, 0.0254 / 300);
}

TEST(PointTarget, YamlRoundTripAndListedPointsMustMatchTheBoard) {
  const auto dir = TempDir("yaml");
  for (const Target& t : {MakeChessboardTarget({}, 100), MakeCharucoTarget({}, 100)}) {
    WriteTarget(dir / "t.yaml", t);
    EXPECT_EQ(ReadTarget(dir / "t.yaml"), t) << t.kind;
  }
  // A listed point that disagrees with the board: named with its line.
  std::ofstream(dir / "bad.yaml") << "kind: chessboard\nboard: {squares: [4, 3], square_size: 0.03}\npoints:\n"
                                     "  - {id: 0, face: front, position: [0.03, 0.03, 0]}\n"
                                     "  - {id: 1, face: front, position: [0.06, 0.031, 0]}\n"
                                     "  - {id: 2, face: front, position: [0.09, 0.03, 0]}\n"
                                     "  - {id: 3, face: front, position: [0.03, 0.06, 0]}\n"
                                     "  - {id: 4, face: front, position: [0.06, 0.06, 0]}\n"
                                     "  - {id: 5, face: front, position: [0.09, 0.06, 0]}\n";
  const std::string e = ErrorOf([&] { ReadTarget(dir / "bad.yaml"); });
  EXPECT_NE(e.find("bad.yaml:5"), std::string::npos) << e;
  EXPECT_NE(e.find("point 1 does not match"), std::string::npos) << e;
  std::filesystem::remove_all(dir);
}

TEST(PointTarget, WrongDictionaryIsAClearInputError) {
  const auto dir = TempDir("dict");
  std::ofstream(dir / "t.yaml") << "kind: charuco\nboard:\n  squares: [5, 7]\n  square_size: 0.04\n"
                                   "  marker_size: 0.02\n  dictionary: DICT_6X6_25\n";
  const std::string e = ErrorOf([&] { ReadTarget(dir / "t.yaml"); });
  EXPECT_NE(e.find("t.yaml:6"), std::string::npos) << e;
  EXPECT_NE(e.find("unknown ArUco dictionary 'DICT_6X6_25'"), std::string::npos) << e;
  EXPECT_NE(e.find("DICT_6X6_250"), std::string::npos) << e;  // the known names are listed

  CharucoTargetOptions o;
  o.dictionary = "6x6";
  EXPECT_NE(ErrorOf([&] { MakeCharucoTarget(o); }).find("unknown ArUco dictionary '6x6'"), std::string::npos);
  // A dictionary too small for the board: 12 x 12 squares need 72 markers, DICT_4X4_50 has 50.
  o.dictionary = "DICT_4X4_50";
  o.squares_x = o.squares_y = 12;
  const std::string small = ErrorOf([&] { MakeCharucoTarget(o); });
  EXPECT_NE(small.find("DICT_4X4_50 has 50 markers, the board needs 72"), std::string::npos) << small;
  // Marker larger than its square.
  o = CharucoTargetOptions{};
  o.marker_size = 0.05;
  EXPECT_NE(ErrorOf([&] { MakeCharucoTarget(o); }).find("marker_size"), std::string::npos);
  std::filesystem::remove_all(dir);
}

// Gaussian blur (sigma 1 px, like a sharp camera's point spread): on the unblurred print, whose
// edges are one pixel wide, cornerSubPix has a position-dependent error of up to ~0.1 px (zero mean).
ImageU8 Blur(const ImageU8& in) {
  const int r = 4;
  std::vector<double> k(2 * r + 1);
  double sum = 0;
  for (int i = -r; i <= r; ++i) sum += k[i + r] = std::exp(-0.5 * i * i);
  for (double& x : k) x /= sum;
  std::vector<double> rows(in.data.size());
  for (int y = 0; y < in.height; ++y) {
    for (int x = 0; x < in.width; ++x) {
      double a = 0;
      for (int i = -r; i <= r; ++i) a += k[i + r] * in.At(std::clamp(x + i, 0, in.width - 1), y);
      rows[static_cast<size_t>(y) * in.width + x] = a;
    }
  }
  ImageU8 out(in.width, in.height);
  for (int y = 0; y < in.height; ++y) {
    for (int x = 0; x < in.width; ++x) {
      double a = 0;
      for (int i = -r; i <= r; ++i) a += k[i + r] * rows[static_cast<size_t>(std::clamp(y + i, 0, in.height - 1)) * in.width + x];
      out.At(x, y) = static_cast<uint8_t>(std::lround(a));
    }
  }
  return out;
}

struct FaceErrors {
  size_t found = 0;
  double worst = 0;                                 // pixels
  Eigen::Vector2d bias = Eigen::Vector2d::Zero();   // mean error: a convention error shows here
};

// Detects the board in its own (blurred) printed face, upright or turned by half a turn, and
// compares every point with where the print puts it: ids must name the right corners.
FaceErrors FaceError(const Target& t, const PointDetectorOptions& options, bool half_turn = false) {
  ImageU8 image = Blur(RenderFaceImage(t, t.faces[0]));
  if (half_turn) std::reverse(image.data.begin(), image.data.end());  // (x, y) -> (w-1-x, h-1-y)
  const std::vector<PointDetection> points = PointDetector(t, options).Detect(image);
  FaceErrors e;
  e.found = points.size();
  const int n = static_cast<int>(t.points.size());
  for (const PointDetection& p : points) {
    EXPECT_GE(p.id, 0);
    EXPECT_LT(p.id, n);
    Eigen::Vector2d truth = FacePixel(t.faces[0], t.points[p.id].position);
    if (half_turn) truth = Eigen::Vector2d(image.width - 1, image.height - 1) - truth;
    const Eigen::Vector2d d = p.pixel - truth;
    e.worst = std::max(e.worst, d.norm());
    e.bias += d / static_cast<double>(points.size());
  }
  return e;
}

TEST(PointDetector, ChessboardCornersOnThePrintAtThePixelConvention) {
  ChessboardTargetOptions o;
  o.margin = 0.0137;  // corners at sub-pixel positions of the print
  const Target t = MakeChessboardTarget(o, 40);  // ~39 px squares
  for (ChessboardMethod method : {ChessboardMethod::kClassic, ChessboardMethod::kSectorBased}) {
    for (bool half_turn : {false, true}) {
      PointDetectorOptions options;
      options.chessboard_method = method;
      const FaceErrors e = FaceError(t, options, half_turn);
      const std::string what = ChessboardMethodToString(method) + (half_turn ? " half turn" : " upright");
      EXPECT_EQ(e.found, 54u) << what;
      // Measured: worst 0.045 px, mean (0.001, 0.002) px. A numbering from the wrong end would be
      // off by the board's size.
      EXPECT_LT(e.worst, 0.08) << what;
      EXPECT_LT(e.bias.cwiseAbs().maxCoeff(), 0.01) << what << " " << e.bias.transpose();
    }
  }
}

TEST(PointDetector, CharucoCornersOnThePrintAtThePixelConvention) {
  CharucoTargetOptions o;  // the OpenCV tutorial's board: 5 x 7, 40 / 20 mm, DICT_6X6_250
  o.margin = 0.0117;
  const Target t = MakeCharucoTarget(o, 60);  // ~94 px squares
  const FaceErrors e = FaceError(t, PointDetectorOptions{});
  EXPECT_EQ(e.found, 24u);
  const FaceErrors turned = FaceError(t, PointDetectorOptions{}, true);
  EXPECT_EQ(turned.found, 24u);
  EXPECT_LT(turned.worst, 0.08);
  // OpenCV 4.6's interpolateCornersCharuco alone is 0.5 px off in x and y (0.71 px); the saddle
  // refinement brings it to the convention. Measured: worst 0.035 px, mean < 0.001 px.
  EXPECT_LT(e.worst, 0.08);
  EXPECT_LT(e.bias.cwiseAbs().maxCoeff(), 0.01) << e.bias.transpose();
}

// Oblique views through an ideal pinhole (render/textured_scene.h on the printed pattern,
// calib/target_quads.h): the detected corners land where the camera projects the target's points.
TEST(PointDetector, ObliqueSyntheticViewsMatchTheProjectedPoints) {
  for (const Target& t : {MakeChessboardTarget({}, 100), MakeCharucoTarget({}, 100)}) {
    Camera view;
    view.name = "view";
    view.width = 800;
    view.height = 600;
    view.fx = view.fy = 800;
    view.cx = 399.5;
    view.cy = 299.5;
    const Eigen::Vector3d centre = t.kind == "chessboard" ? Eigen::Vector3d(0.125, 0.0875, 0) : Eigen::Vector3d(0.1, 0.14, 0);
    const Eigen::Matrix3d r = (Eigen::AngleAxisd(0.5, Eigen::Vector3d(1, 0.4, 0).normalized()) *
                               Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()))
                                  .toRotationMatrix();
    view.cam_from_world = Rigid3d(r, Eigen::Vector3d(0.02, -0.01, 0.55) - r * centre);  // the target's frame
    TargetQuadOptions print;  // black 20, white 230 on a background of 110
    print.black = 20;
    print.white = 230;
    TexturedScene scene;
    scene.quads = TargetQuads(t, Rigid3d(), print);
    scene.floor.enabled = false;
    scene.background = {110 / 255.0, 110 / 255.0, 110 / 255.0};
    const ImageU8 image = Blur(RenderTexturedScene(view, scene));
    const std::vector<PointDetection> points = PointDetector(t, {}).Detect(image);
    ASSERT_EQ(points.size(), t.points.size()) << t.kind;
    double worst = 0;
    for (const PointDetection& p : points) {
      Eigen::Vector2d truth;
      ASSERT_TRUE(view.Project(t.points[p.id].position, &truth));
      worst = std::max(worst, (p.pixel - truth).norm());
    }
    EXPECT_LT(worst, 0.1) << t.kind;
  }
}

TEST(PointDetector, BoardNotFoundGivesNoPoints) {
  const Target chess = MakeChessboardTarget({}, 40);
  const Target charuco = MakeCharucoTarget({}, 60);
  // Each detector on the other board's print, and on a blank image.
  EXPECT_TRUE(PointDetector(chess, {}).Detect(RenderFaceImage(charuco, charuco.faces[0])).empty());
  EXPECT_TRUE(PointDetector(charuco, {}).Detect(RenderFaceImage(chess, chess.faces[0])).empty());
  EXPECT_TRUE(PointDetector(chess, {}).Detect(ImageU8(320, 240, 1, 200)).empty());
  // Another 9 x 6 chessboard is not "found" as an 8 x 6 one.
  ChessboardTargetOptions other;
  other.inner_corners_x = 8;
  EXPECT_TRUE(PointDetector(MakeChessboardTarget(other, 40), {}).Detect(RenderFaceImage(chess, chess.faces[0])).empty());
}

TEST(PointDetections, FileRoundTrip) {
  const auto dir = TempDir("det");
  Detections d;
  d.point_target = "charuco";
  d.detector_key = "k";
  CameraDetections cam;
  cam.name = "cam0";
  cam.image_width = 640;
  cam.image_height = 480;
  FrameDetections f;
  f.frame = "img_00";
  f.image = "cam0/img_00.jpg";
  f.points = {{0, Eigen::Vector2d(10.25, 20.5)}, {7, Eigen::Vector2d(1.0 / 3, 479.125)}};
  cam.frames.push_back(f);
  f.frame = "img_01";  // board not found: kept without points
  f.points.clear();
  cam.frames.push_back(f);
  d.cameras.push_back(cam);
  WriteDetections(dir, d);
  EXPECT_EQ(ReadDetections(dir), d);
  EXPECT_EQ(d.NumPoints(), 2);
  const std::string csv = ::legtrack::test::ReadBytes(dir / "detections.csv");
  EXPECT_EQ(csv.substr(0, csv.find('\n')), "camera,frame,point_id,x,y");
  std::filesystem::remove_all(dir);
}

// Synthetic truth: a chessboard seen by one distorted camera from 12 poses, corners with 0.1 px
// noise. The calibration over identified points recovers the intrinsics (the generalisation of the
// tag path: one face, no ids from the detector, 4 x min_face_tags points per view).
TEST(PointCalibration, RecoversIntrinsicsFromSyntheticChessboardViews) {
  ChessboardTargetOptions o;
  o.inner_corners_x = 9;
  o.inner_corners_y = 6;
  o.square_size = 0.03;
  const Target t = MakeChessboardTarget(o, 50);
  Camera truth;
  truth.name = "cam0";
  truth.width = 1280;
  truth.height = 1024;
  truth.fx = 1100;
  truth.fy = 1102;
  truth.cx = 645.3;
  truth.cy = 508.7;
  truth.distortion.k1 = -0.21;
  truth.distortion.k2 = 0.07;
  truth.distortion.p1 = 0.0007;
  truth.distortion.p2 = -0.0004;
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, 0.1);
  std::uniform_real_distribution<double> u(-1, 1);
  Detections d;
  d.point_target = "chessboard";
  CameraDetections cam;
  cam.name = truth.name;
  cam.image_width = truth.width;
  cam.image_height = truth.height;
  const Eigen::Vector3d centre(0.15, 0.105, 0);
  for (int view = 0; view < 12; ++view) {
    // Board tilted up to ~35 degrees, 0.45-0.75 m away, spread over the image.
    const Eigen::Vector3d axis = Eigen::Vector3d(u(rng), u(rng), 0.2 * u(rng)).normalized();
    const Eigen::Matrix3d r = Eigen::AngleAxisd(0.6 * std::abs(u(rng)) + 0.15, axis).toRotationMatrix();
    const Eigen::Vector3d where(0.12 * u(rng), 0.1 * u(rng), 0.6 + 0.15 * u(rng));
    Camera c = truth;
    c.cam_from_world = Rigid3d(r, where - r * centre);  // world = target frame of this view
    FrameDetections f;
    f.frame = "v" + std::to_string(10 + view);
    for (const TargetPoint& p : t.points) {
      Eigen::Vector2d pixel;
      ASSERT_TRUE(c.Project(p.position, &pixel));
      ASSERT_TRUE(c.InImage(pixel, 0)) << f.frame;
      f.points.push_back({p.id, pixel + Eigen::Vector2d(noise(rng), noise(rng))});
    }
    cam.frames.push_back(f);
  }
  d.cameras.push_back(cam);
  CalibrationOptions options;
  options.compute_covariance = true;
  const CalibrationResult result = Calibrate(t, d, options);
  ASSERT_TRUE(result.summary.IsSolutionUsable()) << result.summary.BriefReport();
  const Camera& got = result.rig.cameras[0];
  EXPECT_LT(std::abs(got.fx / truth.fx - 1), 0.002) << got.fx;
  EXPECT_LT(std::abs(got.fy / truth.fy - 1), 0.002) << got.fy;
  EXPECT_LT(std::abs(got.cx - truth.cx), 1.5) << got.cx;
  EXPECT_LT(std::abs(got.cy - truth.cy), 1.5) << got.cy;
  EXPECT_NEAR(got.distortion.k1, truth.distortion.k1, 0.01);
  // RMS at the noise level (0.1 px per coordinate -> 0.141 px per point, less the fitted dofs).
  EXPECT_LT(result.summary.rms_px, 0.15);
  EXPECT_GT(result.summary.rms_px, 0.11);
  EXPECT_EQ(result.summary.num_observations, 12 * 54);
  // The reports name points: corner -1, the point id.
  ASSERT_FALSE(result.observations.empty());
  EXPECT_EQ(result.observations[0].corner, -1);
  ASSERT_EQ(result.uncertainty.size(), 1u);
  EXPECT_TRUE(result.uncertainty[0].valid);
  EXPECT_LT(std::abs(got.fx - truth.fx), 4 * result.uncertainty[0].fx_px + 1e-9);
}

TEST(PointCalibration, DuplicatePointInOneImageIsAnInputError) {
  const Target t = MakeChessboardTarget({}, 50);
  Detections d;
  d.point_target = "chessboard";
  CameraDetections cam;
  cam.name = "c";
  cam.image_width = 640;
  cam.image_height = 480;
  FrameDetections f;
  f.frame = "f1";
  f.points = {{3, Eigen::Vector2d(1, 2)}, {3, Eigen::Vector2d(3, 4)}};
  cam.frames.push_back(f);
  d.cameras.push_back(cam);
  const std::string e = ErrorOf([&] { Calibrate(t, d, CalibrationOptions{}); });
  EXPECT_NE(e.find("point id 3 detected twice"), std::string::npos) << e;
  EXPECT_NE(e.find("frame 'f1'"), std::string::npos) << e;
}

}  // namespace
}  // namespace legtrack
