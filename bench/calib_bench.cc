// Detection speed: images per second at 1280x1024 on a synthetic view of the reference cube
// (0.5 m edge, 2x2 tag36h11 per face, three faces visible, ~1.6 m away), decimation 1 and 2, without
// and with the edge-line corner refinement (second argument 0 / 1).
#include <benchmark/benchmark.h>

#include <Eigen/Geometry>

#include "calib/detector.h"
#include "calib/target_generator.h"
#include "calib/target_quads.h"
#include "core/camera.h"
#include "render/textured_scene.h"

namespace {

using namespace legtrack;  // NOLINT: a benchmark file

const ImageU8& CubeView() {
  static const ImageU8 image = [] {
    const CubeTargetOptions cube_options;
    const Target cube = MakeCubeTarget(cube_options, 50);
    Camera view;  // 1280x1024, f 1400 px, no distortion
    view.name = "view";
    view.width = 1280;
    view.height = 1024;
    view.fx = view.fy = 1400;
    view.cx = 639.5;
    view.cy = 511.5;
    const Eigen::Vector3d eye(1.0, -1.1, 0.8), up(0, 0, 1);
    const Eigen::Vector3d z = (-eye).normalized(), x = z.cross(up).normalized(), y = z.cross(x);
    Eigen::Matrix3d cam_from_cube;
    cam_from_cube << x.transpose(), y.transpose(), z.transpose();
    view.cam_from_world = legtrack::Rigid3d(cam_from_cube, -cam_from_cube * eye);  // the cube's frame
    TargetQuadOptions print;  // black 20, white 230 on a background of 110
    print.black = 20;
    print.white = 230;
    print.face_edge_m = cube_options.edge_length;
    TexturedScene scene;
    scene.quads = TargetQuads(cube, legtrack::Rigid3d(), print);
    scene.floor.enabled = false;
    scene.background = {110 / 255.0, 110 / 255.0, 110 / 255.0};
    return RenderTexturedScene(view, scene);
  }();
  return image;
}

void BM_DetectCube1280x1024(benchmark::State& state) {
  DetectorOptions options;
  options.decimation = static_cast<double>(state.range(0));
  options.refinement = state.range(1) ? CornerRefinement::kEdgeLines : CornerRefinement::kNone;
  TagDetector detector(TagFamily::kTag36h11, options);
  const ImageU8& image = CubeView();
  size_t tags = 0;
  for (auto _ : state) {
    const auto found = detector.Detect(image);
    tags = found.size();
    benchmark::DoNotOptimize(found.data());
  }
  state.counters["images_per_s"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["tags"] = static_cast<double>(tags);
}
BENCHMARK(BM_DetectCube1280x1024)->ArgsProduct({{1, 2}, {0, 1}})->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
