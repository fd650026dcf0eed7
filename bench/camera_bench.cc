// Per-point cost of the camera model on the tracker's hot paths:
//   projection of a world point with all pose/point Jacobians (the solver's linearisation), and
//   pixel -> undistorted ray -> world Pluecker line (one per contour correspondence).
// Run: build/bin/camera_bench   (items_per_second = points per second)
#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include "core/camera.h"

namespace legtrack {
namespace {

constexpr int kNumPoints = 4096;

Camera BenchCamera() {
  Camera camera;
  camera.name = "bench";
  camera.width = 1280;
  camera.height = 960;
  camera.fx = 900.0;
  camera.fy = 905.5;
  camera.cx = 641.3;
  camera.cy = 478.6;
  camera.distortion = {-0.32, 0.11, 1e-3, -8e-4, -0.015};
  camera.cam_from_world = Rigid3d::FromRotationVector(Eigen::Vector3d(1.7, -0.3, 0.2), Eigen::Vector3d(0.3, 0.8, 3.1));
  return camera;
}

std::vector<Eigen::Vector3d> PointsInView(const Camera& camera) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-0.9, 0.9), depth(1.0, 6.0);
  std::vector<Eigen::Vector3d> points;
  const Rigid3d world_from_cam = camera.cam_from_world.Inverse();
  for (int i = 0; i < kNumPoints; ++i) {
    const double z = depth(rng);
    points.push_back(world_from_cam * Eigen::Vector3d(u(rng) * z, 0.75 * u(rng) * z, z));
  }
  return points;
}

void BM_Project(benchmark::State& state) {
  const Camera camera = BenchCamera();
  const std::vector<Eigen::Vector3d> points = PointsInView(camera);
  for (auto _ : state) {
    for (const Eigen::Vector3d& p : points) {
      Eigen::Vector2d pixel;
      benchmark::DoNotOptimize(camera.Project(p, &pixel));
      benchmark::DoNotOptimize(pixel);
    }
  }
  state.SetItemsProcessed(state.iterations() * kNumPoints);
}
BENCHMARK(BM_Project);

void BM_ProjectWithPointAndTwistJacobians(benchmark::State& state) {
  const Camera camera = BenchCamera();
  const std::vector<Eigen::Vector3d> points = PointsInView(camera);
  for (auto _ : state) {
    for (const Eigen::Vector3d& p : points) {
      Eigen::Vector2d pixel;
      Matrix23d J_pixel_point_world;
      Matrix26d J_pixel_twist;
      benchmark::DoNotOptimize(camera.Project(p, &pixel, &J_pixel_point_world, &J_pixel_twist));
      benchmark::DoNotOptimize(J_pixel_point_world);
      benchmark::DoNotOptimize(J_pixel_twist);
    }
  }
  state.SetItemsProcessed(state.iterations() * kNumPoints);
}
BENCHMARK(BM_ProjectWithPointAndTwistJacobians);

void BM_ProjectWithAllJacobians(benchmark::State& state) {
  const Camera camera = BenchCamera();
  const std::vector<Eigen::Vector3d> points = PointsInView(camera);
  for (auto _ : state) {
    for (const Eigen::Vector3d& p : points) {
      Eigen::Vector2d pixel;
      Matrix23d J_pixel_point_world;
      Matrix26d J_pixel_twist;
      Matrix29d J_pixel_intrinsics;
      benchmark::DoNotOptimize(
          camera.Project(p, &pixel, &J_pixel_point_world, &J_pixel_twist, &J_pixel_intrinsics));
      benchmark::DoNotOptimize(J_pixel_point_world);
      benchmark::DoNotOptimize(J_pixel_twist);
      benchmark::DoNotOptimize(J_pixel_intrinsics);
    }
  }
  state.SetItemsProcessed(state.iterations() * kNumPoints);
}
BENCHMARK(BM_ProjectWithAllJacobians);

void BM_PixelToPlueckerLine(benchmark::State& state) {
  const Camera camera = BenchCamera();
  std::vector<Eigen::Vector2d> pixels;
  for (const Eigen::Vector3d& p : PointsInView(camera)) {
    Eigen::Vector2d pixel;
    camera.Project(p, &pixel);
    pixels.push_back(pixel);
  }
  for (auto _ : state) {
    for (const Eigen::Vector2d& pixel : pixels) {
      PlueckerLine line;
      benchmark::DoNotOptimize(camera.PixelToPlueckerLine(pixel, &line));
      benchmark::DoNotOptimize(line);
    }
  }
  state.SetItemsProcessed(state.iterations() * kNumPoints);
}
BENCHMARK(BM_PixelToPlueckerLine);

}  // namespace
}  // namespace legtrack

BENCHMARK_MAIN();
