#include "render/textured_scene.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "core/error.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

using ::legtrack::test::ErrorOf;

// 640x480 cameras with the lens models of the tests: none, mild (~3% barrel at the corners) and
// strong (~18%, with tangential terms), off-centre principal point, fx != fy.
Camera MakeCamera(int distortion_level, const Rigid3d& cam_from_world = Rigid3d::Identity()) {
  Camera c;
  c.name = "cam";
  c.width = 640;
  c.height = 480;
  c.fx = 610.0;
  c.fy = 605.0;
  c.cx = 322.4;
  c.cy = 238.9;
  if (distortion_level == 1) c.distortion = {-0.08, 0.01, 2e-4, -1e-4, 0.0};
  if (distortion_level == 2) c.distortion = {-0.32, 0.12, 1.5e-3, -8e-4, -0.02};
  c.cam_from_world = cam_from_world;
  return c;
}

TexturedQuad UniformQuad(const std::array<Eigen::Vector3d, 4>& corners, uint8_t gray) {
  TexturedQuad q;
  q.corners_in_world = corners;
  q.texture = ImageU8(1, 1, 1, gray);
  return q;
}

// A square of side `size` centred at `centre`, spanned by the unit vectors ex, ey (corners in order).
std::array<Eigen::Vector3d, 4> Square(const Eigen::Vector3d& centre, const Eigen::Vector3d& ex,
                                      const Eigen::Vector3d& ey, double size) {
  const Eigen::Vector3d a = 0.5 * size * ex, b = 0.5 * size * ey;
  return {centre - a - b, centre + a - b, centre + a + b, centre - a + b};
}

// A scene with nothing but a constant background.
TexturedScene EmptyScene(double background) {
  TexturedScene scene;
  scene.floor.enabled = false;
  scene.background = {background, background, background};
  return scene;
}

