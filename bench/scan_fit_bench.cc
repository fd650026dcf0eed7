// The subject fit from a surface scan (model/scan_fit.h): the generic model fitted, pose and shape,
// to a simulated 100,000-point scan of a shorter subject (sim/scan.h, 1 mm noise), with the default
// options and threads (LEGTRACK_THREADS or the cores). The scan is made once, outside the timing;
// each iteration is one whole FitModelToScan.
//   ./build/bin/scan_fit_bench --benchmark_repetitions=1
#include <benchmark/benchmark.h>

#include "model/model_generator.h"
#include "model/scan_fit.h"
#include "sim/scan.h"

namespace legtrack {
namespace {

void BM_FitModelToScan(benchmark::State& bench) {
  const LegModel generic = GenerateLegModel(AnthropometricMeasures{});
  AnthropometricMeasures measures;
  measures.height = 1.66;
  measures.mass = 58.0;
  measures.thigh_length = 0.43;
  measures.shank_length = 0.39;
  const LegModel subject = GenerateLegModel(measures);
  ScanOptions options;
  options.num_points = static_cast<int>(bench.range(0) * 112 / 100);  // ~10% are left out (soles, crotch)
  const std::vector<ScanPoint> points =
      SimulateSurfaceScan(subject, subject.StandingPose().world_from_pelvis, options, 1);
  ScanCloud scan;
  for (const auto& p : points) {
    scan.points.push_back(p.position);
    scan.normals.push_back(p.normal);
  }
  double mean = 0.0;
  for (auto _ : bench) {
    const ScanFitResult fit = FitModelToScan(generic, scan);
    mean = fit.summary.mean_residual;
    benchmark::DoNotOptimize(fit.shape.data());
  }
  bench.counters["points"] = static_cast<double>(scan.points.size());
  bench.counters["mean_residual_mm"] = 1000.0 * mean;
}
BENCHMARK(BM_FitModelToScan)->Arg(100000)->Unit(benchmark::kSecond)->UseRealTime();

}  // namespace
}  // namespace legtrack

BENCHMARK_MAIN();
