// IK speed on one core: frames per second of capture/inverse_kinematics.h SolveTrial over every trial
// of the AddBiomechanics subject 4 (scaled once from static1; and on its own .osim: exact chain on
// OpenSim's and on Nimble's function reading, and fixed axis). What is timed is SolveTrial as
// legtrack-convert runs it with the marker filter off: the gap-outlier test of the IK markers and
// the per-frame solves (reading the files and scaling are not). Skips without the shared data.
//   taskset -c 0 build/bin/convert_bench --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>

#include <filesystem>
#include <optional>

#include "capture/inverse_kinematics.h"
#include "capture/marker_set.h"
#include "capture/osim_model.h"
#include "capture/recording_io.h"
#include "capture/scaling.h"
#include "core/data_dir.h"

namespace {

// The subject's folder, or empty after marking the benchmark skipped.
std::optional<std::filesystem::path> Subject4Dir(benchmark::State& state) {
  const auto root = legtrack::SharedDataDir();
  const auto dir = root ? *root / "mocap/addbio_opencap_subject4" : std::filesystem::path();
  if (!root || !std::filesystem::is_directory(dir)) {
    state.SkipWithError(("shared data not found: " + (legtrack::SharedDataDirSearched() / "mocap").string()).c_str());
    return std::nullopt;
  }
  return dir;
}

std::vector<legtrack::MarkerRecording> Subject4Trials(const std::filesystem::path& dir) {
  std::vector<legtrack::MarkerRecording> trials;
  for (const char* name : {"walking1", "walking2", "walking4", "walkingTS1", "walkingTI1", "walkingTO1", "DJ1", "DJ2",
                           "DJ3", "DJAsym1"}) {
    trials.push_back(legtrack::ReadMarkerRecording(dir / "MarkerData" / (std::string(name) + ".trc")));
  }
  return trials;
}

// SolveTrial over every trial per iteration; frames/s and iterations/frame as counters.
void TimeSolves(benchmark::State& state, const legtrack::LegModel& model, const legtrack::MarkerSet& set,
                const std::vector<legtrack::MarkerRecording>& trials, const legtrack::MarkerKinematics* kinematics,
                legtrack::InverseKinematicsOptions options = {}) {
  options.filter.cutoff_hz = 0.0;
  int64_t frames = 0;
  double iterations = 0;
  for (auto _ : state) {
    for (const auto& trial : trials) {
      const legtrack::IkTrialResult result = legtrack::SolveTrial(model, set, trial, options, kinematics);
      frames += result.summary.num_frames;
      iterations += result.summary.mean_iterations * result.summary.num_frames;
      benchmark::DoNotOptimize(result.frames.back().pose.angles[0]);
    }
  }
  state.counters["frames/s"] = benchmark::Counter(static_cast<double>(frames), benchmark::Counter::kIsRate);
  state.counters["iterations/frame"] = iterations / static_cast<double>(frames);
}

void BM_InverseKinematicsAddBioSubject4(benchmark::State& state) {
  const auto dir = Subject4Dir(state);
  if (!dir) return;
  const legtrack::MarkerSet set = legtrack::BuiltinMarkerSet("addbio_opencap");
  const legtrack::SubjectScaling subject =
      legtrack::ScaleSubject(legtrack::ReadMarkerRecording(*dir / "MarkerData/static1.trc"), set);
  TimeSolves(state, subject.model, set, Subject4Trials(*dir), nullptr);
}
BENCHMARK(BM_InverseKinematicsAddBioSubject4)->Unit(benchmark::kMillisecond)->UseRealTime();

// The same trials on AddBiomechanics' scaled model: IK on its exact chain (walker knee splines and
// polynomials evaluated per iteration; capture/osim_model.h OsimChainKinematics) with OpenSim's (arg
// 1) or Nimble's (arg 2) function reading, and, for comparison, on the fixed-axis LegModel (arg 0).
// Arg 3: Nimble's reading with AddBiomechanics' IK terms (legtrack-convert --addbio-ik --lock-lumbar: tracking
// markers not fitted, its sphere / cylinder joint fits; two IK passes and the fits, timed); arg 4 the
// same with our functional estimates instead (--joint-targets functional).
// Arg 5: arg 3 with the trunk markers through a free lumbar joint (legtrack-convert --addbio-ik's default:
// three extra coordinates, capture/osim_model.h WithFreeLumbar).
void BM_InverseKinematicsAddBioSubject4OsimModel(benchmark::State& state) {
  const auto dir = Subject4Dir(state);
  if (!dir) return;
  legtrack::MarkerSet set = legtrack::BuiltinMarkerSet("addbio_opencap");
  legtrack::OsimReadOptions read_options;
  if (state.range(0) >= 2) read_options.function_reading = legtrack::OsimFunctionReading::kNimble;
  if (state.range(0) == 5) read_options = legtrack::WithFreeLumbar(read_options);
  legtrack::OsimReadSummary summary;
  const legtrack::OsimLegModelAndChain osim =
      legtrack::ReadOsimLegModelAndChain(*dir / "Models/optimized_scale_and_markers.osim", read_options, &summary);
  for (const std::string& name : summary.markers_on_extra_bodies) {  // as ConvertOptions::added_set_markers
    legtrack::MarkerSetEntry e;
    e.name = name;
    e.segment = osim.model.segment_name(osim.model.marker_segment(osim.model.MarkerIndex(name)));
    e.optional = true;
    set.markers.push_back(e);
  }
  const bool exact = state.range(0) != 0;
  legtrack::InverseKinematicsOptions options;
  if (state.range(0) >= 3) {
    options.excluded_markers = summary.markers_not_fixed;
    options.joint_targets.enabled = true;
    options.joint_targets.estimator = state.range(0) != 4 ? legtrack::JointTargetEstimator::kSphereCylinder
                                                          : legtrack::JointTargetEstimator::kFunctional;
  }
  state.SetLabel(!exact                  ? "fixed-axis LegModel"
                 : state.range(0) == 5 ? "exact chain, Nimble's reading, AddBiomechanics' IK terms, sphere / cylinder fits, free lumbar"
                 : state.range(0) == 4 ? "exact chain, Nimble's reading, AddBiomechanics' IK terms, functional estimates"
                 : state.range(0) == 3 ? "exact chain, Nimble's reading, AddBiomechanics' IK terms, sphere / cylinder fits"
                 : state.range(0) == 2 ? "exact chain, Nimble's reading"
                                       : "exact OpenSim chain");
  TimeSolves(state, osim.model, set, Subject4Trials(*dir), exact ? &osim.chain : nullptr, options);
}
BENCHMARK(BM_InverseKinematicsAddBioSubject4OsimModel)
    ->Arg(1)
    ->Arg(2)
    ->Arg(3)
    ->Arg(4)
    ->Arg(5)
    ->Arg(0)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
