#include "render/rasterizer.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <set>
#include <utility>

#include "core/error.h"
#include "render/mesh.h"
#include "tests/render/test_scene.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

using test::Hit;
using test::Pinhole;
using test::Projected;
using ::testing::HasSubstr;

RasterOptions AllBuffers() {
  RasterOptions o;
  o.depth = o.triangle_ids = o.barycentrics = o.segment_ids = o.mask = o.coverage_count = true;
  o.contour = o.subpixel_contour = o.shading = true;
  return o;
}

// Whether two renders gave the same sub-pixel contour, point by point.
::testing::AssertionResult SameSubpixelContour(const Rasterizer& a, const Rasterizer& b) {
  const std::vector<ContourPoint>&pa = a.subpixel_contour(), &pb = b.subpixel_contour();
  if (pa.size() != pb.size()) return ::testing::AssertionFailure() << pa.size() << " vs " << pb.size() << " points";
  for (size_t i = 0; i < pa.size(); ++i) {
    if (pa[i].pixel != pb[i].pixel || pa[i].triangle != pb[i].triangle || pa[i].vertex_a != pb[i].vertex_a ||
        pa[i].vertex_b != pb[i].vertex_b || pa[i].point != pb[i].point || pa[i].normal != pb[i].normal) {
      return ::testing::AssertionFailure() << "point " << i << " differs";
    }
  }
  return ::testing::AssertionSuccess();
}

// Brute-force reference for one pixel: nearest hit, and whether the pixel is too close to call
// (centre within `edge_eps` px of a projected edge, or two surfaces within a relative depth gap of
// `depth_eps`), where snapping to 1/256 px or float depth may legitimately decide either way.
struct Reference {
  Hit nearest;
  bool ambiguous = false;
};

Reference CastPixel(const Projected& scene, const Pinhole& camera, int x, int y, double edge_eps = 0.01,
                    double depth_eps = 1e-5) {
  Reference ref;
  const Eigen::Vector3d dir = camera.Ray(x, y);
  const Eigen::Vector2d centre(x, y);
  double second = std::numeric_limits<double>::infinity();
  const auto& tris = scene.mesh.triangles;
  for (size_t t = 0; t < tris.size(); ++t) {
    const MeshTriangle& f = tris[t];
    const Eigen::Vector2d &a = scene.pixels[f[0]], &b = scene.pixels[f[1]], &c = scene.pixels[f[2]];
    if (test::SegmentDistance(centre, a, b) < edge_eps || test::SegmentDistance(centre, b, c) < edge_eps ||
        test::SegmentDistance(centre, c, a) < edge_eps) {
      ref.ambiguous = true;
    }
    Hit hit;
    if (test::IntersectRayTriangle(Eigen::Vector3d::Zero(), dir, scene.mesh.vertices[f[0]],
                                      scene.mesh.vertices[f[1]], scene.mesh.vertices[f[2]], &hit)) {
      hit.triangle = static_cast<int>(t);
      if (hit.t < ref.nearest.t) {
        second = ref.nearest.t;
        ref.nearest = hit;
      } else {
        second = std::min(second, hit.t);
      }
    }
  }
  if (std::isfinite(second) && (second - ref.nearest.t) < depth_eps * ref.nearest.t) ref.ambiguous = true;
  return ref;
}

TEST(RenderRasterizer, DefaultOptionsValidate) {
  EXPECT_NO_THROW(RasterOptions().Validate());
  RasterOptions o;
  o.near = 0.0;
  EXPECT_THAT(test::ErrorOf([&] { o.Validate(); }), HasSubstr("RasterOptions.near = 0: must be a finite depth > 0"));
  EXPECT_THROW(Rasterizer{o}, InputError);
  o = RasterOptions();
  o.num_threads = 0;
  EXPECT_THAT(test::ErrorOf([&] { o.Validate(); }), HasSubstr("RasterOptions.num_threads = 0: must be >= 1"));
  o = RasterOptions();
  o.shading_options.light_direction_in_cam.setZero();
  EXPECT_THAT(test::ErrorOf([&] { o.Validate(); }), HasSubstr("RasterOptions.shading_options.light_direction_in_cam"));
}

TEST(RenderRasterizer, CullModeNamesRoundTrip) {
  for (CullMode m : {CullMode::kNone, CullMode::kBack, CullMode::kFront}) {
    EXPECT_EQ(StringToCullMode(CullModeToString(m)), m);
  }
  EXPECT_THROW(StringToCullMode("sideways"), InputError);
}

