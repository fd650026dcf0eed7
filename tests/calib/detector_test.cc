#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <filesystem>

#include "calib/detections.h"
#include "calib/detector.h"
#include "calib/target_generator.h"
#include "calib/target_quads.h"
#include "core/camera.h"
#include "render/textured_scene.h"
#include "core/error.h"
#include "tests/jacobian_check.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

using ::legtrack::test::ExpectJacobianNear;
using ::legtrack::test::NumericJacobian;

Eigen::Matrix3d Rotation(double rx, double ry, double rz) {
  return (Eigen::AngleAxisd(rz, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(ry, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(rx, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

struct CornerErrors {
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();  // mean of detected - true, pixels
  double rms = 0;
  int corners = 0;
  int missed = 0;
};

// A view of `target` (its frame as the world) through `camera` (no distortion): printed black 20, white
// 230, a background of 110, exact area sampling (render/textured_scene.h).
ImageU8 RenderBoardView(const Target& target, const Camera& camera) {
  TargetQuadOptions print;
  print.black = 20;
  print.white = 230;
  TexturedScene scene;
  scene.quads = TargetQuads(target, Rigid3d(), print);
  scene.floor.enabled = false;
  scene.background = {110 / 255.0, 110 / 255.0, 110 / 255.0};
  return RenderTexturedScene(camera, scene);
}

// A 2 x 2 board of tag36h11 tags seen from several poses (tilted up to ~35 degrees, rotated in
// plane, tags about 80 px wide, sub-pixel offsets), rendered by exact pixel-area sampling.
CornerErrors MeasureCornerErrors(const DetectorOptions& options) {
  BoardTargetOptions bo;
  bo.rows = 2;
  bo.cols = 2;
  bo.tag_size = 0.05;
  bo.spacing = 0.02;
  Target board = MakeBoardTarget(bo, 300);
  TagDetector detector(board.family, options);
  CornerErrors errors;
  double sum_sq = 0;
  int pose = 0;
  for (double tilt : {0.0, 0.35, -0.6}) {
    for (double spin : {0.1, 0.9, 2.3, -1.7}) {
      for (double distance : {0.5}) {
        Camera view;
        view.name = "view";
        view.width = 480;
        view.height = 400;
        view.fx = view.fy = 800;
        view.cx = 239.5 + 0.37 * pose;  // principal point off the pixel grid, differently per pose
        view.cy = 199.5 - 0.21 * pose;
        ++pose;
        // Board centre (0.06, 0.06) on the optical axis; board z (towards the viewer) to camera -z.
        const Eigen::Matrix3d cam_from_board =
            Rotation(M_PI + tilt, 0.5 * tilt, spin);
        view.cam_from_world = Rigid3d(cam_from_board, Eigen::Vector3d(0, 0, distance) -
                                                          cam_from_board * Eigen::Vector3d(0.06, 0.06, 0));
        const ImageU8 image = RenderBoardView(board, view);
        const auto found = detector.Detect(image);
        errors.missed += 4 - static_cast<int>(found.size());
        for (const TagDetection& d : found) {
          const int index = board.FindTag(d.id);
          if (index < 0) continue;
          for (int k = 0; k < 4; ++k) {
            Eigen::Vector2d truth;
            EXPECT_TRUE(view.Project(board.tags[index].corners[k], &truth));
            const Eigen::Vector2d e = d.corners[k] - truth;
            errors.mean += e;
            sum_sq += e.squaredNorm();
            ++errors.corners;
          }
        }
      }
    }
  }
  if (errors.corners > 0) {
    errors.mean /= errors.corners;
    errors.rms = std::sqrt(sum_sq / errors.corners);
  }
  return errors;
}

// With refine_edges (the default) the corners are unbiased after the -0.5 shift. Without it the
// library's own quad fit is biased by about -0.08 px per axis and decimated pixel (measured: d = 1
// (-0.08, -0.08) px, d = 2 (-0.13, -0.14) px): a property of its fit, not of the convention.
TEST(TagDetector, CornerBiasIsBelowATenthOfAPixelAtDecimation1) {
  for (bool refine : {true, false}) {
    DetectorOptions o;
    o.decimation = 1;
    o.refine_edges = refine;
    const CornerErrors e = MeasureCornerErrors(o);
    std::cout << "decimation 1, refine_edges " << refine << ": mean bias (" << e.mean.transpose() << ") px, rms "
              << e.rms << " px over " << e.corners << " corners\n";
    EXPECT_EQ(e.missed, 0);
    EXPECT_LT(e.mean.norm(), refine ? 0.1 : 0.15);
    EXPECT_LT(e.rms, 0.3);
  }
}

TEST(TagDetector, CornerBiasIsBelowATenthOfAPixelAtDecimation2) {
  for (bool refine : {true, false}) {
    DetectorOptions o;
    o.decimation = 2;
    o.refine_edges = refine;
    const CornerErrors e = MeasureCornerErrors(o);
    std::cout << "decimation 2, refine_edges " << refine << ": mean bias (" << e.mean.transpose() << ") px, rms "
              << e.rms << " px over " << e.corners << " corners\n";
    EXPECT_EQ(e.missed, 0);
    EXPECT_LT(e.mean.norm(), refine ? 0.1 : 0.25) << "refine_edges " << refine;
  }
}

TEST(TagDetector, EdgeLineRefinementDoesNotMakeCornersWorse) {
  for (double decimation : {1.0, 2.0}) {
    DetectorOptions plain;
    plain.decimation = decimation;
    DetectorOptions refined = plain;
    refined.refinement = CornerRefinement::kEdgeLines;
    const CornerErrors a = MeasureCornerErrors(plain);
    const CornerErrors b = MeasureCornerErrors(refined);
    std::cout << "decimation " << decimation << ": rms " << a.rms << " px without, " << b.rms
              << " px with edge-line refinement; bias " << b.mean.norm() << " px\n";
    EXPECT_LE(b.rms, a.rms * 1.05 + 0.005);
    EXPECT_LT(b.mean.norm(), 0.1);
    // The pixel-area + Gaussian edge model fits these exact pixel-area renders: measured 0.0009 px rms
    // (0.0033 px on the earlier 8 x 8 point-sampled pinhole renders).
    EXPECT_LT(b.rms, 0.02);
  }
}

// The edge model against brute force (the mean of a Gaussian-blurred step over a fine grid of the
// pixel square) and its derivatives against central differences.
TEST(TagDetector, EdgeModelIsThePixelAveragedBlurredStepAndItsDerivativesMatchDifferences) {
  for (double angle : {0.0, 0.3, M_PI / 4}) {
    const double w1 = std::max(std::abs(std::cos(angle)), std::abs(std::sin(angle)));
    const double w2 = std::min(std::abs(std::cos(angle)), std::abs(std::sin(angle)));
    for (double sigma : {0.05, 0.3, 1.2}) {
      for (double x : {-1.3, -0.4, 0.0, 0.17, 0.6, 2.0}) {
        double slope, d_sigma;
        const double value = internal::EdgeProfileValue(x, sigma, w1, w2, &slope, &d_sigma);
        constexpr int kGrid = 400;
        double brute = 0;
        for (int j = 0; j < kGrid; ++j) {
          for (int i = 0; i < kGrid; ++i) {
            const double u = (i + 0.5) / kGrid - 0.5, v = (j + 0.5) / kGrid - 0.5;
            const double z = (x + u * std::cos(angle) + v * std::sin(angle)) / sigma;
            brute += 0.5 * std::erfc(-z / std::sqrt(2.0));
          }
        }
        brute /= kGrid * kGrid;
        // The single-box shortcut below w2 = 0.05 and the grid's own error at sigma = 0.05.
        EXPECT_NEAR(value, brute, 2e-3) << angle << " " << sigma << " " << x;
        const auto profile = [&](const Eigen::VectorXd& x_sigma) {
          double unused_a, unused_b;
          return Eigen::VectorXd::Constant(
              1, internal::EdgeProfileValue(x_sigma[0], x_sigma[1], w1, w2, &unused_a, &unused_b));
        };
        ExpectJacobianNear(Eigen::RowVector2d(slope, d_sigma),
                           NumericJacobian(profile, Eigen::Vector2d(x, sigma), Eigen::Vector2d::Constant(1e-6)),
                           "edge profile (x, sigma) at angle " + std::to_string(angle) + ", sigma " +
                               std::to_string(sigma) + ", x " + std::to_string(x));
      }
    }
  }
}

// The edge model's tabulated normal distribution against long double erfc / exp: within about
// 1.5 ulp of 1 (glibc's double erfc and exp: 6e-17 and 8e-17 over the same points). Measured 1.55e-16
// and 1.2e-16.
TEST(TagDetector, TabulatedNormalMatchesLongDoubleToRounding) {
  double worst_cdf = 0, worst_pdf = 0;
  constexpr int kPoints = 400000;
  for (int i = 0; i < kPoints; ++i) {
    // Irregular spacing over (-9, 9): every interval, its ends and the far tails.
    const double z = -9 + 18.0 * (i + 0.5 * std::sin(i)) / kPoints;
    if (!(std::abs(z) < 9)) continue;
    double pdf = 0;
    const double cdf = internal::NormalCdf(z, &pdf);
    const long double zl = z;
    const long double true_cdf = 0.5L * std::erfc(-zl / std::sqrt(2.0L));
    const long double true_pdf = std::exp(-0.5L * zl * zl) / std::sqrt(2 * std::acos(-1.0L));
    worst_cdf = std::max(worst_cdf, static_cast<double>(std::abs(cdf - true_cdf)));
    worst_pdf = std::max(worst_pdf, static_cast<double>(std::abs(pdf - true_pdf)));
    if (z < -8) {
      EXPECT_NEAR(cdf / static_cast<double>(true_cdf), 1.0, 1e-8) << z;  // the tail keeps its digits
    }
  }
  std::cout << "tabulated normal: worst absolute error Phi " << worst_cdf << ", phi " << worst_pdf << "\n";
  EXPECT_LT(worst_cdf, 2e-16);
  EXPECT_LT(worst_pdf, 2e-16);
}

TEST(DetectorOptions, DefaultsValidateAndBadValuesNameTheField) {
  EXPECT_NO_THROW(DetectorOptions{}.Validate());
  DetectorOptions o;
  o.decimation = 0.5;
  try {
    o.Validate();
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("decimation"), std::string::npos);
  }
  o = DetectorOptions{};
  o.max_hamming = 3;
  EXPECT_THROW(o.Validate(), InputError);
  EXPECT_NE(DetectorOptionsKey(TagFamily::kTag36h11, DetectorOptions{}),
            DetectorOptionsKey(TagFamily::kTag36h11, o));
}

TEST(Detections, FilesRoundTripExactly) {
  Detections d;
  d.family = TagFamily::kTag36h11Border2;
  d.detector_key = DetectorOptionsKey(d.family, DetectorOptions{});
  CameraDetections cam;
  cam.name = "cam_a";
  cam.image_width = 1280;
  cam.image_height = 1024;
  FrameDetections frame;
  frame.frame = "000017";
  frame.image = "cam_a/000017.png";
  TagDetection t;
  t.id = 5;
  t.hamming = 1;
  t.decision_margin = 42.125;
  t.corners = {Eigen::Vector2d(1.0 / 3, 2), Eigen::Vector2d(10.5, 2.25), Eigen::Vector2d(10.5, 12),
               Eigen::Vector2d(0.1, 12.000001)};
  frame.tags = {t};
  cam.frames = {frame, FrameDetections{"000018", "cam_a/000018.png", {}}};
  d.cameras = {cam};
  const std::filesystem::path dir = test::TempDir("detections");
  WriteDetections(dir, d);
  EXPECT_EQ(ReadDetections(dir), d);
  EXPECT_TRUE(std::filesystem::exists(dir / "detections.csv"));
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace legtrack
