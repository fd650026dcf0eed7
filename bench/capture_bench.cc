// Reading speed of the marker recording readers, in frames per second (items_per_second), on the real
// files in ../shared/data/mocap. Skips (with a message) when the folder is absent.
#include <filesystem>
#include <string>

#include <benchmark/benchmark.h>

#include "capture/c3d.h"
#include "capture/trc.h"
#include "core/atomic_file.h"
#include "core/data_dir.h"

namespace legtrack {
namespace {

std::filesystem::path MocapFile(const char* relative) {
  const auto root = SharedDataDir();
  if (!root) return {};
  const auto path = *root / "mocap" / relative;
  return std::filesystem::exists(path) ? path : std::filesystem::path();
}

void SkipNoData(benchmark::State& state) {
  state.SkipWithError(("shared data not found: " + (SharedDataDirSearched() / "mocap").string()).c_str());
}

// Whole-file read of walking2.c3d (1249 frames x 44 points, float, 12 analog channels skipped).
void BM_ReadC3dWalking2(benchmark::State& state) {
  const auto path = MocapFile("opensim_core_c3d_walking2/walking2.c3d");
  if (path.empty()) return SkipNoData(state);
  int64_t frames = 0;
  for (auto _ : state) {
    const MarkerRecording r = ReadC3d(path);
    frames += r.NumFrames();
    benchmark::DoNotOptimize(r.Position(r.NumFrames() - 1, 0));
  }
  state.SetItemsProcessed(frames);
}
BENCHMARK(BM_ReadC3dWalking2)->Unit(benchmark::kMillisecond);

// Parsing only (file already in memory), walking2.c3d.
void BM_ParseC3dWalking2(benchmark::State& state) {
  const auto path = MocapFile("opensim_core_c3d_walking2/walking2.c3d");
  if (path.empty()) return SkipNoData(state);
  const std::string bytes = ReadFileToString(path);
  int64_t frames = 0;
  for (auto _ : state) {
    const MarkerRecording r = ParseC3d(bytes, path);
    frames += r.NumFrames();
    benchmark::DoNotOptimize(r.Position(0, 0));
  }
  state.SetItemsProcessed(frames);
}
BENCHMARK(BM_ParseC3dWalking2)->Unit(benchmark::kMillisecond);

// Parsing only (file already in memory), Vicon PiG trial with 193 points incl. angles.
void BM_ParseC3dViconPiG(benchmark::State& state) {
  const auto path = MocapFile("vicon_pig_BELT_C/PiG_Motion-FlatFoot-Full.c3d");
  if (path.empty()) return SkipNoData(state);
  const std::string bytes = ReadFileToString(path);
  int64_t frames = 0;
  for (auto _ : state) {
    const MarkerRecording r = ParseC3d(bytes, path);
    frames += r.NumFrames();
    benchmark::DoNotOptimize(r.Position(0, 0));
  }
  state.SetItemsProcessed(frames);
}
BENCHMARK(BM_ParseC3dViconPiG)->Unit(benchmark::kMillisecond);

// Whole-file read of a TRC: the running trial (510 frames x 42 markers, mm, Y up).
void BM_ReadTrcRun(benchmark::State& state) {
  const auto path = MocapFile("rajagopal_run_subject/motion_capture_run.trc");
  if (path.empty()) return SkipNoData(state);
  int64_t frames = 0;
  for (auto _ : state) {
    const MarkerRecording r = ReadTrc(path);
    frames += r.NumFrames();
    benchmark::DoNotOptimize(r.Position(0, 0));
  }
  state.SetItemsProcessed(frames);
}
BENCHMARK(BM_ReadTrcRun)->Unit(benchmark::kMillisecond);

// Whole-file read of an AddBiomechanics static trial (517 frames x 55 markers, m).
void BM_ReadTrcAddBioStatic(benchmark::State& state) {
  const auto path = MocapFile("addbio_opencap_subject4/MarkerData/static1.trc");
  if (path.empty()) return SkipNoData(state);
  int64_t frames = 0;
  for (auto _ : state) {
    const MarkerRecording r = ReadTrc(path);
    frames += r.NumFrames();
    benchmark::DoNotOptimize(r.Position(0, 0));
  }
  state.SetItemsProcessed(frames);
}
BENCHMARK(BM_ReadTrcAddBioStatic)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace legtrack

BENCHMARK_MAIN();
