// The sub-pixel occluding contour (Rasterizer, RasterOptions::subpixel_contour) against an
// independent projection of the mesh: vertices projected by OpenCV (cv::projectPoints, the same
// intrinsics and distortion), every triangle filled by cv::fillPoly at 16x supersampling into a mask,
// the mask's boundaries traced by cv::findContours, and each of our points' distance to that
// polyline measured in original pixels. Scenes: spheres through a distorted camera, and the
// generated leg model, posed with the legs crossing (self-occlusion), as the tracker sees it.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <tuple>
#include <vector>

#include "core/camera.h"
#include "model/kinematics.h"
#include "model/model_generator.h"
#include "render/mesh.h"
#include "render/picture.h"
#include "render/rasterizer.h"

namespace legtrack {
namespace {

constexpr int kSupersample = 16;

// 640x480, barrel distortion with a tangential part (about 30 px at the image corners).
Camera DistortedCamera(const Rigid3d& cam_from_world = Rigid3d()) {
  Camera camera;
  camera.name = "test";
  camera.width = 640;
  camera.height = 480;
  camera.fx = 560.0;
  camera.fy = 556.0;
  camera.cx = 322.4;
  camera.cy = 236.9;
  camera.distortion = Distortion{-0.18, 0.06, 0.0012, -0.0009, 0.0};
  camera.cam_from_world = cam_from_world;
  return camera;
}

std::vector<cv::Point2d> ProjectWithOpenCv(const Camera& camera, const std::vector<Eigen::Vector3d>& points_in_world) {
  std::vector<cv::Point3d> object;
  for (const Eigen::Vector3d& p : points_in_world) object.emplace_back(p.x(), p.y(), p.z());
  cv::Mat rotation, rvec;
  cv::eigen2cv(Eigen::Matrix3d(camera.cam_from_world.rotation), rotation);
  cv::Rodrigues(rotation, rvec);
  const cv::Mat tvec = (cv::Mat_<double>(3, 1) << camera.cam_from_world.translation.x(),
                        camera.cam_from_world.translation.y(), camera.cam_from_world.translation.z());
  const cv::Mat K = (cv::Mat_<double>(3, 3) << camera.fx, 0, camera.cx, 0, camera.fy, camera.cy, 0, 0, 1);
  const Distortion& d = camera.distortion;
  const cv::Mat dist = (cv::Mat_<double>(1, 5) << d.k1, d.k2, d.p1, d.p2, d.k3);
  std::vector<cv::Point2d> image;
  cv::projectPoints(object, rvec, tvec, K, dist, image);
  return image;
}

// The reference silhouette outline of a mesh: each triangle filled separately (the union, whatever
// the depth order) at kSupersample x the resolution inside the mesh's bounding box, by OpenCV alone.
// `pieces` > 1 splits each 3-D edge into that many pieces before projecting, so the filled polygon
// follows the curved image of the edge under distortion (1: straight edges between the projected
// vertices, the rasteriser's approximation). Boundaries (outer and holes) from cv::findContours, as
// polylines in original pixel coordinates, bucketed per original pixel for the distance queries.
class ReferenceOutline {
 public:
  ReferenceOutline(const Camera& camera, const std::vector<Eigen::Vector3d>& vertices_in_world,
                   const std::vector<MeshTriangle>& triangles, int pieces) {
    std::vector<Eigen::Vector3d> points;  // per triangle, 3 * pieces boundary points in order
    for (const MeshTriangle& tri : triangles) {
      for (int k = 0; k < 3; ++k) {
        const Eigen::Vector3d& a = vertices_in_world[tri[k]];
        const Eigen::Vector3d& b = vertices_in_world[tri[(k + 1) % 3]];
        for (int i = 0; i < pieces; ++i) points.push_back(a + (b - a) * (static_cast<double>(i) / pieces));
      }
    }
    const std::vector<cv::Point2d> image = ProjectWithOpenCv(camera, points);
    double lo_x = 1e300, lo_y = 1e300, hi_x = -1e300, hi_y = -1e300;
    for (const cv::Point2d& p : image) {
      lo_x = std::min(lo_x, p.x), hi_x = std::max(hi_x, p.x);
      lo_y = std::min(lo_y, p.y), hi_y = std::max(hi_y, p.y);
    }
    // The scenes lie inside the image (no boundary along the image border to compare).
    EXPECT_GT(lo_x, 1.0);
    EXPECT_GT(lo_y, 1.0);
    EXPECT_LT(hi_x, camera.width - 2.0);
    EXPECT_LT(hi_y, camera.height - 2.0);
    x0_ = static_cast<int>(std::floor(lo_x)) - 2;
    y0_ = static_cast<int>(std::floor(lo_y)) - 2;
    cells_x_ = static_cast<int>(std::ceil(hi_x)) + 3 - x0_;
    cells_y_ = static_cast<int>(std::ceil(hi_y)) + 3 - y0_;
    // Fine pixel (i, j) of the crop has its centre at original ((x0 S + i + 0.5) / S - 0.5, ...).
    constexpr int kShift = 8;
    auto to_fine = [&](const cv::Point2d& p) {
      const double qx = (p.x + 0.5) * kSupersample - 0.5 - x0_ * kSupersample;
      const double qy = (p.y + 0.5) * kSupersample - 0.5 - y0_ * kSupersample;
      return cv::Point(static_cast<int>(std::lround(qx * (1 << kShift))),
                       static_cast<int>(std::lround(qy * (1 << kShift))));
    };
    cv::Mat mask = cv::Mat::zeros(cells_y_ * kSupersample, cells_x_ * kSupersample, CV_8U);
    std::vector<cv::Point> polygon(3 * pieces);
    for (size_t t = 0; t < triangles.size(); ++t) {
      for (int i = 0; i < 3 * pieces; ++i) polygon[i] = to_fine(image[3 * pieces * t + i]);
      const cv::Point* pts = polygon.data();
      const int n = static_cast<int>(polygon.size());
      cv::fillPoly(mask, &pts, &n, 1, cv::Scalar(255), cv::LINE_8, kShift);
    }
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(mask, contours, cv::RETR_LIST, cv::CHAIN_APPROX_NONE);
    buckets_.assign(static_cast<size_t>(cells_x_) * cells_y_, {});
    for (const std::vector<cv::Point>& contour : contours) {
      for (size_t i = 0; i < contour.size(); ++i) {
        const cv::Point& a = contour[i];
        const cv::Point& b = contour[(i + 1) % contour.size()];
        auto original = [&](const cv::Point& q) {
          return Eigen::Vector2d((q.x + x0_ * kSupersample + 0.5) / kSupersample - 0.5,
                                 (q.y + y0_ * kSupersample + 0.5) / kSupersample - 0.5);
        };
        const Eigen::Vector2d pa = original(a), pb = original(b);
        segments_.emplace_back(pa, pb);
        const int cx = static_cast<int>(std::floor(pa.x() + 0.5)) - x0_;
        const int cy = static_cast<int>(std::floor(pa.y() + 0.5)) - y0_;
        buckets_[static_cast<size_t>(cy) * cells_x_ + cx].push_back(static_cast<int>(segments_.size() - 1));
      }
    }
    num_contours_ = static_cast<int>(contours.size());
  }