// A tilted frame for the squares: not aligned with the image axes, seen at an angle.
void TiltedAxes(Eigen::Vector3d* ex, Eigen::Vector3d* ey) {
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(0.35, Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(-0.3, Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
  *ex = R.col(0);
  *ey = R.col(1);
}

// ---------------------------------------------------------------------------------------------------
// Edge locations: the property the AprilTag corner test relies on.

struct EdgeErrors {
  std::vector<double> area;    // equivalent-step (integrated profile) position - truth, px
  std::vector<double> linear;  // 50% crossing by linear interpolation - truth, px (for information)
  double MeanAbs(const std::vector<double>& v) const {
    double s = 0.0;
    for (double e : v) s += std::abs(e);
    return v.empty() ? 0.0 : s / v.size();
  }
};

// Scans the edges of the dark square `square` (3-D corners, world) in `radiance` (black = 0 inside,
// white = 1 outside, any image) along rows (edges steeper than 45 degrees) or columns, away from the
// corners (edge parameter in [0.1, 0.9]). The truth is where Camera::Project puts the 3-D edge on
// that scanline (bisection on the edge parameter). The measured position is the equivalent step:
// over a window from white to black, sum(darkness) = distance from the black end of the window to
// the edge, exact for an area-sampled straight edge (and for any blur that keeps the darkness).
EdgeErrors MeasureSquareEdges(const Camera& camera, const ImageF& radiance, const std::array<Eigen::Vector3d, 4>& square) {
  EdgeErrors errors;
  constexpr int kHalfWindow = 4;
  for (int e = 0; e < 4; ++e) {
    const Eigen::Vector3d A = square[e], B = square[(e + 1) % 4];
    auto project = [&](double lambda) {
      Eigen::Vector2d p;
      EXPECT_TRUE(camera.Project(A + lambda * (B - A), &p));
      return p;
    };
    const Eigen::Vector2d p0 = project(0.1), p1 = project(0.9);
    const bool rows = std::abs(p1.y() - p0.y()) > std::abs(p1.x() - p0.x());
    const int axis = rows ? 1 : 0;  // the coordinate fixed on a scanline
    const double lo = std::min(p0[axis], p1[axis]), hi = std::max(p0[axis], p1[axis]);
    for (int line = static_cast<int>(std::ceil(lo)); line <= static_cast<int>(std::floor(hi)); ++line) {
      double l0 = 0.1, l1 = 0.9;
      const bool increasing = p1[axis] > p0[axis];
      for (int it = 0; it < 100; ++it) {
        const double m = 0.5 * (l0 + l1);
        if ((project(m)[axis] < line) == increasing) {
          l0 = m;
        } else {
          l1 = m;
        }
      }
      const double truth = project(0.5 * (l0 + l1))[1 - axis];
      const int first = static_cast<int>(std::floor(truth)) - kHalfWindow;
      const int last = static_cast<int>(std::floor(truth)) + kHalfWindow + 1;
      auto dark = [&](int k) {
        const int x = rows ? k : line, y = rows ? line : k;
        return 1.0 - radiance.At(x, y);
      };
      const double d_first = dark(first), d_last = dark(last);
      if (!((d_first < 0.005 && d_last > 0.995) || (d_first > 0.995 && d_last < 0.005))) continue;
      double sum = 0.0;
      for (int k = first; k <= last; ++k) sum += dark(k);
      const double measured = d_last > 0.5 ? (last + 0.5) - sum : (first - 0.5) + sum;
      errors.area.push_back(measured - truth);
      // 50% crossing between the two samples that straddle it.
      for (int k = first; k < last; ++k) {
        const double a = dark(k) - 0.5, b = dark(k + 1) - 0.5;
        if ((a < 0.0) != (b < 0.0)) {
          errors.linear.push_back(k + a / (a - b) - truth);
          break;
        }
      }
    }
  }
  return errors;
}

ImageF ToRadiance(const ImageU8& image) {
  ImageF f(image.width, image.height);
  for (size_t i = 0; i < image.data.size(); ++i) f.data[i] = image.data[i] / 255.0f;
  return f;
}

struct EdgeCase {
  int distortion_level;
  bool texture_edges;  // the square is printed in a face's texture (else a decal quad on the face)
};

class SquareEdges : public ::testing::TestWithParam<EdgeCase> {};

TEST_P(SquareEdges, LieWhereTheCameraProjectsTheTrueEdges) {
  const EdgeCase param = GetParam();
  const Camera camera = MakeCamera(param.distortion_level);
  Eigen::Vector3d ex, ey;
  TiltedAxes(&ex, &ey);
  // Off-centre, towards the image corner, where the strong lens bends edges the most.
  const Eigen::Vector3d centre(0.45, 0.28, 2.0);
  const std::array<Eigen::Vector3d, 4> face = Square(centre, ex, ey, 0.8);
  const std::array<Eigen::Vector3d, 4> square = Square(centre, ex, ey, 0.4);
  TexturedScene scene = EmptyScene(1.0);
  if (param.texture_edges) {
    // 8 x 8 texels, the central 4 x 4 black: the black square spans [0.25, 0.75] of the face.
    TexturedQuad q;
    q.corners_in_world = face;
    q.texture = ImageU8(8, 8, 1, 255);
    for (int j = 2; j < 6; ++j)
      for (int i = 2; i < 6; ++i) q.texture.At(i, j) = 0;
    scene.quads.push_back(q);
  } else {
    scene.quads.push_back(UniformQuad(face, 255));
    scene.quads.push_back(UniformQuad(square, 0));  // coplanar decal, later = in front
  }
  TexturedRenderOptions options;
  options.num_threads = 2;
  const CameraRayTable rays(camera, options.samples_per_axis, 2);
  ASSERT_EQ(rays.num_invalid_samples(), 0);
  const ImageF radiance = RenderTexturedSceneRadiance(rays, camera.cam_from_world, scene, options);
  const ImageU8 image = RenderTexturedScene(rays, camera.cam_from_world, scene, options);

  const EdgeErrors exact = MeasureSquareEdges(camera, radiance, square);
  const EdgeErrors quantised = MeasureSquareEdges(camera, ToRadiance(image), square);
  ASSERT_GT(exact.area.size(), 300u);
  ASSERT_GT(quantised.area.size(), 300u);
  std::printf("distortion %d, %s: %zu scanlines; mean |error| radiance %.5f px, 8-bit %.5f px; "
              "(linear-interpolation 50%% crossing: %.4f px)\n",
              param.distortion_level, param.texture_edges ? "texture edges" : "decal quad", exact.area.size(),
              exact.MeanAbs(exact.area), quantised.MeanAbs(quantised.area), exact.MeanAbs(exact.linear));
  EXPECT_LT(quantised.MeanAbs(quantised.area), 0.02);
  // The renderer itself (before 8-bit rounding) is far better than that.
  EXPECT_LT(exact.MeanAbs(exact.area), 0.002);
  double worst = 0.0;
  for (double e : exact.area) worst = std::max(worst, std::abs(e));
  EXPECT_LT(worst, 0.01);
}

std::string EdgeCaseName(const ::testing::TestParamInfo<EdgeCase>& info) {
  static const char* const kLens[] = {"NoDistortion", "MildDistortion", "StrongDistortion"};
  return std::string(kLens[info.param.distortion_level]) + (info.param.texture_edges ? "TextureEdges" : "DecalQuad");
}

INSTANTIATE_TEST_SUITE_P(Lenses, SquareEdges,
                         ::testing::Values(EdgeCase{0, false}, EdgeCase{1, false}, EdgeCase{2, false},
                                           EdgeCase{1, true}, EdgeCase{2, true}),
                         EdgeCaseName);

// With a blurring lens the (biased) linear-interpolation 50% crossing becomes accurate too, and the
// equivalent-step position stays exact: the PSF option keeps edges in place.
TEST(TexturedScene, BlurKeepsEdgesInPlace) {
  const Camera camera = MakeCamera(2);
  Eigen::Vector3d ex, ey;
  TiltedAxes(&ex, &ey);
  const Eigen::Vector3d centre(-0.3, 0.2, 2.2);
  const std::array<Eigen::Vector3d, 4> square = Square(centre, ex, ey, 0.4);
  TexturedScene scene = EmptyScene(1.0);
  scene.quads.push_back(UniformQuad(Square(centre, ex, ey, 0.9), 255));
  scene.quads.push_back(UniformQuad(square, 0));
  TexturedRenderOptions options;
  options.blur_sigma = 0.8;
  const CameraRayTable rays(camera, options.samples_per_axis);
  const ImageF radiance = RenderTexturedSceneRadiance(rays, camera.cam_from_world, scene, options);
  const EdgeErrors errors = MeasureSquareEdges(camera, radiance, square);
  ASSERT_GT(errors.area.size(), 200u);
  std::printf("blur 0.8 px: mean |error| equivalent step %.5f px, linear 50%% crossing %.5f px\n",
              errors.MeanAbs(errors.area), errors.MeanAbs(errors.linear));
  EXPECT_LT(errors.MeanAbs(errors.area), 0.002);
  EXPECT_LT(errors.MeanAbs(errors.linear), 0.02);
}

// ---------------------------------------------------------------------------------------------------

// Area of the projected outline of a 3-D polygon: many points per edge through Camera::Project, then
// the shoelace formula (independent of the renderer's footprints and ray table).
double ProjectedArea(const Camera& camera, const std::array<Eigen::Vector3d, 4>& corners, int points_per_edge) {
  std::vector<Eigen::Vector2d> outline;
  for (int e = 0; e < 4; ++e) {
    for (int k = 0; k < points_per_edge; ++k) {
      Eigen::Vector2d p;
      EXPECT_TRUE(camera.Project(corners[e] + (corners[(e + 1) % 4] - corners[e]) * (k / double(points_per_edge)), &p));
      outline.push_back(p);
    }
  }
  double twice = 0.0;
  for (size_t k = 0; k < outline.size(); ++k) {
    const Eigen::Vector2d& a = outline[k];
    const Eigen::Vector2d& b = outline[(k + 1) % outline.size()];
    twice += a.x() * b.y() - b.x() * a.y();
  }
  return 0.5 * std::abs(twice);
}

TEST(TexturedScene, AreaOfASquareEqualsTheAreaOfItsProjectedOutline) {
  for (int level : {0, 1, 2}) {
    const Camera camera = MakeCamera(level);
    Eigen::Vector3d ex, ey;
    TiltedAxes(&ex, &ey);
    const std::array<Eigen::Vector3d, 4> square = Square(Eigen::Vector3d(0.2, -0.15, 1.8), ex, ey, 0.6);
    TexturedScene scene = EmptyScene(1.0);
    scene.quads.push_back(UniformQuad(square, 0));
    const ImageU8 image = RenderTexturedScene(camera, scene);
    double rendered = 0.0;
    for (uint8_t v : image.data) rendered += 1.0 - v / 255.0;
    const double truth = ProjectedArea(camera, square, 4000);
    std::printf("distortion %d: rendered area %.2f px^2, projected outline %.2f px^2, relative error %.2e\n", level,
                rendered, truth, rendered / truth - 1.0);
    EXPECT_NEAR(rendered / truth, 1.0, 0.002);
    EXPECT_NEAR(rendered / truth, 1.0, 2e-5);  // what it actually reaches (8-bit rounding)
  }
}

TEST(TexturedScene, NearerQuadHidesFartherOneWhateverTheListOrder) {
  const Camera camera = MakeCamera(1);
  const Eigen::Vector3d ex = Eigen::Vector3d::UnitX(), ey = Eigen::Vector3d::UnitY();
  const TexturedQuad near_quad = UniformQuad(Square(Eigen::Vector3d(0.0, 0.0, 2.0), ex, ey, 0.5), 50);
  const TexturedQuad far_quad = UniformQuad(Square(Eigen::Vector3d(0.3, 0.0, 3.0), ex, ey, 1.2), 200);
  for (bool near_first : {true, false}) {
    TexturedScene scene = EmptyScene(1.0);
    scene.quads = near_first ? std::vector<TexturedQuad>{near_quad, far_quad}
                             : std::vector<TexturedQuad>{far_quad, near_quad};
    const ImageU8 image = RenderTexturedScene(camera, scene);
    auto pixel_of = [&](const Eigen::Vector3d& p) {
      Eigen::Vector2d q;
      camera.Project(p, &q);
      return image.At(static_cast<int>(std::lround(q.x())), static_cast<int>(std::lround(q.y())));
    };
    EXPECT_EQ(pixel_of(Eigen::Vector3d(0.0, 0.0, 2.0)), 50);    // both overlap here: the near one wins
    EXPECT_EQ(pixel_of(Eigen::Vector3d(0.1, 0.1, 2.0)), 50);
    EXPECT_EQ(pixel_of(Eigen::Vector3d(0.7, 0.1, 3.0)), 200);   // far quad only
    EXPECT_EQ(pixel_of(Eigen::Vector3d(-0.5, -0.5, 2.0)), 255);  // nothing: background
  }
}

TEST(TexturedScene, CoplanarQuadsLaterInTheListAreInFront) {
  const Camera camera = MakeCamera(0);
  Eigen::Vector3d ex, ey;
  TiltedAxes(&ex, &ey);
  const Eigen::Vector3d centre(0.0, 0.0, 2.0);
  const TexturedQuad face = UniformQuad(Square(centre, ex, ey, 0.8), 200);
  const TexturedQuad tag = UniformQuad(Square(centre, ex, ey, 0.3), 20);
  Eigen::Vector2d c;
  camera.Project(centre, &c);
  const int cx = static_cast<int>(std::lround(c.x())), cy = static_cast<int>(std::lround(c.y()));
  TexturedScene scene = EmptyScene(1.0);
  scene.quads = {face, tag};
  EXPECT_EQ(RenderTexturedScene(camera, scene).At(cx, cy), 20);
  scene.quads = {tag, face};
  EXPECT_EQ(RenderTexturedScene(camera, scene).At(cx, cy), 200);
}

TEST(TexturedScene, RaysThatMissEverythingGetTheBackground) {
  const Camera camera = MakeCamera(2);
  TexturedScene scene = EmptyScene(0.4);
  const ImageU8 image = RenderTexturedScene(camera, scene);
  for (uint8_t v : image.data) ASSERT_EQ(v, 102);  // round(0.4 * 255)

  // A gradient over the world elevation: compare with the pixel centre's ray (the mean over the
  // pixel differs from it by far less than a gray level for this smooth function).
  const Rigid3d cam_from_world(Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitX()).toRotationMatrix() *
                                   (Eigen::Matrix3d() << 0, -1, 0, 0, 0, -1, 1, 0, 0).finished(),
                               Eigen::Vector3d::Zero());
  const Camera posed = MakeCamera(1, cam_from_world);
  scene.background = {1.0, 0.5, 0.0};
  const ImageU8 gradient = RenderTexturedScene(posed, scene);
  for (int y = 0; y < posed.height; y += 37) {
    for (int x = 0; x < posed.width; x += 41) {
      Ray3d ray;
      posed.PixelToRay(Eigen::Vector2d(x, y), &ray);
      EXPECT_NEAR(gradient.At(x, y), 255.0 * scene.background.Intensity(ray.direction), 1.0) << x << " " << y;
    }
  }
}

TEST(TexturedScene, FloorIsVisibleBelowTheHorizonOnly) {
  // Looking along world +x from 1.5 m, pitched down a little and rolled, through the strong lens:
  // the horizon is a curve across the image.
  const Eigen::Matrix3d look_x = (Eigen::Matrix3d() << 0, -1, 0, 0, 0, -1, 1, 0, 0).finished();
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
                            Eigen::AngleAxisd(-0.15, Eigen::Vector3d::UnitX()).toRotationMatrix() * look_x;
  const Eigen::Vector3d centre(0.0, 0.0, 1.5);
  const Camera camera = MakeCamera(2, Rigid3d(R, -(R * centre)));
  TexturedScene scene = EmptyScene(0.8);
  scene.floor.enabled = true;
  scene.floor.texture = ImageU8(1, 1, 1, 40);
  const ImageU8 image = RenderTexturedScene(camera, scene);
  int below = 0, above = 0, between = 0;
  for (int y = 0; y < camera.height; ++y) {
    for (int x = 0; x < camera.width; ++x) {
      double zmin = 1.0, zmax = -1.0;
      for (double dx : {-0.5, 0.5}) {
        for (double dy : {-0.5, 0.5}) {
          Ray3d ray;
          camera.PixelToRay(Eigen::Vector2d(x + dx, y + dy), &ray);
          zmin = std::min(zmin, ray.direction.z());
          zmax = std::max(zmax, ray.direction.z());
        }
      }
      if (zmax < 0.0) {
        ASSERT_EQ(image.At(x, y), 40) << x << " " << y;
        ++below;
      } else if (zmin > 0.0) {
        ASSERT_EQ(image.At(x, y), 204) << x << " " << y;
        ++above;
      } else {
        ASSERT_GE(image.At(x, y), 40);
        ASSERT_LE(image.At(x, y), 204);
        ++between;
      }
    }
  }
  EXPECT_GT(below, 10000);
  EXPECT_GT(above, 10000);
  EXPECT_GT(between, 600);  // the horizon crosses the whole image
}

// The texture convention: corner k of the quad is the outer corner of the texture listed in the
// header; for a general (non-parallelogram) quad the texture follows the plane homography, computed
// here independently with OpenCV.
TEST(TexturedScene, TextureFollowsTheCornerConventionAndThePlaneHomography) {
  const Camera camera = MakeCamera(1);
  // A trapezoid in the plane z = 2 + 0.3 x (tilted), corners in order.
  auto on_plane = [](double x, double y) { return Eigen::Vector3d(x, y, 2.0 + 0.3 * x); };
  const std::array<Eigen::Vector3d, 4> corners = {on_plane(-0.4, -0.3), on_plane(0.5, -0.4), on_plane(0.3, 0.35),
                                                  on_plane(-0.35, 0.3)};
  TexturedQuad quad;
  quad.corners_in_world = corners;
  quad.texture = ImageU8(4, 3);
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 4; ++i) quad.texture.At(i, j) = static_cast<uint8_t>(20 + 50 * i + 15 * j);
  TexturedScene scene = EmptyScene(1.0);
  scene.quads.push_back(quad);
  const ImageU8 image = RenderTexturedScene(camera, scene);
  // Texture -> (x, y) of the plane (z follows), from the 4 outer corners.
  const std::vector<cv::Point2f> texture_corners = {{-0.5f, -0.5f}, {3.5f, -0.5f}, {3.5f, 2.5f}, {-0.5f, 2.5f}};
  std::vector<cv::Point2f> plane_corners;
  for (const auto& c : corners) plane_corners.emplace_back(static_cast<float>(c.x()), static_cast<float>(c.y()));
  const cv::Mat H = cv::getPerspectiveTransform(texture_corners, plane_corners);
  for (int j = 0; j < 3; ++j) {
    for (int i = 0; i < 4; ++i) {
      std::vector<cv::Point2d> in = {cv::Point2d(i, j)}, out;
      cv::perspectiveTransform(in, out, H);
      Eigen::Vector2d pixel;
      ASSERT_TRUE(camera.Project(on_plane(out[0].x, out[0].y), &pixel));
      EXPECT_EQ(image.At(static_cast<int>(std::lround(pixel.x())), static_cast<int>(std::lround(pixel.y()))),
                quad.texture.At(i, j))
          << "texel " << i << ", " << j;
    }
  }
}

