// Speed of the Parzen prior on 12-D walking-like data (prior/synthetic.h) at N = 480 (the paper's
// training set), 10,000 and 100,000 samples; one thread.
//
//   build/bin/prior_bench                          Google Benchmark tables
//   build/bin/prior_bench --export_dir=DIR         also writes DIR/prior_<N>.yaml (+ samples) and
//                                                  DIR/queries_<N>.csv for bench/prior_peer_sklearn.py
//
// Queries are drawn from the density itself (poses near the data, as the tracker asks).
#include <benchmark/benchmark.h>

#include <cstring>
#include <filesystem>
#include <map>
#include <memory>
#include <string>

#include "core/csv.h"
#include "prior/kernel_sum.h"
#include "prior/kernel_width.h"
#include "prior/parzen_prior.h"
#include "prior/prior_file.h"
#include "prior/synthetic.h"

namespace legtrack {
namespace {

constexpr int kNumQueries = 1000;

struct Fixture {
  TrainingSet set;
  double sigma = 0.0;
  Eigen::MatrixXd queries;
};

const Fixture& Data(int n) {
  static std::map<int, std::unique_ptr<Fixture>> cache;
  auto& slot = cache[n];
  if (!slot) {
    slot = std::make_unique<Fixture>();
    WalkingLikeOptions options;
    options.num_samples = n;
    slot->set = GenerateWalkingLikeTrainingSet(options);
    slot->sigma = ComputeNearestNeighborStatistics(slot->set.samples).max;
    const ParzenPrior prior(slot->set.joint_names, slot->set.samples, slot->sigma);
    slot->queries = prior.Sample(kNumQueries, 12345);
  }
  return *slot;
}

DensitySearch SearchOf(int64_t code) {
  switch (code) {
    case 0: return DensitySearch::kBruteForce;
    case 1: return DensitySearch::kTruncated;
    case 3: return DensitySearch::kBlockCulled;
    default: return DensitySearch::kAuto;
  }
}

// One query per call, as the tracker calls it: log-density and gradient.
void BM_LogDensityAndGradient(benchmark::State& state) {
  const Fixture& data = Data(static_cast<int>(state.range(0)));
  ParzenPriorOptions options;
  options.search = SearchOf(state.range(1));
  const ParzenPrior prior(data.set.joint_names, data.set.samples, data.sigma, options);
  double gradient[12];
  int q = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(prior.LogDensityAndGradient(data.queries.col(q).data(), gradient));
    benchmark::DoNotOptimize(gradient);
    q = (q + 1) % kNumQueries;
  }
  state.SetLabel(DensitySearchToString(prior.search()));
}

// One query per call: log-density only.
void BM_LogDensity(benchmark::State& state) {
  const Fixture& data = Data(static_cast<int>(state.range(0)));
  ParzenPriorOptions options;
  options.search = SearchOf(state.range(1));
  const ParzenPrior prior(data.set.joint_names, data.set.samples, data.sigma, options);
  int q = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(prior.LogDensity(data.queries.col(q).data()));
    q = (q + 1) % kNumQueries;
  }
  state.SetLabel(DensitySearchToString(prior.search()));
}

// A batch of 1000 queries per call (one thread); time per query via items_per_second.
void BM_Batch(benchmark::State& state) {
  const Fixture& data = Data(static_cast<int>(state.range(0)));
  const ParzenPrior prior(data.set.joint_names, data.set.samples, data.sigma);
  Eigen::VectorXd log_density;
  Eigen::MatrixXd gradient;
  for (auto _ : state) {
    prior.EvaluateBatch(data.queries, &log_density, &gradient, 1);
    benchmark::DoNotOptimize(log_density.data());
  }
  state.SetItemsProcessed(state.iterations() * kNumQueries);
  state.SetLabel(DensitySearchToString(prior.search()));
}

// The block kernel sum alone (prior/kernel_sum.h) with a given instruction set: range(1) 0 portable,
// 1 AVX2 (skipped where the CPU lacks it), range(2) 1 culled / 0 all blocks; reports the share of
// samples in the summed blocks.
void BM_KernelSum(benchmark::State& state) {
  const Fixture& data = Data(static_cast<int>(state.range(0)));
  const auto set = state.range(1) == 1 ? internal::KernelInstructionSet::kAvx2 : internal::KernelInstructionSet::kPortable;
  if (!internal::KernelInstructionSetAvailable(set)) {
    state.SkipWithError("instruction set not available");
    return;
  }
  const internal::KernelBlocks blocks(data.set.samples.data(), data.set.dimension(), data.set.num_samples(), data.sigma, 1e-9);
  const bool cull = state.range(2) == 1;
  internal::KernelSumResult result;
  int q = 0;
  double summed = 0.0;
  for (auto _ : state) {
    internal::SumKernelsWith(set, blocks.layout(), data.queries.col(q).data(), cull, true, &result);
    benchmark::DoNotOptimize(result);
    summed += result.blocks_summed;
    q = (q + 1) % kNumQueries;
  }
  state.counters["samples_summed"] =
      summed / state.iterations() * blocks.layout().stride / data.set.num_samples();
  state.SetLabel(internal::KernelInstructionSetToString(set));
}

// The paper's sigma: exact max nearest-neighbour distance (FLANN KDTreeSingleIndex).
void BM_Sigma(benchmark::State& state) {
  const Fixture& data = Data(static_cast<int>(state.range(0)));
  for (auto _ : state) benchmark::DoNotOptimize(ComputeNearestNeighborStatistics(data.set.samples).max);
}

// Building the prior (sample copies and, for truncated search, the kd-tree).
void BM_Construct(benchmark::State& state) {
  const Fixture& data = Data(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    const ParzenPrior prior(data.set.joint_names, data.set.samples, data.sigma);
    benchmark::DoNotOptimize(prior.num_samples());
  }
}

// range(0) = N; range(1): 0 brute force, 1 truncated (FLANN radius), 3 block culled, 2 auto.
BENCHMARK(BM_LogDensityAndGradient)
    ->ArgsProduct({{480, 1000, 2000, 10000, 100000}, {0, 1, 3}})
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_LogDensity)->ArgsProduct({{480, 10000, 100000}, {2}})->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_KernelSum)->ArgsProduct({{480, 10000, 100000}, {0, 1}, {0, 1}})->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Batch)->Arg(480)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Sigma)->Arg(480)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Construct)->Arg(480)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond);

void Export(const std::filesystem::path& dir) {
  for (const int n : {480, 10000, 100000}) {
    const Fixture& data = Data(n);
    const std::string tag = std::to_string(n);
    WritePrior(dir / ("prior_" + tag + ".yaml"), data.set, data.sigma, SigmaRule::kMaxNearestNeighbor, {});
    std::vector<std::vector<double>> rows(kNumQueries);
    for (int q = 0; q < kNumQueries; ++q) {
      rows[q].assign(data.queries.col(q).data(), data.queries.col(q).data() + 12);
    }
    WriteNumericCsv(dir / ("queries_" + tag + ".csv"), data.set.joint_names, rows);
  }
}

}  // namespace
}  // namespace legtrack

int main(int argc, char** argv) {
  // Our one flag, removed before Google Benchmark sees the rest.
  int out = 1;
  std::string export_dir;
  for (int i = 1; i < argc; ++i) {
    if (std::strncmp(argv[i], "--export_dir=", 13) == 0) {
      export_dir = argv[i] + 13;
    } else {
      argv[out++] = argv[i];
    }
  }
  argc = out;
  if (!export_dir.empty()) {
    legtrack::Export(export_dir);
    return 0;
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
