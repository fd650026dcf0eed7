// Bundle adjustment time of the multi-camera calibration (issue 5): 4 cameras x 100 time instants x
// a 24-tag cube (0.1 px corner noise), started from the OpenCV initialisation; the initialisation
// and the diagnostics (covariance, wand, time offsets) are timed separately.
//   build/bin/calibration_bench --benchmark_filter=BundleAdjustment
#include <benchmark/benchmark.h>

#include <cstdio>

#include "calib/calibration.h"
#include "calib/synthetic_detections.h"
#include "calib/target_generator.h"
#include "sim/rig_generator.h"

namespace {

using namespace legtrack;  // NOLINT: a benchmark file

struct Setup {
  Target target = MakeCubeTarget(CubeTargetOptions{});
  Detections detections;
  CalibrationState initial;
  Setup() {
    RingRigOptions ro;
    ro.image_width = 1280;
    ro.image_height = 1024;
    const Rig rig = GenerateRingRig(ro);
    RandomPosesOptions po;
    po.num_poses = 100;
    std::vector<std::string> frames;
    for (int i = 0; i < po.num_poses; ++i) {
      char name[16];
      std::snprintf(name, sizeof(name), "%06d", i);
      frames.push_back(name);
    }
    detections = MakeSyntheticDetections(target, rig, frames, RandomTargetPoses(po));
    initial = InitializeCalibration(target, detections, CalibrationOptions{});
  }
};

const Setup& GetSetup() {
  static const Setup setup;
  return setup;
}

void BM_BundleAdjustment(benchmark::State& state) {
  const Setup& s = GetSetup();
  CalibrationOptions options;
  options.compute_covariance = state.range(0) != 0;
  CalibrationResult result;
  for (auto _ : state) {
    result = CalibrateFrom(s.target, s.detections, options, s.initial);
    // A const copy: DoNotOptimize on a non-const double lvalue ("+r,m") can return garbage with GCC
    // in benchmark 1.7.1 (seen here: it clobbered rms_px).
    const double rms = result.summary.rms_px;
    benchmark::DoNotOptimize(rms);
  }
  state.counters["solve_s"] = result.summary.solve_seconds;
  state.counters["covariance_s"] = result.summary.covariance_seconds;
  state.counters["diagnostics_s"] = result.summary.diagnostics_seconds;
  state.counters["corners"] = result.summary.num_observations;
  state.counters["rms_mpx"] = 1000.0 * result.summary.rms_px;  // milli-pixels: counters print 3 digits
  state.counters["iterations"] = result.summary.iterations;
}
BENCHMARK(BM_BundleAdjustment)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_Initialization(benchmark::State& state) {
  const Setup& s = GetSetup();
  for (auto _ : state) {
    CalibrationState init = InitializeCalibration(s.target, s.detections, CalibrationOptions{});
    benchmark::DoNotOptimize(init.cameras.data());
  }
}
BENCHMARK(BM_Initialization)->Unit(benchmark::kMillisecond)->Iterations(2);

}  // namespace

BENCHMARK_MAIN();