// ---------------------------------------------------------------------------------------------------

TexturedScene CubeScene() {
  TexturedScene scene;
  std::vector<TexturedFace> faces = AxisAlignedCubeFaces(Eigen::Vector3d(-0.25, -0.25, -0.25), 0.5);
  std::vector<TexturedTag> tags;
  std::vector<TagBitImage> images;
  for (int f = 0; f < 6; ++f) {
    const auto& c = faces[f].corners_in_target;
    // One tag per face, 60% of the face, corners in det->p order on a face seen from outside.
    auto at = [&](double a, double b) { return Eigen::Vector3d(c[0] + a * (c[1] - c[0]) + b * (c[3] - c[0])); };
    tags.push_back({f, {at(0.2, 0.2), at(0.8, 0.2), at(0.8, 0.8), at(0.2, 0.8)}});
    TagBitImage bits;
    bits.texels = ImageU8(10, 10, 1, 255);
    for (int j = 1; j < 9; ++j)
      for (int i = 1; i < 9; ++i) bits.texels.At(i, j) = ((i * 7 + j * 3 + f) % 5 < 2 || i == 1 || i == 8 || j == 1 || j == 8) ? 0 : 255;
    bits.width_at_border = 8;
    images.push_back(bits);
  }
  const Rigid3d world_from_target = Rigid3d::FromRotationVector(Eigen::Vector3d(0.3, -0.4, 0.5), Eigen::Vector3d(0.2, 0.1, 0.6));
  scene.quads = MakeTagTargetQuads(faces, tags, images, world_from_target);
  return scene;
}