TEST(RenderRasterizer, IdsDepthAndBarycentricsMatchBruteForceRayCasting) {
  const Pinhole camera{170.0, 160.0, 79.3, 60.6};
  const Projected scene(test::MakeOcclusionScene(150, 7), camera);
  const int w = 160, h = 120;
  Rasterizer rasterizer(AllBuffers());
  RasterMesh mesh = scene.View();
  rasterizer.Render(mesh, w, h);
  int ambiguous = 0, covered = 0, occluded_hits = 0;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const Reference ref = CastPixel(scene, camera, x, y);
      if (ref.ambiguous) {
        ++ambiguous;
        continue;
      }
      const int id = rasterizer.triangle_ids().At(x, y);
      ASSERT_EQ(id, ref.nearest.triangle) << "pixel " << x << ", " << y;
      EXPECT_EQ(rasterizer.mask().At(x, y), id >= 0 ? 255 : 0);
      if (id < 0) {
        EXPECT_EQ(rasterizer.depth().At(x, y), std::numeric_limits<float>::infinity());
        EXPECT_EQ(rasterizer.segment_ids().At(x, y), -1);
        continue;
      }
      ++covered;
      occluded_hits += rasterizer.coverage_count().At(x, y) > 1 ? 1 : 0;
      const double z = rasterizer.depth().At(x, y);
      EXPECT_LT(std::abs(z - ref.nearest.t) / ref.nearest.t, 1e-5) << "pixel " << x << ", " << y;
      EXPECT_EQ(rasterizer.segment_ids().At(x, y), scene.mesh.triangles[id].segment);
      // The barycentrics reconstruct the ray's hit point.
      const MeshTriangle& f = scene.mesh.triangles[id];
      const Eigen::Vector3f b = Eigen::Map<const Eigen::Vector3f>(rasterizer.barycentrics().Pixel(x, y));
      EXPECT_NEAR(b.sum(), 1.0f, 1e-5f);
      const Eigen::Vector3d point = b[0] * scene.mesh.vertices[f[0]] + b[1] * scene.mesh.vertices[f[1]] +
                                    b[2] * scene.mesh.vertices[f[2]];
      const Eigen::Vector3d hit = ref.nearest.t * camera.Ray(x, y);
      EXPECT_LT((point - hit).norm(), 1e-5 * ref.nearest.t) << "pixel " << x << ", " << y;
    }
  }
  // The scene is meant to test something: most pixels are decidable, many covered, many occluded.
  EXPECT_LT(ambiguous, w * h / 50) << ambiguous << " ambiguous pixels";
  EXPECT_GT(covered, w * h / 3);
  EXPECT_GT(occluded_hits, w * h / 10);
  RecordProperty("ambiguous_pixels", ambiguous);
}

// A square [x0, x1] x [y0, y1] tiled by a grid of triangles (random diagonals, random windings), with
// interior vertices optionally jittered.
TriMesh TiledSquare(double x0, double y0, double x1, double y1, int n, double jitter, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-jitter, jitter);
  std::bernoulli_distribution coin(0.5);
  TriMesh mesh;
  for (int j = 0; j <= n; ++j) {
    for (int i = 0; i <= n; ++i) {
      const bool interior = i > 0 && j > 0 && i < n && j < n;
      const double dx = interior ? u(rng) : 0.0, dy = interior ? u(rng) : 0.0;
      mesh.vertices.emplace_back(x0 + (x1 - x0) * i / n + dx, y0 + (y1 - y0) * j / n + dy, 0.0);
    }
  }
  auto at = [n](int i, int j) { return j * (n + 1) + i; };
  auto add = [&](int a, int b, int c) {
    if (coin(rng)) std::swap(b, c);
    mesh.triangles.emplace_back(a, b, c);
  };
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      if (coin(rng)) {
        add(at(i, j), at(i + 1, j), at(i + 1, j + 1));
        add(at(i, j), at(i + 1, j + 1), at(i, j + 1));
      } else {
        add(at(i, j), at(i + 1, j), at(i, j + 1));
        add(at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
      }
    }
  }
  return mesh;
}