  // Distance (original pixels) from p to the nearest reference boundary segment within about 1.5 px;
  // infinity when there is none that close.
  double Distance(const Eigen::Vector2d& p) const {
    const int cx = static_cast<int>(std::floor(p.x() + 0.5)) - x0_;
    const int cy = static_cast<int>(std::floor(p.y() + 0.5)) - y0_;
    double best = std::numeric_limits<double>::infinity();
    for (int y = std::max(0, cy - 1); y <= std::min(cells_y_ - 1, cy + 1); ++y) {
      for (int x = std::max(0, cx - 1); x <= std::min(cells_x_ - 1, cx + 1); ++x) {
        for (int s : buckets_[static_cast<size_t>(y) * cells_x_ + x]) {
          const auto& [a, b] = segments_[s];
          const Eigen::Vector2d ab = b - a;
          const double len2 = ab.squaredNorm();
          const double u = len2 > 0.0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
          best = std::min(best, (a + u * ab - p).norm());
        }
      }
    }
    return best;
  }
  int num_contours() const { return num_contours_; }

 private:
  int x0_ = 0, y0_ = 0, cells_x_ = 0, cells_y_ = 0;
  int num_contours_ = 0;
  std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> segments_;
  std::vector<std::vector<int>> buckets_;
};

struct DistanceSummary {
  double mean = 0.0, max = 0.0;
  int count = 0;
};
DistanceSummary Summarise(const std::vector<double>& distances) {
  DistanceSummary s;
  for (double d : distances) {
    s.mean += d;
    s.max = std::max(s.max, d);
  }
  s.count = static_cast<int>(distances.size());
  if (s.count > 0) s.mean /= s.count;
  return s;
}

// A mesh seen by one camera: our projection (core/camera.h), the rasteriser's input and output.
struct View {
  Camera camera;
  std::vector<Eigen::Vector3d> vertices_in_world;
  std::vector<MeshTriangle> triangles;
  std::vector<Eigen::Vector2d> pixels;
  std::vector<double> depths;