Camera CubeCamera() {
  // 2.5 m from the cube, looking at it from above the floor.
  const Eigen::Vector3d eye(2.0, -1.2, 1.6), target(0.2, 0.1, 0.6);
  const Eigen::Vector3d z = (target - eye).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d R;
  R.row(0) = x;
  R.row(1) = y;
  R.row(2) = z;
  return MakeCamera(1, Rigid3d(R, -(R * eye)));
}

TEST(TexturedScene, SameSeedGivesIdenticalImagesForAnyThreadCount) {
  const Camera camera = CubeCamera();
  const TexturedScene scene = CubeScene();
  TexturedRenderOptions options;
  options.noise_sigma = 2.0;
  options.blur_sigma = 0.6;
  options.gamma = 2.2;
  options.gain = 0.9;
  options.offset = 0.03;
  options.random_seed = 7;
  const CameraRayTable rays(camera, options.samples_per_axis);
  const ImageU8 a = RenderTexturedScene(rays, camera.cam_from_world, scene, options);
  const ImageU8 b = RenderTexturedScene(rays, camera.cam_from_world, scene, options);
  EXPECT_TRUE(a == b);
  options.num_threads = 3;
  EXPECT_TRUE(RenderTexturedScene(rays, camera.cam_from_world, scene, options) == a);
  // The uncached overload (its own table, built on 3 threads) gives the same image.
  EXPECT_TRUE(RenderTexturedScene(camera, scene, options) == a);
  options.random_seed = 8;
  const ImageU8 c = RenderTexturedScene(rays, camera.cam_from_world, scene, options);
  int differing = 0;
  for (size_t i = 0; i < a.data.size(); ++i) differing += a.data[i] != c.data[i];
  EXPECT_GT(differing, static_cast<int>(a.data.size() / 4));
}