void ExpectTiledSquareCoveredOnce(const TriMesh& tiling, int w, int h, int px0, int py0, int px1, int py1) {
  std::vector<Eigen::Vector2d> pixels;
  std::vector<double> depths;
  for (const Eigen::Vector3d& v : tiling.vertices) {
    pixels.emplace_back(v.x(), v.y());
    depths.push_back(2.0 + 0.001 * v.x());  // a slanted plane
  }
  RasterOptions o;
  o.coverage_count = true;
  Rasterizer rasterizer(o);
  RasterMesh mesh;
  mesh.pixels = pixels;
  mesh.depths = depths;
  mesh.triangles = tiling.triangles;
  const RasterStats& stats = rasterizer.Render(mesh, w, h);
  int errors = 0;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const bool inside = x >= px0 && x <= px1 && y >= py0 && y <= py1;
      const int count = rasterizer.coverage_count().At(x, y);
      if (count != (inside ? 1 : 0)) {
        if (++errors < 10) ADD_FAILURE() << "pixel " << x << ", " << y << " covered " << count << " times";
      }
    }
  }
  EXPECT_EQ(errors, 0);
  EXPECT_EQ(stats.num_fragments, static_cast<int64_t>(px1 - px0 + 1) * (py1 - py0 + 1));
  EXPECT_EQ(stats.num_covered_pixels, (px1 - px0 + 1) * (py1 - py0 + 1));
}

TEST(RenderRasterizer, TilingWithEdgesThroughPixelCentresCoversEveryPixelOnce) {
  // Vertices on pixel centres, edges along rows, columns and diagonals through centres: every
  // tie of the fill rule occurs. Top-left rule: the square [20, 100] covers centres 20..99.
  ExpectTiledSquareCoveredOnce(TiledSquare(20.0, 20.0, 100.0, 100.0, 16, 0.0, 1), 128, 128, 20, 20, 99, 99);
}

TEST(RenderRasterizer, JitteredTilingCoversEveryPixelOnce) {
  // Irregular triangles: interior vertices jittered by up to 0.7 of their ~3 px spacing (any more
  // could fold a triangle over its neighbour, and the tiling would overlap by construction).
  ExpectTiledSquareCoveredOnce(TiledSquare(10.3, 12.7, 110.6, 96.2, 33, 0.7, 2), 128, 128, 11, 13, 110, 96);
}

TEST(RenderRasterizer, FanAroundAPixelCentreCoversItOnce) {
  // 12 triangles meeting at the centre of pixel (50, 50).
  TriMesh fan;
  fan.vertices.emplace_back(50.0, 50.0, 0.0);
  for (int k = 0; k < 12; ++k) {
    const double a = 2.0 * M_PI * k / 12.0;
    fan.vertices.emplace_back(50.0 + 30.0 * std::cos(a), 50.0 + 30.0 * std::sin(a), 0.0);
  }
  for (int k = 0; k < 12; ++k) fan.triangles.emplace_back(0, 1 + k, 1 + (k + 1) % 12);
  std::vector<Eigen::Vector2d> pixels;
  std::vector<double> depths(fan.vertices.size(), 1.0);
  for (const Eigen::Vector3d& v : fan.vertices) pixels.emplace_back(v.x(), v.y());
  RasterOptions o;
  o.coverage_count = true;
  Rasterizer rasterizer(o);
  RasterMesh mesh{pixels, depths, fan.triangles, {}, {}};
  rasterizer.Render(mesh, 100, 100);
  EXPECT_EQ(rasterizer.coverage_count().At(50, 50), 1);
  for (int d = 1; d < 20; ++d) {  // along the spokes at 0 and 90 degrees too
    EXPECT_EQ(rasterizer.coverage_count().At(50 + d, 50), 1);
    EXPECT_EQ(rasterizer.coverage_count().At(50, 50 + d), 1);
    EXPECT_EQ(rasterizer.coverage_count().At(50 - d, 50), 1);
    EXPECT_EQ(rasterizer.coverage_count().At(50, 50 - d), 1);
  }
}

std::set<std::pair<int, int>> BoundaryPixels(const ImageI32& ids, bool border_outside) {
  std::set<std::pair<int, int>> out;
  for (int y = 0; y < ids.height; ++y) {
    for (int x = 0; x < ids.width; ++x) {
      if (ids.At(x, y) < 0) continue;
      bool boundary = false;
      const int nx[4] = {x - 1, x + 1, x, x}, ny[4] = {y, y, y - 1, y + 1};
      for (int k = 0; k < 4; ++k) {
        boundary = boundary || (ids.Contains(nx[k], ny[k]) ? ids.At(nx[k], ny[k]) < 0 : border_outside);
      }
      if (boundary) out.emplace(x, y);
    }
  }
  return out;
}

