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

// Runs `read` (() -> MarkerRecording) in the benchmark loop; items are frames read.
template <typename Read>
void CountFrames(benchmark::State& state, Read read) {
  int64_t frames = 0;
  for (auto _ : state) {
    const MarkerRecording r = read();
    frames += r.NumFrames();
    benchmark::DoNotOptimize(r.Position(r.NumFrames() - 1, 0));
  }
  state.SetItemsProcessed(frames);
}

// Whole-file read (file system and parsing) of the shared-data file `relative`.
void BM_ReadC3d(benchmark::State& state, const char* relative) {
  const auto path = MocapFile(relative);
  if (path.empty()) return SkipNoData(state);
  CountFrames(state, [&] { return ReadC3d(path); });
}

// Parsing only: the file already in memory.
void BM_ParseC3d(benchmark::State& state, const char* relative) {
  const auto path = MocapFile(relative);
  if (path.empty()) return SkipNoData(state);
  const std::string bytes = ReadFileToString(path);
  CountFrames(state, [&] { return ParseC3d(bytes, path); });
}

// Whole-file read of a TRC.
void BM_ReadTrc(benchmark::State& state, const char* relative) {
  const auto path = MocapFile(relative);
  if (path.empty()) return SkipNoData(state);
  CountFrames(state, [&] { return ReadTrc(path); });
}

// walking2.c3d: 1249 frames x 44 points, float, 12 analog channels skipped.
constexpr const char* kWalking2 = "opensim_core_c3d_walking2/walking2.c3d";
BENCHMARK_CAPTURE(BM_ReadC3d, walking2, kWalking2)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_ParseC3d, walking2, kWalking2)->Unit(benchmark::kMillisecond);
// Vicon PiG trial with 193 points incl. angles.
BENCHMARK_CAPTURE(BM_ParseC3d, vicon_pig, "vicon_pig_BELT_C/PiG_Motion-FlatFoot-Full.c3d")
    ->Unit(benchmark::kMillisecond);
// The running trial: 510 frames x 42 markers, mm, Y up.
BENCHMARK_CAPTURE(BM_ReadTrc, run, "rajagopal_run_subject/motion_capture_run.trc")->Unit(benchmark::kMillisecond);
// An AddBiomechanics static trial: 517 frames x 55 markers, m.
BENCHMARK_CAPTURE(BM_ReadTrc, addbio_static, "addbio_opencap_subject4/MarkerData/static1.trc")
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace legtrack

BENCHMARK_MAIN();