TEST(TexturedScene, UniformPixelShortcutChangesNothing) {
  const Camera camera = MakeCamera(2, CubeCamera().cam_from_world);
  const TexturedScene scene = CubeScene();
  TexturedRenderOptions options;
  const CameraRayTable rays(camera, options.samples_per_axis);
  TexturedRenderStats fast_stats, slow_stats;
  const ImageF fast = RenderTexturedSceneRadiance(rays, camera.cam_from_world, scene, options, &fast_stats);
  options.pixel_fast_path = false;
  const ImageF slow = RenderTexturedSceneRadiance(rays, camera.cam_from_world, scene, options, &slow_stats);
  double worst = 0.0;
  for (size_t i = 0; i < fast.data.size(); ++i) worst = std::max(worst, double(std::abs(fast.data[i] - slow.data[i])));
  EXPECT_LT(worst, 1e-6);
  EXPECT_GT(fast_stats.num_uniform_pixels, 640 * 480 / 2);
  EXPECT_EQ(slow_stats.num_uniform_pixels, 0);
}

TEST(TexturedScene, TagQuadsFollowTheAprilTagCornerOrder) {
  // A tag facing the camera: the printed image appears upright, row 0 at the top (camera y down).
  const double s = 0.16;  // border square side, metres
  const double z = 1.5;
  TexturedTag tag;
  tag.id = 3;
  tag.corners_in_target = {Eigen::Vector3d(-s / 2, s / 2, z), Eigen::Vector3d(s / 2, s / 2, z),
                           Eigen::Vector3d(s / 2, -s / 2, z), Eigen::Vector3d(-s / 2, -s / 2, z)};
  TagBitImage bits;
  bits.texels = ImageU8(10, 10, 1, 255);
  for (int j = 1; j < 9; ++j)
    for (int i = 1; i < 9; ++i) bits.texels.At(i, j) = 0;
  bits.texels.At(2, 2) = 255;  // one white bit: top-left of the data area
  bits.width_at_border = 8;
  const std::vector<TexturedFace> no_faces;
  const std::vector<TexturedQuad> quads =
      MakeTagTargetQuads(no_faces, std::span(&tag, 1), std::span(&bits, 1), Rigid3d::Identity());
  ASSERT_EQ(quads.size(), 1u);
  // The quad extends by one texel (s / 8) beyond the border square, corner 0 at the top-left.
  const double outer = s / 2 + s / 8;
  EXPECT_LT((quads[0].corners_in_world[0] - Eigen::Vector3d(-outer, -outer, z)).norm(), 1e-12);
  EXPECT_LT((quads[0].corners_in_world[2] - Eigen::Vector3d(outer, outer, z)).norm(), 1e-12);

  const Camera camera = MakeCamera(2);
  TexturedScene scene = EmptyScene(0.5);
  scene.quads = quads;
  const ImageU8 image = RenderTexturedScene(camera, scene);
  // Texel (i, j) centre: (i - 0.5) / 8 of the way from the left border edge, (j - 0.5) / 8 from the top.
  auto texel_value = [&](int i, int j) {
    const Eigen::Vector3d top_left = tag.corners_in_target[3];
    const Eigen::Vector3d p = top_left + (i - 0.5) / 8.0 * (tag.corners_in_target[2] - top_left) +
                              (j - 0.5) / 8.0 * (tag.corners_in_target[0] - top_left);
    Eigen::Vector2d pixel;
    camera.Project(p, &pixel);
    return image.At(static_cast<int>(std::lround(pixel.x())), static_cast<int>(std::lround(pixel.y())));
  };
  EXPECT_EQ(texel_value(2, 2), 255);
  EXPECT_EQ(texel_value(7, 2), 0);
  EXPECT_EQ(texel_value(2, 7), 0);
  EXPECT_EQ(texel_value(7, 7), 0);
  EXPECT_EQ(texel_value(0, 5), 255);  // the white ring
}