TEST(RenderContour, ContourPixelsAreTheMaskBoundaryAndProjectBack) {
  const Pinhole camera;
  TriMesh scene = MakeIcosphere(Eigen::Vector3d(-0.2, 0.1, 2.5), 0.5, 4);
  scene.Append(MakeCapsule(Eigen::Vector3d(0.3, -0.2, 2.0), 0.12, 0.5, 24, 4, 4), 3);
  const Projected projected(scene, camera);
  RasterOptions o;
  o.contour = true;
  Rasterizer rasterizer(o);
  rasterizer.Render(projected.View(), 640, 480);
  const auto expected = BoundaryPixels(rasterizer.triangle_ids(), false);
  std::set<std::pair<int, int>> got;
  double max_reprojection = 0.0;
  for (const ContourPixel& c : rasterizer.contour()) {
    got.emplace(c.x, c.y);
    EXPECT_EQ(c.triangle, rasterizer.triangle_ids().At(c.x, c.y));
    EXPECT_EQ(c.segment, scene.triangles[c.triangle].segment);
    EXPECT_GE(c.barycentric.minCoeff(), 0.0);
    EXPECT_NEAR(c.barycentric.sum(), 1.0, 1e-12);
    max_reprojection = std::max(max_reprojection, (camera.Project(c.point) - Eigen::Vector2d(c.x, c.y)).norm());
    EXPECT_NE(c.outside_neighbours, 0);
  }
  EXPECT_EQ(got.size(), rasterizer.contour().size()) << "duplicates";
  EXPECT_EQ(got, expected);
  EXPECT_GT(expected.size(), 500u);
  // The point is the surface point seen through the pixel centre: back on the centre to within the
  // 1/256 px snapping (the contract promised to the tracker is 1 px).
  EXPECT_LT(max_reprojection, 0.01);
}

TEST(RenderContour, ImageBorderCountsAsOutsideOnlyWhenAsked) {
  const Pinhole camera;
  const Projected projected(MakeIcosphere(Eigen::Vector3d(-0.8, 0.0, 1.5), 0.5, 3), camera);  // cut by x = 0
  for (bool border_outside : {false, true}) {
    RasterOptions o;
    o.contour = true;
    o.image_border_is_outside = border_outside;
    Rasterizer rasterizer(o);
    rasterizer.Render(projected.View(), 640, 480);
    ASSERT_GT(rasterizer.triangle_ids().At(0, 240), -1) << "the sphere must reach the border";
    std::set<std::pair<int, int>> got;
    for (const ContourPixel& c : rasterizer.contour()) got.emplace(c.x, c.y);
    EXPECT_EQ(got, BoundaryPixels(rasterizer.triangle_ids(), border_outside));
    EXPECT_EQ(got.count({0, 240}), border_outside ? 1u : 0u);
  }
}

// Signed image distance (pixels, negative inside) of pixel centre (u, v) from the outline of a sphere:
// first-order distance g / |grad g| of the cone g(u, v) = |c|^2 |r|^2 - (r.c)^2 - R^2 |r|^2.
double SphereOutlineDistance(const Pinhole& camera, const Eigen::Vector3d& c, double radius, double u, double v) {
  auto g = [&](double uu, double vv) {
    const Eigen::Vector3d r = camera.Ray(uu, vv);
    return c.squaredNorm() * r.squaredNorm() - std::pow(r.dot(c), 2) - radius * radius * r.squaredNorm();
  };
  const double h = 1e-3;
  const Eigen::Vector2d grad((g(u + h, v) - g(u - h, v)) / (2 * h), (g(u, v + h) - g(u, v - h)) / (2 * h));
  return g(u, v) / grad.norm();
}

