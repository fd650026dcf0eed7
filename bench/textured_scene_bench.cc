// Ray casting of textured planes through the distorted camera: a calibration-cube view (6 faces x
// 2 x 2 tags, 10 x 10-texel tag prints, on the checkered floor) at 640x480 and 1280x1024 with 4 x 4
// sub-samples, with the per-camera ray table built once (cached) or per image (uncached), and the
// cost of the table alone.
//
//   ninja -C build textured_scene_bench && build/bin/textured_scene_bench
#include <benchmark/benchmark.h>

#include <Eigen/Geometry>
#include <random>
#include <vector>

#include "render/textured_scene.h"

namespace legtrack {
namespace {

// A 0.5 m cube 3.5 m from a camera with realistic intrinsics for its size and mild distortion.
struct CubeView {
  Camera camera;
  TexturedScene scene;

  CubeView(int width, int height) {
    camera.name = "bench";
    camera.width = width;
    camera.height = height;
    camera.fx = camera.fy = 1.1 * width;
    camera.cx = 0.5 * (width - 1) + 3.1;
    camera.cy = 0.5 * (height - 1) - 2.4;
    camera.distortion = {-0.12, 0.04, 3e-4, -2e-4, 0.0};
    const Eigen::Vector3d eye(3.0, -1.6, 1.8), target(0.0, 0.0, 0.6);
    const Eigen::Vector3d z = (target - eye).normalized();
    const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
    Eigen::Matrix3d R;
    R.row(0) = x;
    R.row(1) = z.cross(x);
    R.row(2) = z;
    camera.cam_from_world = Rigid3d(R, -(R * eye));

    const double edge = 0.5, margin = 0.04, gap = 0.04;
    const double tag = 0.5 * (edge - 2 * margin - gap);
    const std::vector<TexturedFace> faces = AxisAlignedCubeFaces(Eigen::Vector3d::Constant(-0.5 * edge), edge);
    std::vector<TexturedTag> tags;
    std::vector<TagBitImage> images;
    std::mt19937 random(1);
    for (size_t f = 0; f < faces.size(); ++f) {
      const auto& c = faces[f].corners_in_target;
      const Eigen::Vector3d u = (c[1] - c[0]) / edge, v = (c[3] - c[0]) / edge;
      for (int j = 0; j < 2; ++j) {
        for (int i = 0; i < 2; ++i) {
          const Eigen::Vector3d o = c[0] + (margin + i * (tag + gap)) * u + (margin + j * (tag + gap)) * v;
          // det->p order: bottom-left, bottom-right, top-right, top-left of the print (rows along v).
          tags.push_back({static_cast<int>(tags.size()), {o + tag * v, o + tag * u + tag * v, o + tag * u, o}});
          TagBitImage bits;
          bits.texels = ImageU8(10, 10, 1, 255);
          for (int y = 1; y < 9; ++y)
            for (int x = 1; x < 9; ++x)
              bits.texels.At(x, y) = (x == 1 || x == 8 || y == 1 || y == 8 || random() % 2) ? 0 : 255;
          bits.width_at_border = 8;
          images.push_back(std::move(bits));
        }
      }
    }
    const Rigid3d world_from_target = Rigid3d::FromRotationVector(Eigen::Vector3d(0.2, -0.3, 0.6),
                                                                  Eigen::Vector3d(0.0, 0.0, 0.6));
    scene.quads = MakeTagTargetQuads(faces, tags, images, world_from_target);
  }
};

void SetCounters(benchmark::State& state, const Camera& camera, const TexturedRenderStats& stats) {
  state.counters["Mrays/s"] = benchmark::Counter(static_cast<double>(stats.num_samples) * state.iterations() * 1e-6,
                                                 benchmark::Counter::kIsRate);
  state.counters["exact_fp"] = static_cast<double>(stats.num_exact_footprints);
  state.counters["quads"] = stats.num_quads_visible;
  (void)camera;
}

void BM_CubeCached(benchmark::State& state) {
  const CubeView view(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  TexturedRenderOptions options;
  options.num_threads = static_cast<int>(state.range(2));
  const CameraRayTable rays(view.camera, options.samples_per_axis, options.num_threads);
  TexturedRenderStats stats;
  for (auto _ : state) {
    const ImageU8 image = RenderTexturedScene(rays, view.camera.cam_from_world, view.scene, options, &stats);
    benchmark::DoNotOptimize(image.data.data());
  }
  SetCounters(state, view.camera, stats);
  state.counters["table_MB"] = rays.MemoryBytes() / 1e6;
}

void BM_CubeUncached(benchmark::State& state) {
  const CubeView view(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  TexturedRenderOptions options;
  options.num_threads = static_cast<int>(state.range(2));
  TexturedRenderStats stats;
  for (auto _ : state) {
    const ImageU8 image = RenderTexturedScene(view.camera, view.scene, options, &stats);
    benchmark::DoNotOptimize(image.data.data());
  }
  SetCounters(state, view.camera, stats);
}

void BM_RayTable(benchmark::State& state) {
  const CubeView view(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  for (auto _ : state) {
    const CameraRayTable rays(view.camera, kDefaultSamplesPerAxis, static_cast<int>(state.range(2)));
    benchmark::DoNotOptimize(rays.max_normalized_radius());
  }
}

#define LEGTRACK_ARGS                                                                                  \
  ->Args({640, 480, 1})->Args({1280, 1024, 1})->Args({1280, 1024, 2})->Unit(benchmark::kMillisecond) \
      ->UseRealTime()
BENCHMARK(BM_CubeCached) LEGTRACK_ARGS;
BENCHMARK(BM_CubeUncached) LEGTRACK_ARGS;
BENCHMARK(BM_RayTable) LEGTRACK_ARGS;

}  // namespace
}  // namespace legtrack

BENCHMARK_MAIN();