TEST(TexturedScene, CubeFacesAreWoundCounterClockwiseFromOutside) {
  const std::vector<TexturedFace> faces = AxisAlignedCubeFaces(Eigen::Vector3d(1, 2, 3), 0.5);
  ASSERT_EQ(faces.size(), 6u);
  const Eigen::Vector3d centre(1.25, 2.25, 3.25);
  for (const TexturedFace& f : faces) {
    const auto& c = f.corners_in_target;
    const Eigen::Vector3d normal = (c[1] - c[0]).cross(c[2] - c[0]);
    EXPECT_GT(normal.dot(c[0] - centre), 0.0);
    EXPECT_NEAR(normal.norm(), 0.25, 1e-12);
  }
}

TEST(TexturedScene, RenderedCubeShowsItsTagsAndTheFloor) {
  const Camera camera = CubeCamera();
  TexturedScene scene = CubeScene();
  TexturedRenderStats stats;
  const ImageU8 image = RenderTexturedScene(camera, scene, {}, &stats);
  EXPECT_EQ(stats.num_samples, 640 * 480 * 16);
  EXPECT_EQ(stats.num_invalid_samples, 0);
  EXPECT_GT(stats.num_exact_footprints, 1000);
  EXPECT_GT(stats.num_quads_visible, 6);
  int black = 0, white = 0;
  for (uint8_t v : image.data) {
    black += v == 0;
    white += v == 255;
  }
  EXPECT_GT(black, 2000);
  EXPECT_GT(white, 2000);
}