TEST(RenderContour, TessellatedSphereSilhouetteMatchesTheAnalyticEllipse) {
  // Icosphere with 81,920 triangles: its polygonal outline lies inside the true one by at most
  // R (1 - cos(edge angle / 2)) projected, about 0.01 px here. Stated tolerance: every pixel centre
  // farther than 0.05 px from the analytic outline is classified as the analytic cone says, and the
  // covered area equals the count of centres inside the analytic outline up to those near it.
  const Pinhole camera{600.0, 600.0, 319.5, 239.5};
  for (const Eigen::Vector3d& centre : {Eigen::Vector3d(0.0, 0.0, 2.0), Eigen::Vector3d(0.45, -0.3, 1.8)}) {
    const double radius = 0.3;
    const Projected sphere(MakeIcosphere(centre, radius, 6), camera);
    RasterOptions o;
    o.depth = o.triangle_ids = false;  // mask only: the fast path without a z-buffer
    Rasterizer rasterizer(o);
    rasterizer.Render(sphere.View(), 640, 480);
    int mismatches = 0, near_outline = 0, analytic_inside = 0;
    double max_inside_miss = 0.0;  // distance of uncovered centres inside the analytic outline
    for (int y = 0; y < 480; ++y) {
      for (int x = 0; x < 640; ++x) {
        const double d = SphereOutlineDistance(camera, centre, radius, x, y);
        const bool covered = rasterizer.mask().At(x, y) != 0;
        analytic_inside += d < 0.0 ? 1 : 0;
        if (covered != (d < 0.0)) max_inside_miss = std::max(max_inside_miss, std::abs(d));
        if (std::abs(d) < 0.05) {
          ++near_outline;
        } else if (covered != (d < 0.0)) {
          ++mismatches;
        }
      }
    }
    EXPECT_EQ(mismatches, 0) << "centre " << centre.transpose();
    EXPECT_LT(max_inside_miss, 0.05);
    EXPECT_LE(std::abs(rasterizer.stats().num_covered_pixels - analytic_inside), near_outline);
    if (centre.x() == 0.0) {
      // On the axis the outline is a circle of radius f R / sqrt(d^2 - R^2); area within 0.2 %.
      const double r_px = 600.0 * radius / std::sqrt(centre.squaredNorm() - radius * radius);
      EXPECT_NEAR(rasterizer.stats().num_covered_pixels / (M_PI * r_px * r_px), 1.0, 2e-3);
    }
  }
}

TEST(RenderRasterizer, MaskOnlyPathEqualsTheZBufferedMask) {
  const Pinhole camera;
  const Projected scene(test::MakeOcclusionScene(100, 3), camera);
  RasterOptions mask_only;
  mask_only.depth = mask_only.triangle_ids = false;
  Rasterizer a(mask_only), b;
  a.Render(scene.View(), 640, 480);
  b.Render(scene.View(), 640, 480);
  EXPECT_TRUE(a.mask() == b.mask());
  EXPECT_EQ(a.stats().num_covered_pixels, b.stats().num_covered_pixels);
  EXPECT_TRUE(a.depth().empty());
}

TEST(RenderRasterizer, ThreadsGiveIdenticalBuffers) {
  const Pinhole camera;
  const Projected scene(test::MakeOcclusionScene(300, 11), camera);
  RasterOptions o = AllBuffers();
  Rasterizer one(o);
  o.num_threads = 3;
  Rasterizer three(o);
  one.Render(scene.View(), 640, 480);
  three.Render(scene.View(), 640, 480);
  EXPECT_TRUE(one.depth() == three.depth());
  EXPECT_TRUE(one.triangle_ids() == three.triangle_ids());
  EXPECT_TRUE(one.barycentrics() == three.barycentrics());
  EXPECT_TRUE(one.segment_ids() == three.segment_ids());
  EXPECT_TRUE(one.shaded() == three.shaded());
  EXPECT_EQ(one.contour().size(), three.contour().size());
  EXPECT_TRUE(SameSubpixelContour(one, three));
  EXPECT_GT(one.subpixel_contour().size(), 500u);
  const RasterStats &s1 = one.stats(), &s3 = three.stats();
  EXPECT_EQ(s1.num_drawn, s3.num_drawn);
  EXPECT_EQ(s1.num_fragments, s3.num_fragments);
  EXPECT_EQ(s1.num_covered_pixels, s3.num_covered_pixels);
  EXPECT_EQ(s1.num_culled + s1.num_degenerate + s1.num_skipped_near, s3.num_culled + s3.num_degenerate + s3.num_skipped_near);
}

