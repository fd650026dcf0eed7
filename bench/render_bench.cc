// Rasteriser throughput: the tracker's per-view silhouette + ids (+ pixel or sub-pixel contour), and all buffers with
// shading, for a closed ~5,000-triangle mesh covering about 10% of the image.
//
//   ninja -C build render_bench && build/bin/render_bench
#include <benchmark/benchmark.h>

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <utility>
#include <vector>

#include "render/mesh.h"
#include "render/rasterizer.h"

namespace legtrack {
namespace {

// An icosphere with 5,120 triangles in front of a pinhole, sized so that its silhouette covers 10% of
// a width x height image, projected once (the benchmark measures the rasteriser, not the camera).
struct Scene {
  TriMesh mesh;
  std::vector<Eigen::Vector2d> pixels;
  std::vector<double> depths;
  std::vector<Eigen::Vector3d> normals;

  Scene(int width, int height) {
    const double f = 0.9 * width, distance = 3.0;
    const double r_px = std::sqrt(0.10 * width * height / std::numbers::pi);
    const double radius = distance * std::sin(std::atan(r_px / f));
    mesh = MakeIcosphere(Eigen::Vector3d(0.05, -0.03, distance), radius, 4);
    for (const Eigen::Vector3d& v : mesh.vertices) {
      pixels.emplace_back(f * v.x() / v.z() + 0.5 * (width - 1), f * v.y() / v.z() + 0.5 * (height - 1));
      depths.push_back(v.z());
    }
    ComputeVertexNormals(mesh.vertices, mesh.triangles, &normals);
  }
  RasterMesh View() const {
    RasterMesh r;
    r.pixels = pixels;
    r.depths = depths;
    r.triangles = mesh.triangles;
    r.positions = mesh.vertices;
    r.normals_in_cam = normals;
    return r;
  }
};

void Run(benchmark::State& state, const RasterOptions& options) {
  const int width = static_cast<int>(state.range(0)), height = static_cast<int>(state.range(1));
  const Scene scene(width, height);
  Rasterizer rasterizer(options);
  const RasterMesh mesh = scene.View();
  rasterizer.Render(mesh, width, height);  // first call allocates the buffers
  for (auto _ : state) {
    const RasterStats& stats = rasterizer.Render(mesh, width, height);
    benchmark::DoNotOptimize(stats.num_covered_pixels);
  }
  state.counters["triangles"] = static_cast<double>(scene.mesh.triangles.size());
  state.counters["coverage"] = rasterizer.stats().num_covered_pixels / static_cast<double>(width * height);
  state.counters["contour_px"] = static_cast<double>(rasterizer.contour().size());
  state.counters["subpixel_points"] = static_cast<double>(rasterizer.subpixel_contour().size());
}

void BM_SilhouetteIds(benchmark::State& state) {
  RasterOptions o;  // ids and mask (the defaults), z-test on the internal 1/z buffer
  Run(state, o);
}
void BM_SilhouetteIdsContour(benchmark::State& state) {
  RasterOptions o;
  o.contour = true;
  Run(state, o);
}
void BM_SilhouetteIdsSubpixelContour(benchmark::State& state) {
  RasterOptions o;
  o.subpixel_contour = true;
  Run(state, o);
}
// The same, alternating between the mesh and its mirror winding (same edges, another triangle
// list), so that every call rebuilds the edge table: the cost of a new triangle list.
void BM_SubpixelContourNewTriangleList(benchmark::State& state) {
  const int width = static_cast<int>(state.range(0)), height = static_cast<int>(state.range(1));
  const Scene scene(width, height);
  std::vector<MeshTriangle> flipped = scene.mesh.triangles;
  for (MeshTriangle& t : flipped) std::swap(t[1], t[2]);
  RasterOptions o;
  o.subpixel_contour = true;
  Rasterizer rasterizer(o);
  RasterMesh meshes[2] = {scene.View(), scene.View()};
  meshes[1].triangles = flipped;
  int i = 0;
  for (auto _ : state) {
    const RasterStats& stats = rasterizer.Render(meshes[i], width, height);
    benchmark::DoNotOptimize(stats.num_covered_pixels);
    i = 1 - i;
  }
  state.counters["subpixel_points"] = static_cast<double>(rasterizer.subpixel_contour().size());
}
void BM_SilhouetteIdsCullBack(benchmark::State& state) {
  RasterOptions o;
  o.cull = CullMode::kBack;
  Run(state, o);
}
void BM_MaskOnly(benchmark::State& state) {
  RasterOptions o;
  o.depth = o.triangle_ids = false;
  Run(state, o);
}
void BM_AllBuffersShaded(benchmark::State& state) {
  RasterOptions o;
  o.barycentrics = o.segment_ids = o.contour = o.shading = true;
  Run(state, o);
}
void BM_SilhouetteIdsThreads(benchmark::State& state) {
  RasterOptions o;
  o.num_threads = static_cast<int>(state.range(2));
  Run(state, o);
}

#define LEGTRACK_SIZES ->Args({640, 480})->Args({1280, 1024})->Unit(benchmark::kMicrosecond)
BENCHMARK(BM_SilhouetteIds) LEGTRACK_SIZES;
BENCHMARK(BM_SilhouetteIdsContour) LEGTRACK_SIZES;
BENCHMARK(BM_SilhouetteIdsSubpixelContour) LEGTRACK_SIZES;
BENCHMARK(BM_SubpixelContourNewTriangleList)->Args({640, 480})->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_SilhouetteIdsCullBack) LEGTRACK_SIZES;
BENCHMARK(BM_MaskOnly) LEGTRACK_SIZES;
BENCHMARK(BM_AllBuffersShaded) LEGTRACK_SIZES;
BENCHMARK(BM_SilhouetteIdsThreads)->Args({1280, 1024, 2})->Unit(benchmark::kMicrosecond)->UseRealTime();

}  // namespace
}  // namespace legtrack

BENCHMARK_MAIN();