// ---------------------------------------------------------------------------------------------------
// Contracts.

TEST(TexturedScene, DefaultOptionsValidate) {
  EXPECT_EQ(ErrorOf([] { TexturedRenderOptions().Validate(); }), "(no error)");
  EXPECT_EQ(ErrorOf([] { FloorOptions().Validate(); }), "(no error)");
  EXPECT_EQ(ErrorOf([] { BackgroundOptions().Validate(); }), "(no error)");
}

// "<Struct>.<field> = <value>: <rule>", from the options and through the render call.
TEST(TexturedScene, BadOptionsNameTheFieldItsValueAndTheRule) {
  TexturedRenderOptions options;
  options.gamma = 0;
  EXPECT_EQ(ErrorOf([&] { options.Validate(); }), "TexturedRenderOptions.gamma = 0: must be in (0, 10]");
  options = {};
  options.num_threads = 0;
  EXPECT_EQ(ErrorOf([&] { RenderTexturedScene(MakeCamera(0), EmptyScene(1.0), options); }),
            "TexturedRenderOptions.num_threads = 0: must be >= 1");
  TexturedScene scene = EmptyScene(1.0);
  scene.floor.enabled = true;
  scene.floor.texel_size = -0.5;
  EXPECT_EQ(ErrorOf([&] { RenderTexturedScene(MakeCamera(0), scene); }),
            "FloorOptions.texel_size = -0.5: must be finite and > 0 (metres)");
  scene = EmptyScene(1.0);
  scene.background.nadir = 1.5;
  EXPECT_EQ(ErrorOf([&] { RenderTexturedScene(MakeCamera(0), scene); }),
            "BackgroundOptions.nadir = 1.5: an intensity must be in [0, 1]");
}