TEST(RenderRasterizer, ReusedBuffersEqualAFreshRender) {
  // Big scene, then a small one: the dirty-rectangle clearing must leave nothing of the first.
  const Pinhole camera;
  const Projected big(test::MakeOcclusionScene(200, 5), camera);
  const Projected small(MakeIcosphere(Eigen::Vector3d(0.1, 0.0, 3.0), 0.2, 3), camera);
  ImageU8 background = MakeBgrImage(640, 480, Bgr8::FromRgb(1, 2, 3));
  Rasterizer reused(AllBuffers()), fresh(AllBuffers());
  reused.Render(big.View(), 640, 480, &background);  // a background image, then none
  reused.Render(small.View(), 640, 480);
  fresh.Render(small.View(), 640, 480);
  EXPECT_TRUE(reused.depth() == fresh.depth());
  EXPECT_TRUE(reused.triangle_ids() == fresh.triangle_ids());
  EXPECT_TRUE(reused.barycentrics() == fresh.barycentrics());
  EXPECT_TRUE(reused.segment_ids() == fresh.segment_ids());
  EXPECT_TRUE(reused.mask() == fresh.mask());
  EXPECT_TRUE(reused.coverage_count() == fresh.coverage_count());
  EXPECT_TRUE(reused.shaded() == fresh.shaded());
  EXPECT_TRUE(SameSubpixelContour(reused, fresh));  // the edge table follows the triangle list
  // A different size, then back.
  reused.Render(small.View(), 320, 240);
  reused.Render(small.View(), 640, 480);
  EXPECT_TRUE(reused.triangle_ids() == fresh.triangle_ids());
  EXPECT_TRUE(SameSubpixelContour(reused, fresh));
  // The same number of triangles with other vertex indices (the vertices renumbered): the edge table
  // must be rebuilt, not reused because the size matches.
  TriMesh renumbered = small.mesh;
  const int n = static_cast<int>(renumbered.vertices.size());
  for (int v = 0; v < n; ++v) renumbered.vertices[(v * 7 + 3) % n] = small.mesh.vertices[v];  // n = 642, 7 coprime
  for (MeshTriangle& t : renumbered.triangles) {
    for (int k = 0; k < 3; ++k) t[k] = (t[k] * 7 + 3) % n;
  }
  const Projected other(renumbered, camera);
  Rasterizer fresh_other(AllBuffers());
  reused.Render(other.View(), 640, 480);
  fresh_other.Render(other.View(), 640, 480);
  EXPECT_TRUE(SameSubpixelContour(reused, fresh_other));
  EXPECT_EQ(reused.subpixel_contour().size(), fresh.subpixel_contour().size());
}

TEST(RenderContour, SubpixelPointsLieOnTheEdgesAroundAHoleOfSkippedTriangles) {
  // A tiled square with one interior vertex in front of the near plane: the triangles around it are
  // skipped, their neighbours' edges bound a hole, and every boundary pair (outer and hole) gets a
  // point exactly on a mesh edge that has a drawn triangle on one side only.
  const TriMesh tiling = TiledSquare(10.3, 12.7, 110.6, 96.2, 8, 2.0, 4);
  std::vector<Eigen::Vector2d> pixels;
  std::vector<double> depths;
  for (const Eigen::Vector3d& v : tiling.vertices) {
    pixels.emplace_back(v.x(), v.y());
    depths.push_back(2.0 + 0.003 * v.y());
  }
  const int hole_vertex = 4 * 9 + 4;  // the middle of the 9 x 9 vertex grid
  depths[hole_vertex] = 1e-4;
  RasterOptions o;
  o.subpixel_contour = true;
  Rasterizer rasterizer(o);
  RasterMesh mesh;
  mesh.pixels = pixels;
  mesh.depths = depths;
  mesh.triangles = tiling.triangles;
  mesh.positions = tiling.vertices;
  const RasterStats& stats = rasterizer.Render(mesh, 128, 128);
  EXPECT_GT(stats.num_skipped_near, 3);
  EXPECT_EQ(rasterizer.triangle_ids().At(static_cast<int>(pixels[hole_vertex].x()),
                                         static_cast<int>(pixels[hole_vertex].y())), -1);
  EXPECT_EQ(stats.num_unresolved_pairs, 0);
  EXPECT_EQ(static_cast<int>(rasterizer.subpixel_contour().size()), stats.num_boundary_pairs);
  int on_hole = 0;  // the outer border is 50 px from the hole vertex, the hole's edges about 12 px
  for (const ContourPoint& p : rasterizer.subpixel_contour()) {
    EXPECT_LT(test::SegmentDistance(p.pixel, pixels[p.vertex_a], pixels[p.vertex_b]), 1e-9);
    on_hole += (p.pixel - pixels[hole_vertex]).norm() < 25.0 ? 1 : 0;
    // The 3-D parameter is the perspective-correct one of the image point: 1/z linear along the chord.
    const Eigen::Vector2d chord = pixels[p.vertex_b] - pixels[p.vertex_a];
    const double u = (p.pixel - pixels[p.vertex_a]).dot(chord) / chord.squaredNorm();
    const double za = depths[p.vertex_a], zb = depths[p.vertex_b];
    EXPECT_NEAR(p.edge_parameter, (u / zb) / ((1.0 - u) / za + u / zb), 1e-12);
    EXPECT_LT((p.point - ((1.0 - p.edge_parameter) * tiling.vertices[p.vertex_a] +
                          p.edge_parameter * tiling.vertices[p.vertex_b])).norm(), 1e-12);
  }
  // The hole's outline is about 75 px long: about as many pairs (|dx| + |dy| per step).
  EXPECT_GT(on_hole, 60);
  RecordProperty("hole_points", on_hole);
}