  View(const Camera& c, std::vector<Eigen::Vector3d> vertices, std::vector<MeshTriangle> tris)
      : camera(c), vertices_in_world(std::move(vertices)), triangles(std::move(tris)) {
    for (const Eigen::Vector3d& v : vertices_in_world) {
      const Eigen::Vector3d p = camera.cam_from_world * v;
      Eigen::Vector2d pixel;
      EXPECT_TRUE(camera.ProjectPointInCam(p, &pixel));
      pixels.push_back(pixel);
      depths.push_back(p.z());
    }
  }
  RasterMesh Mesh() const {
    RasterMesh m;
    m.pixels = pixels;
    m.depths = depths;
    m.triangles = triangles;
    m.positions = vertices_in_world;
    return m;
  }
};

// Pairs of 4-neighbours inside the image with exactly one covered, from the id buffer.
int CountBoundaryPairs(const ImageI32& ids) {
  int pairs = 0;
  for (int y = 0; y < ids.height; ++y) {
    for (int x = 0; x < ids.width; ++x) {
      const bool c = ids.At(x, y) >= 0;
      if (x + 1 < ids.width && c != (ids.At(x + 1, y) >= 0)) ++pairs;
      if (y + 1 < ids.height && c != (ids.At(x, y + 1) >= 0)) ++pairs;
    }
  }
  return pairs;
}

struct ContourCheck {
  DistanceSummary subpixel;        // our points to the reference outline
  DistanceSummary pixel;           // the pixel contour's centres, for comparison
  double max_reprojection = 0.0;   // |project(point) - pixel| through the distorted camera, px
};

// Renders `view`, checks every point's bookkeeping and measures the distances to `reference`.
ContourCheck CheckContour(const View& view, const ReferenceOutline& reference, CullMode cull = CullMode::kNone) {
  RasterOptions options;
  options.contour = true;
  options.subpixel_contour = true;
  options.cull = cull;
  Rasterizer rasterizer(options);
  const RasterMesh mesh = view.Mesh();
  const RasterStats& stats = rasterizer.Render(mesh, view.camera.width, view.camera.height);
  const ImageI32& ids = rasterizer.triangle_ids();
  const std::vector<ContourPoint>& points = rasterizer.subpixel_contour();

  // One point per boundary pair, none unresolved.
  EXPECT_EQ(stats.num_boundary_pairs, CountBoundaryPairs(ids));
  EXPECT_EQ(stats.num_unresolved_pairs, 0);
  EXPECT_EQ(static_cast<int>(points.size()), stats.num_boundary_pairs);
  std::set<std::tuple<int, int, int>> pairs;

  ContourCheck check;
  std::vector<double> distances;
  static constexpr int kOutX[4] = {-1, 1, 0, 0}, kOutY[4] = {0, 0, -1, 1};
  for (const ContourPoint& p : points) {
    pairs.emplace(p.x, p.y, p.outside_neighbour);
    const int ux = p.x + kOutX[p.outside_neighbour], uy = p.y + kOutY[p.outside_neighbour];
    EXPECT_GE(ids.At(p.x, p.y), 0);
    EXPECT_EQ(ids.At(ux, uy), -1);
    // On the segment between the two centres.
    EXPECT_LE((p.pixel - Eigen::Vector2d(p.x, p.y)).lpNorm<1>(), 1.0 + 1e-12);
    EXPECT_LE((p.pixel - Eigen::Vector2d(ux, uy)).lpNorm<1>(), 1.0 + 1e-12);
    // Outward unit normal.
    EXPECT_NEAR(p.normal.norm(), 1.0, 1e-12);
    EXPECT_GE(p.normal.x() * kOutX[p.outside_neighbour] + p.normal.y() * kOutY[p.outside_neighbour], 0.0);
    // The triangle holds the edge; barycentrics and point agree.
    const MeshTriangle& tri = view.triangles[p.triangle];
    EXPECT_TRUE(std::ranges::count(tri.vertices, p.vertex_a) > 0 && std::ranges::count(tri.vertices, p.vertex_b) > 0);
    EXPECT_EQ(p.segment, tri.segment);
    EXPECT_GE(p.barycentric.minCoeff(), 0.0);
    EXPECT_NEAR(p.barycentric.sum(), 1.0, 1e-12);
    const Eigen::Vector3d from_bary = p.barycentric[0] * view.vertices_in_world[tri[0]] +
                                      p.barycentric[1] * view.vertices_in_world[tri[1]] +
                                      p.barycentric[2] * view.vertices_in_world[tri[2]];
    EXPECT_LT((from_bary - p.point).norm(), 1e-12);
    // The surface point projects back onto the contour point (the straight-edge approximation).
    Eigen::Vector2d reprojected;
    EXPECT_TRUE(view.camera.Project(p.point, &reprojected));
    check.max_reprojection = std::max(check.max_reprojection, (reprojected - p.pixel).norm());
    distances.push_back(reference.Distance(p.pixel));
  }
  EXPECT_EQ(pairs.size(), points.size()) << "one point per pair";
  check.subpixel = Summarise(distances);
  distances.clear();
  for (const ContourPixel& c : rasterizer.contour()) distances.push_back(reference.Distance(Eigen::Vector2d(c.x, c.y)));
  check.pixel = Summarise(distances);
  return check;
}

void Report(const std::string& what, const ContourCheck& c) {
  std::printf("%s: %d sub-pixel points, mean %.4f px, max %.4f px to the reference; pixel contour (%d) mean "
              "%.4f max %.4f; max reprojection %.2e px\n",
              what.c_str(), c.subpixel.count, c.subpixel.mean, c.subpixel.max, c.pixel.count, c.pixel.mean,
              c.pixel.max, c.max_reprojection);
  ::testing::Test::RecordProperty(what + "_mean_px", std::to_string(c.subpixel.mean));
  ::testing::Test::RecordProperty(what + "_max_px", std::to_string(c.subpixel.max));
}

TEST(RenderSubpixelContour, ReferenceOutlineOfOneTriangleLiesOnItsEdges) {
  // The reference's own error: a large triangle (undistorted camera, straight edges), whose outline
  // is known exactly. findContours traces the centres of the boundary fine pixels, about half a fine
  // pixel (1/32 px) inside; the reference is that accurate, and that bias is in every figure below.
  Camera camera = DistortedCamera();
  camera.distortion = Distortion();
  const std::vector<Eigen::Vector3d> vertices = {{-0.3, -0.2, 2.0}, {0.35, -0.05, 2.0}, {0.0, 0.3, 2.0}};
  const std::vector<MeshTriangle> triangles = {{0, 1, 2}};
  const ReferenceOutline reference(camera, vertices, triangles, 1);
  EXPECT_EQ(reference.num_contours(), 1);
  const View view(camera, vertices, triangles);
  const ContourCheck check = CheckContour(view, reference);
  Report("one_triangle", check);
  EXPECT_GT(check.subpixel.count, 300);
  EXPECT_LT(check.subpixel.mean, 0.05);
  EXPECT_LT(check.max_reprojection, 1e-9);  // pinhole: the perspective-correct point is exact
}

TEST(RenderSubpixelContour, SphereThroughADistortedCameraMatchesOpenCvProjection) {
  // 5,120 triangles (edges about 5 px in the image) and 320 (about 20 px, where the straight-edge
  // approximation shows), off the optical axis where the distortion bends edges the most.
  for (const int subdivisions : {4, 2}) {
    const TriMesh sphere = MakeIcosphere(Eigen::Vector3d(0.32, -0.18, 2.0), 0.33, subdivisions);
    const View view(DistortedCamera(), sphere.vertices, sphere.triangles);
    const ReferenceOutline straight(view.camera, sphere.vertices, sphere.triangles, 1);
    const ReferenceOutline curved(view.camera, sphere.vertices, sphere.triangles, 8);
    EXPECT_EQ(straight.num_contours(), 1);
    for (const CullMode cull : {CullMode::kNone, CullMode::kBack}) {
      const std::string name = "sphere_s" + std::to_string(subdivisions) + "_cull_" + CullModeToString(cull);
      const ContourCheck against_straight = CheckContour(view, straight, cull);
      const ContourCheck against_curved = CheckContour(view, curved, cull);
      Report(name + "_straight_ref", against_straight);
      Report(name + "_curved_ref", against_curved);
      EXPECT_GT(against_straight.subpixel.count, 400);
      EXPECT_LE(against_straight.subpixel.mean, 0.1);  // the target
      EXPECT_LE(against_curved.subpixel.mean, 0.1);
      EXPECT_LT(against_straight.subpixel.max, 0.15);
      // The pixel contour cannot meet the target: that is what the sub-pixel one is for (and shows
      // that the comparison discriminates).
      EXPECT_GT(against_straight.pixel.mean, 0.2);
      // Straight-edge approximation: the surface point of a contour point projects back to it.
      // Measured: 3.3e-3 px with 5,120 triangles, 0.042 px with 320.
      EXPECT_LT(against_straight.max_reprojection, subdivisions == 4 ? 0.005 : 0.06);
    }
  }
}

TEST(RenderSubpixelContour, RandomTriangleSoupMatchesOpenCvProjection) {
  // Mutually intersecting triangles of random winding and size (many open edges, folds, slivers,
  // holes between them): every boundary pair still gets its point, on the union's outline.
  for (const uint32_t seed : {1u, 2u, 3u}) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> ux(-0.5, 0.5), uy(-0.35, 0.35), uz(1.8, 3.0), ud(-0.2, 0.2);
    std::vector<Eigen::Vector3d> vertices;
    std::vector<MeshTriangle> triangles;
    for (int i = 0; i < 150; ++i) {
      const Eigen::Vector3d c(ux(rng), uy(rng), uz(rng));
      const int base = static_cast<int>(vertices.size());
      for (int k = 0; k < 3; ++k) vertices.push_back(c + Eigen::Vector3d(ud(rng), ud(rng), ud(rng)));
      triangles.emplace_back(base, base + 1, base + 2);
    }
    const View view(DistortedCamera(), vertices, triangles);
    const ReferenceOutline reference(view.camera, vertices, triangles, 1);
    const ContourCheck check = CheckContour(view, reference);
    Report("soup_" + std::to_string(seed), check);
    EXPECT_GT(reference.num_contours(), 1) << "holes";
    EXPECT_GT(check.subpixel.count, 2000);
    EXPECT_LE(check.subpixel.mean, 0.1);
    // Measured 0.09-0.15 px: at holes of one pixel and thin wedges between triangles, where the
    // 1/16 px reference is itself coarse.
    EXPECT_LT(check.subpixel.max, 0.25);
    // Edges up to ~100 px long here: the straight-edge approximation is no longer small (measured
    // 0.65-1.6 px), which is why render/rasterizer.h's ContourPoint (docs/METHODS.md) asks for short
    // edges.
    EXPECT_GT(check.max_reprojection, 0.1);
  }
}

TEST(RenderSubpixelContour, PosedLegModelWithCrossingLegsMatchesOpenCvProjection) {
  // The tracker's view: the generated model (4,992 triangles, one closed surface per segment, the
  // segments overlapping at the joints), mid-stride seen from the side so that the legs cross and
  // one occludes the other; only the outline against the background counts.
  const LegModel model = GenerateLegModel(AnthropometricMeasures());
  LegState state(model);
  LegPose pose = model.StandingPose();
  pose.angles[kHipFlexionR] = 0.45;
  pose.angles[kKneeAngleR] = 0.35;
  pose.angles[kAnkleAngleR] = 0.1;
  pose.angles[kHipFlexionL] = -0.3;
  pose.angles[kKneeAngleL] = 0.6;
  pose.angles[kAnkleAngleL] = -0.3;
  pose.angles[kHipAdductionR] = 0.08;
  pose.angles[kHipRotationL] = 0.2;
  ASSERT_TRUE(model.WithinLimits(pose.angles));
  UpdateKinematics(model, pose, &state);
  TriMesh posed;
  PoseMeshInto(model, state, &posed);
  const std::vector<MeshTriangle>& triangles = posed.triangles;
  // From the subject's right side, slightly in front and above the knees, 2.1 m away.
  LookAtView look;
  look.eye = Eigen::Vector3d(0.45, -2.05, 0.75);
  look.target = Eigen::Vector3d(0.05, 0.0, 0.52);
  const View view(DistortedCamera(look.CamFromWorld()), posed.vertices, triangles);

  // The legs do cross: the right leg's and the left leg's silhouettes, each rendered alone, overlap.
  auto leg_mask = [&](const std::string& side) {
    std::vector<MeshTriangle> leg;
    for (size_t t = 0; t < triangles.size(); ++t) {
      const std::string& name = model.segment_name(triangles[t].segment);
      if (name != "pelvis" && name.substr(name.size() - 2) == side) leg.push_back(triangles[t]);
    }
    RasterMesh mesh = view.Mesh();
    mesh.triangles = leg;
    Rasterizer rasterizer;
    rasterizer.Render(mesh, 640, 480);
    return rasterizer.mask();
  };
  const ImageU8 right = leg_mask("_r"), left = leg_mask("_l");
  int overlap = 0;
  for (size_t i = 0; i < right.data.size(); ++i) overlap += right.data[i] != 0 && left.data[i] != 0 ? 1 : 0;
  EXPECT_GT(overlap, 500) << "the legs should overlap in the image";
  RecordProperty("leg_overlap_px", overlap);

  const ReferenceOutline straight(view.camera, view.vertices_in_world, triangles, 1);
  const ReferenceOutline curved(view.camera, view.vertices_in_world, triangles, 4);
  const ContourCheck against_straight = CheckContour(view, straight);
  const ContourCheck against_curved = CheckContour(view, curved);
  std::printf("leg model: %d reference boundaries (outer + holes)\n", straight.num_contours());
  Report("leg_model_straight_ref", against_straight);
  Report("leg_model_curved_ref", against_curved);
  EXPECT_GT(against_straight.subpixel.count, 1000);
  EXPECT_LE(against_straight.subpixel.mean, 0.1);  // the target
  EXPECT_LE(against_curved.subpixel.mean, 0.1);
  EXPECT_LT(against_straight.subpixel.max, 0.25);
  EXPECT_GT(against_straight.pixel.mean, 0.2);
  EXPECT_LT(against_straight.max_reprojection, 0.01);  // measured 5.8e-3 px
}

}  // namespace
}  // namespace legtrack