TEST(TexturedScene, BadInputIsAnInputErrorNamingTheQuadAndTheProblem) {
  const Camera camera = MakeCamera(0);
  const Eigen::Vector3d ex = Eigen::Vector3d::UnitX(), ey = Eigen::Vector3d::UnitY();
  TexturedScene scene = EmptyScene(1.0);
  scene.quads.push_back(UniformQuad(Square(Eigen::Vector3d(0, 0, 2), ex, ey, 0.5), 0));
  TexturedQuad bent = UniformQuad(Square(Eigen::Vector3d(0, 0, 3), ex, ey, 0.5), 0);
  bent.corners_in_world[2].z() += 0.01;
  scene.quads.push_back(bent);
  std::string message = ErrorOf([&] { RenderTexturedScene(camera, scene); });
  EXPECT_NE(message.find("quad 1"), std::string::npos) << message;
  EXPECT_NE(message.find("not planar"), std::string::npos) << message;

  scene.quads.pop_back();
  scene.quads[0].texture = ImageU8();
  message = ErrorOf([&] { RenderTexturedScene(camera, scene); });
  EXPECT_NE(message.find("quad 0"), std::string::npos) << message;
  EXPECT_NE(message.find("empty texture"), std::string::npos) << message;

  TexturedQuad dart = UniformQuad(Square(Eigen::Vector3d(0, 0, 2), ex, ey, 0.5), 0);
  dart.corners_in_world[2] = Eigen::Vector3d(-0.1, -0.1, 2.0);  // pulled in past the diagonal: not convex
  scene.quads = {dart};
  message = ErrorOf([&] { RenderTexturedScene(camera, scene); });
  EXPECT_NE(message.find("quad 0"), std::string::npos) << message;
  EXPECT_NE(message.find("convex"), std::string::npos) << message;

  scene.quads[0].corners_in_world[3].x() = std::nan("");
  message = ErrorOf([&] { RenderTexturedScene(camera, scene); });
  EXPECT_NE(message.find("not finite"), std::string::npos) << message;

  TexturedRenderOptions options;
  options.samples_per_axis = 0;
  EXPECT_NE(ErrorOf([&] { options.Validate(); }).find("samples_per_axis"), std::string::npos);
  EXPECT_THROW(RenderTexturedScene(camera, EmptyScene(1.0), options), InputError);
  options.samples_per_axis = 2;
  const CameraRayTable rays(camera, 4);
  message = ErrorOf([&] { RenderTexturedScene(rays, camera.cam_from_world, EmptyScene(1.0), options); });
  EXPECT_NE(message.find("ray table"), std::string::npos) << message;

  TexturedTag tag;
  TagBitImage bits;
  bits.texels = ImageU8(10, 8, 1, 0);
  tag.id = 17;
  tag.corners_in_target = Square(Eigen::Vector3d(0, 0, 2), ex, ey, 0.1);
  message = ErrorOf([&] { MakeTagTargetQuads({}, std::span(&tag, 1), std::span(&bits, 1), Rigid3d()); });
  EXPECT_NE(message.find("id 17"), std::string::npos) << message;
  EXPECT_NE(message.find("not square"), std::string::npos) << message;
}

}  // namespace
}  // namespace legtrack
