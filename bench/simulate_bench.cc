// Frames per second per camera of the simulator at 640x480 (4-camera ring, the default subject with
// trunk and arms, supersample 3): one view = pose the body, rasterise it at 3x, composite it over the
// lab, apply the preset's disturbances. File writing (PNG encoding) is not included; the lab
// background is rendered once per camera before timing. items_per_second = views per second on one
// thread = frames per second per camera.
#include <benchmark/benchmark.h>

#include "sim/scenario.h"
#include "sim/session_simulator.h"

namespace legtrack {
namespace {

void RenderViews(benchmark::State& state, ScenarioPreset preset) {
  ScenarioOptions scenario = ScenarioForPreset(preset);
  scenario.num_frames = 60;
  scenario.num_threads = 1;
  const SessionScene scene(scenario);
  auto workspace = scene.NewWorkspace();
  RenderedView view;
  ImageU8 disturbed;
  DisturbanceReport report;
  const int cameras = static_cast<int>(scene.rig().cameras.size());
  int k = 0;
  for (auto _ : state) {
    scene.RenderView(k % cameras, (k / cameras) % scenario.num_frames, workspace.get(), &view, &disturbed, &report);
    benchmark::DoNotOptimize(disturbed.data.data());
    ++k;
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["triangles"] = scene.body().num_triangles();
}

void BM_SimulateViewClean(benchmark::State& state) { RenderViews(state, ScenarioPreset::kClean); }
void BM_SimulateViewNoise25(benchmark::State& state) { RenderViews(state, ScenarioPreset::kNoise25); }
BENCHMARK(BM_SimulateViewClean)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SimulateViewNoise25)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace legtrack

BENCHMARK_MAIN();
