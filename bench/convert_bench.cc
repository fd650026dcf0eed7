// IK speed on one core: frames per second of capture/inverse_kinematics.h over every trial of the
// AddBiomechanics subject 4 (scaled once from static1; and on its own .osim, exact chain and fixed
// axis). Skips without the shared data.
//   build/bin/convert_bench --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>

#include <filesystem>

#include "capture/inverse_kinematics.h"
#include "capture/marker_set.h"
#include "capture/osim_model.h"
#include "capture/recording_io.h"
#include "capture/scaling.h"
#include "core/data_dir.h"

namespace {

void BM_InverseKinematicsAddBioSubject4(benchmark::State& state) {
  const auto root = legtrack::SharedDataDir();
  const auto dir = root ? *root / "mocap/addbio_opencap_subject4/MarkerData" : std::filesystem::path();
  if (!root || !std::filesystem::is_directory(dir)) {
    state.SkipWithError(("shared data not found: " + (legtrack::SharedDataDirSearched() / "mocap").string()).c_str());
    return;
  }
  const legtrack::MarkerSet set = legtrack::BuiltinMarkerSet("addbio_opencap");
  const legtrack::SubjectScaling subject = legtrack::ScaleSubject(legtrack::ReadMarkerRecording(dir / "static1.trc"), set);
  std::vector<legtrack::MarkerRecording> trials;
  for (const char* name : {"walking1", "walking2", "walking4", "walkingTS1", "walkingTI1", "walkingTO1", "DJ1", "DJ2",
                           "DJ3", "DJAsym1"}) {
    trials.push_back(legtrack::ReadMarkerRecording(dir / (std::string(name) + ".trc")));
  }
  legtrack::InverseKinematicsOptions options;
  options.filter.cutoff_hz = 0.0;  // time the solves only
  int64_t frames = 0;
  double iterations = 0;
  for (auto _ : state) {
    for (const auto& trial : trials) {
      const legtrack::IkTrialResult result = legtrack::SolveTrial(subject.model, set, trial, options);
      frames += result.summary.num_frames;
      iterations += result.summary.mean_iterations * result.summary.num_frames;
      benchmark::DoNotOptimize(result.frames.back().pose.angles[0]);
    }
  }
  state.counters["frames/s"] = benchmark::Counter(static_cast<double>(frames), benchmark::Counter::kIsRate);
  state.counters["iterations/frame"] = iterations / static_cast<double>(frames);
}
BENCHMARK(BM_InverseKinematicsAddBioSubject4)->Unit(benchmark::kMillisecond)->UseRealTime();

// The same trials on AddBiomechanics' scaled model, IK on its exact OpenSim chain (walker knee
// splines and polynomials evaluated per iteration; capture/osim_model.h OsimChainKinematics) and, for
// comparison, on the fixed-axis LegModel of the same file.
void BM_InverseKinematicsAddBioSubject4OsimModel(benchmark::State& state) {
  const bool exact = state.range(0) != 0;
  const auto root = legtrack::SharedDataDir();
  const auto dir = root ? *root / "mocap/addbio_opencap_subject4" : std::filesystem::path();
  if (!root || !std::filesystem::is_directory(dir)) {
    state.SkipWithError(("shared data not found: " + (legtrack::SharedDataDirSearched() / "mocap").string()).c_str());
    return;
  }
  const legtrack::MarkerSet set = legtrack::BuiltinMarkerSet("addbio_opencap");
  const legtrack::OsimLegModelAndChain osim =
      legtrack::ReadOsimLegModelAndChain(dir / "Models/optimized_scale_and_markers.osim");
  std::vector<legtrack::MarkerRecording> trials;
  for (const char* name : {"walking1", "walking2", "walking4", "walkingTS1", "walkingTI1", "walkingTO1", "DJ1", "DJ2",
                           "DJ3", "DJAsym1"}) {
    trials.push_back(legtrack::ReadMarkerRecording(dir / "MarkerData" / (std::string(name) + ".trc")));
  }
  legtrack::InverseKinematicsOptions options;
  options.filter.cutoff_hz = 0.0;
  int64_t frames = 0;
  double iterations = 0;
  for (auto _ : state) {
    for (const auto& trial : trials) {
      const legtrack::IkTrialResult result =
          legtrack::SolveTrial(osim.model, set, trial, options, exact ? &osim.chain : nullptr);
      frames += result.summary.num_frames;
      iterations += result.summary.mean_iterations * result.summary.num_frames;
      benchmark::DoNotOptimize(result.frames.back().pose.angles[0]);
    }
  }
  state.SetLabel(exact ? "exact OpenSim chain" : "fixed-axis LegModel");
  state.counters["frames/s"] = benchmark::Counter(static_cast<double>(frames), benchmark::Counter::kIsRate);
  state.counters["iterations/frame"] = iterations / static_cast<double>(frames);
}
BENCHMARK(BM_InverseKinematicsAddBioSubject4OsimModel)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