TEST(RenderRasterizer, BackFaceCullingKeepsTheVisibleSurfaceOfAClosedMesh) {
  const Pinhole camera;
  const Projected sphere(MakeIcosphere(Eigen::Vector3d(0.1, 0.0, 2.0), 0.4, 3), camera);
  RasterOptions o;
  o.depth = true;
  Rasterizer none(o);
  o.cull = CullMode::kBack;
  Rasterizer back(o);
  o.cull = CullMode::kFront;
  Rasterizer front(o);
  none.Render(sphere.View(), 640, 480);
  back.Render(sphere.View(), 640, 480);
  front.Render(sphere.View(), 640, 480);
  // Without culling the visible surface is the front half too, except where a front and a back face
  // meet on the silhouette at the same float depth (a tie: the first drawn stays).
  int ties = 0;
  for (size_t i = 0; i < none.triangle_ids().data.size(); ++i) {
    if (none.triangle_ids().data[i] != back.triangle_ids().data[i]) {
      ++ties;
      EXPECT_NEAR(none.depth().data[i], back.depth().data[i], 1e-6 * back.depth().data[i]) << "pixel " << i;
    }
  }
  EXPECT_LT(ties, 20);
  EXPECT_GT(back.stats().num_culled, sphere.mesh.triangles.size() / 3);
  EXPECT_TRUE(none.mask() == front.mask());  // the back half has the same outline...
  const int x = static_cast<int>(camera.Project(Eigen::Vector3d(0.1, 0.0, 2.0)).x());
  EXPECT_GT(front.depth().At(x, 242), 2.3);  // ...but lies behind the centre
  EXPECT_LT(back.depth().At(x, 242), 1.7);
}

TEST(RenderRasterizer, NearAndGuardBandTrianglesAreSkippedAndCounted) {
  std::vector<Eigen::Vector2d> pixels = {{10, 10}, {50, 10}, {10, 50}, {60, 60}, {2e6, 60}, {60, 90}};
  std::vector<double> depths = {1.0, 1.0, 1e-4, 1.0, 1.0, 1.0};
  std::vector<MeshTriangle> triangles = {{0, 1, 2}, {3, 4, 5}, {0, 1, 3}, {0, 0, 1}};
  Rasterizer rasterizer;
  const RasterStats& s = rasterizer.Render(RasterMesh{pixels, depths, triangles, {}, {}}, 100, 100);
  EXPECT_EQ(s.num_skipped_near, 1);
  EXPECT_EQ(s.num_skipped_guard_band, 1);
  EXPECT_EQ(s.num_degenerate, 1);
  EXPECT_EQ(s.num_drawn, 1);
  EXPECT_EQ(rasterizer.triangle_ids().At(12, 40), -1);  // in the near triangle only
  EXPECT_EQ(rasterizer.triangle_ids().At(40, 15), 2);
}

TEST(RenderRasterizer, BadMeshesGiveInputErrors) {
  std::vector<Eigen::Vector2d> pixels = {{10, 10}, {50, 10}, {10, 50}};
  std::vector<double> depths = {1.0, 1.0, 1.0};
  std::vector<double> short_depths = {1.0, 1.0};
  std::vector<MeshTriangle> bad = {{0, 1, 3}};
  std::vector<MeshTriangle> good = {{0, 1, 2}};
  std::vector<MeshTriangle> negative = {{0, 1, 2, -2}};
  Rasterizer rasterizer;
  EXPECT_THROW(rasterizer.Render(RasterMesh{pixels, depths, bad, {}, {}}, 64, 64), InputError);
  EXPECT_THROW(rasterizer.Render(RasterMesh{pixels, short_depths, good, {}, {}}, 64, 64), InputError);
  EXPECT_THROW(rasterizer.Render(RasterMesh{pixels, depths, negative, {}, {}}, 64, 64), InputError);
  RasterOptions o;
  o.contour = true;
  Rasterizer with_contour(o);
  EXPECT_THROW(with_contour.Render(RasterMesh{pixels, depths, good, {}, {}}, 64, 64), InputError);
  ImageU8 wrong_size(10, 10, 3);
  EXPECT_THROW(rasterizer.Render(RasterMesh{pixels, depths, good, {}, {}}, 64, 64, &wrong_size), InputError);
}

