// Forward kinematics plus the full 3 x 18 Jacobian of every vertex of the default leg mesh: what
// the tracker's fixed-point iteration pays per linearisation.
//   ./build/bin/model_bench --benchmark_filter=. --benchmark_min_time=1
#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include "model/kinematics.h"
#include "model/model_generator.h"

namespace legtrack {
namespace {

PoseParameters SomePose(const LegModel& model) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  PoseParameters p = model.StandingPose().ToParameters();
  p.segment<3>(3) = Eigen::Vector3d(0.1, -0.2, 0.3);
  for (int j = 0; j < kNumJoints; ++j) {
    const JointLimit& l = model.joint_limits()[j];
    p[kNumRootParameters + j] = l.lower + (l.upper - l.lower) * u(rng);
  }
  return p;
}

void BM_ForwardKinematicsAndJacobianAllVertices(benchmark::State& bench, RootJacobian root) {
  const LegModel model = GenerateLegModel(AnthropometricMeasures{});
  LegState state(model);
  std::vector<int> ids(model.num_vertices());
  for (int v = 0; v < model.num_vertices(); ++v) ids[v] = v;
  std::vector<Eigen::Vector3d> points(ids.size());
  std::vector<PointPoseJacobian> J(ids.size());
  const PoseParameters pose = SomePose(model);
  for (auto _ : bench) {
    UpdateKinematics(model, pose, &state);
    LinearizeVertices(model, state, ids, root, points, J);
    benchmark::DoNotOptimize(J.data());
    benchmark::ClobberMemory();
  }
  bench.counters["vertices"] = static_cast<double>(ids.size());
  bench.counters["ns_per_vertex"] = benchmark::Counter(static_cast<double>(ids.size()),
                                                       benchmark::Counter::kIsIterationInvariantRate |
                                                           benchmark::Counter::kInvert);
}
BENCHMARK_CAPTURE(BM_ForwardKinematicsAndJacobianAllVertices, world_twist, RootJacobian::kWorldTwist)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_ForwardKinematicsAndJacobianAllVertices, stored_parameters, RootJacobian::kStoredParameters)
    ->Unit(benchmark::kMicrosecond);

void BM_PoseVertices(benchmark::State& bench) {
  const LegModel model = GenerateLegModel(AnthropometricMeasures{});
  LegState state(model);
  const PoseParameters pose = SomePose(model);
  for (auto _ : bench) {
    UpdateKinematics(model, pose, &state);
    PoseVertices(model, &state);
    benchmark::DoNotOptimize(state.vertices_in_world().data());
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_PoseVertices)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace legtrack

BENCHMARK_MAIN();