TEST(RenderContour, SubpixelContourAroundAnEdgeSharedByThreeTriangles) {
  // A non-manifold "book": three triangles on the edge (40.3, 20.2)-(40.6, 100.1), pages to the left,
  // right and right again (overlapping): the shared edge is interior, the outline is the pages' rims.
  std::vector<Eigen::Vector2d> pixels = {{40.3, 20.2}, {40.6, 100.1}, {10.2, 60.7}, {90.4, 61.3}, {70.8, 30.6}};
  std::vector<Eigen::Vector3d> positions;
  for (const Eigen::Vector2d& p : pixels) positions.emplace_back(p.x(), p.y(), 0.0);
  std::vector<double> depths(pixels.size(), 2.0);
  std::vector<MeshTriangle> triangles = {{0, 1, 2}, {0, 3, 1}, {0, 4, 1}};
  RasterOptions o;
  o.subpixel_contour = true;
  Rasterizer rasterizer(o);
  const RasterStats& stats = rasterizer.Render(RasterMesh{pixels, depths, triangles, positions, {}}, 128, 128);
  EXPECT_EQ(stats.num_unresolved_pairs, 0);
  EXPECT_EQ(static_cast<int>(rasterizer.subpixel_contour().size()), stats.num_boundary_pairs);
  EXPECT_GT(stats.num_boundary_pairs, 200);
  for (const ContourPoint& p : rasterizer.subpixel_contour()) {
    EXPECT_LT(test::SegmentDistance(p.pixel, pixels[p.vertex_a], pixels[p.vertex_b]), 1e-9);
    EXPECT_FALSE(p.vertex_a == 0 && p.vertex_b == 1) << "the shared edge is inside the outline";
  }
}

TEST(RenderRasterizer, LambertShadingOfAQuadFacingTheLight) {
  // A quad at z = 2 with normals towards the camera, lit head-on: albedo * (ambient + diffuse).
  std::vector<Eigen::Vector2d> pixels = {{10, 10}, {50, 10}, {50, 50}, {10, 50}};
  std::vector<double> depths(4, 2.0);
  std::vector<MeshTriangle> triangles = {{0, 1, 2, 0}, {0, 2, 3, 1}};
  std::vector<Eigen::Vector3d> normals(4, Eigen::Vector3d(0, 0, -1));
  RasterOptions o;
  o.shading = true;
  o.shading_options.light_direction_in_cam = Eigen::Vector3d(0, 0, -1);
  o.shading_options.ambient = 0.2;
  o.shading_options.diffuse = 0.6;
  o.shading_options.segment_colours = {Bgr8::FromRgb(200, 100, 50), Bgr8::FromRgb(10, 20, 250)};
  o.shading_options.background = Bgr8::FromRgb(7, 8, 9);
  Rasterizer rasterizer(o);
  rasterizer.Render(RasterMesh{pixels, depths, triangles, {}, normals}, 64, 64);
  EXPECT_EQ(rasterizer.shaded().Bgr(40, 20), (Bgr8::FromRgb(160, 80, 40)));
  EXPECT_EQ(rasterizer.shaded().Bgr(20, 40), (Bgr8::FromRgb(8, 16, 200)));
  EXPECT_EQ(rasterizer.shaded().Bgr(60, 60), (Bgr8::FromRgb(7, 8, 9)));
  // Tilted normals 60 degrees away from the light: half the diffuse part.
  std::vector<Eigen::Vector3d> tilted(4, Eigen::Vector3d(std::sin(M_PI / 3), 0, -std::cos(M_PI / 3)));
  ImageU8 background = MakeBgrImage(64, 64, Bgr8::FromRgb(1, 1, 1));
  rasterizer.Render(RasterMesh{pixels, depths, triangles, {}, tilted}, 64, 64, &background);
  EXPECT_EQ(rasterizer.shaded().Bgr(40, 20), (Bgr8::FromRgb(100, 50, 25)));
  EXPECT_EQ(rasterizer.shaded().Bgr(60, 60), (Bgr8::FromRgb(1, 1, 1)));
}

}  // namespace
}  // namespace legtrack
