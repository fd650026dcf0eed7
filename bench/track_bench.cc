// The tracker's segmentation (track/segmentation.h) at the tracker's size: a 640x480 BGR frame, a
// roi of 200x400 px around a person (two legs, a trunk and arms drawn dark on a textured background,
// 25% of the pixels replaced by uniform noise as in the paper), default options (10 steps per call,
// densities once per call, band 8 px). Phi starts 3 px outside the truth, Phi0 is the truth, and
// every iteration restarts from that Phi, so each call does the same work.
// Counters: steps per second; band pixels. Measured (Release, one thread, CPU time, the machine shared
// with builds): 10 steps 3.1 ms per call, 1 step 2.6 ms (per call ~2.6 ms: image sums,
// reinitialisation, densities; per step ~0.06 ms), ShapeFromMask 1.1 ms.
// docs/METHODS.md#track-segmentation-tracksegmentationh.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>

#include <memory>
#include <string>
#include <vector>

#include "core/joints.h"
#include "model/motion.h"
#include "prior/kernel_width.h"
#include "prior/parzen_prior.h"
#include "sim/random.h"
#include "sim/session_simulator.h"
#include "track/segmentation.h"
#include "track/tracker.h"

namespace legtrack {
namespace {

struct Frame {
  ImageU8 image{640, 480, 3};
  ImageU8 person{640, 480, 1, 0};
  PixelRect roi{220, 50, 420, 450};  // 200 x 400
};

bool InCapsule(double x, double y, double ax, double ay, double bx, double by, double radius) {
  const double vx = bx - ax, vy = by - ay;
  const double t = std::clamp(((x - ax) * vx + (y - ay) * vy) / (vx * vx + vy * vy), 0.0, 1.0);
  return std::hypot(x - ax - t * vx, y - ay - t * vy) < radius;
}

Frame DrawFrame() {
  Frame f;
  SeededRandom random(11);
  for (int y = 0; y < 480; ++y) {
    for (int x = 0; x < 640; ++x) {
      const bool legs = InCapsule(x, y, 300, 250, 285, 430, 17) || InCapsule(x, y, 340, 250, 360, 430, 17);
      const bool upper = InCapsule(x, y, 320, 110, 320, 250, 38) || InCapsule(x, y, 282, 120, 255, 240, 10) ||
                         InCapsule(x, y, 358, 120, 385, 240, 10);
      f.person.At(x, y) = legs ? 255 : 0;
      const double texture = 140 + 40 * std::sin(x / 11.0) * std::cos(y / 7.0) + 20 * std::sin((x + 2 * y) / 5.0);
      for (int c = 0; c < 3; ++c) {
        const double base = (legs || upper) ? 45.0 + 8 * c : texture + 10 * c;
        f.image.At(x, y, c) = static_cast<std::uint8_t>(std::clamp(base + random.Normal(0, 6), 0.0, 255.0));
      }
    }
  }
  for (std::size_t i = 0; i < f.person.NumPixels(); ++i) {
    if (random.Uniform01() < 0.25) {
      for (int c = 0; c < 3; ++c) f.image.data[3 * i + c] = static_cast<std::uint8_t>(random.UniformInt(0, 255));
    }
  }
  return f;
}

void BM_SegmentationEvolve(benchmark::State& state) {
  const Frame frame = DrawFrame();
  SegmentationOptions options;
  options.iterations = static_cast<int>(state.range(0));
  LevelSetSegmenter segmenter(options);
  ImageF phi0;
  segmenter.ShapeFromMask(frame.person, frame.roi, &phi0);
  ImageF start = phi0;
  for (float& v : start.data) v += 3.0f;
  ImageF phi = start;
  int band = 0;
  for (auto _ : state) {
    state.PauseTiming();
    phi.data = start.data;
    state.ResumeTiming();
    band = segmenter.Evolve(frame.image, phi0, frame.roi, &phi).band_pixels;
    benchmark::DoNotOptimize(phi.data.data());
  }
  state.counters["steps_per_s"] = benchmark::Counter(static_cast<double>(state.iterations()) * options.iterations,
                                                      benchmark::Counter::kIsRate);
  state.counters["band_pixels"] = band;
}

void BM_SegmentationShapeFromMask(benchmark::State& state) {
  const Frame frame = DrawFrame();
  LevelSetSegmenter segmenter;
  ImageF phi0;
  for (auto _ : state) {
    segmenter.ShapeFromMask(frame.person, frame.roi, &phi0);
    benchmark::DoNotOptimize(phi0.data.data());
  }
}

// The whole frame: the clean preset's session (4 cameras, 640x480, the default subject with trunk and
// arms) rendered in memory, a walking prior from two other walks of the motion generator (seeds
// 11 and 12, speed 1.2, never the tracked walk), and Tracker::Track per frame from the truth's first pose,
// default options, all cores (LEGTRACK_THREADS). Each iteration tracks the next frame; after the
// last frame the tracker restarts at the first (outside the timing). Counters: frames per second and
// the mean milliseconds per frame of each stage (FrameResult::timing: wall time of the parallel
// parts), the rounds per frame and the share of settled frames.
struct TrackScene {
  std::unique_ptr<SessionScene> scene;
  std::unique_ptr<ParzenPrior> prior;
  Motion truth;
  std::vector<std::vector<ImageU8>> images;  // [frame][camera]
};

const TrackScene& Scene() {
  static const TrackScene scene = [] {
    constexpr int kFrames = 30;
    TrackScene t;
    ScenarioOptions scenario = ScenarioForPreset(ScenarioPreset::kClean);
    scenario.num_frames = kFrames;
    scenario.outputs.calibration = false;
    t.scene = std::make_unique<SessionScene>(scenario);
    t.truth = t.scene->TruthMotion();
    auto workspace = t.scene->NewWorkspace();
    RenderedView view;
    DisturbanceReport report;
    const int cameras = static_cast<int>(t.scene->rig().cameras.size());
    t.images.assign(kFrames, std::vector<ImageU8>(cameras));
    for (int f = 0; f < kFrames; ++f) {
      for (int c = 0; c < cameras; ++c) t.scene->RenderView(c, f, workspace.get(), &view, &t.images[f][c], &report);
    }
    std::vector<Eigen::VectorXd> columns;
    for (uint64_t seed : {11, 12}) {
      MotionOptions m;
      m.random_seed = seed;
      m.walking.speed = 1.2;
      for (const LegPose& p : GenerateMotion(m).poses) columns.push_back(p.angles);
    }
    Eigen::MatrixXd samples(kNumJoints, static_cast<Eigen::Index>(columns.size()));
    for (size_t i = 0; i < columns.size(); ++i) samples.col(static_cast<Eigen::Index>(i)) = columns[i];
    std::vector<std::string> names(kJointNames.begin(), kJointNames.end());
    const double sigma = ComputeNearestNeighborStatistics(samples).max;
    t.prior = std::make_unique<ParzenPrior>(names, samples, sigma);
    return t;
  }();
  return scene;
}

void BM_TrackFrame(benchmark::State& state) {
  const TrackScene& t = Scene();
  Tracker tracker(t.scene->subject(), t.scene->rig(), t.prior.get(), TrackerOptions{});
  tracker.Reset(t.truth.poses[0]);
  std::vector<const ImageU8*> images;
  FrameTiming sum;
  double rounds = 0, settled = 0, rechecked = 0;
  int frame = 0;
  for (auto _ : state) {
    if (frame == static_cast<int>(t.images.size())) {
      state.PauseTiming();
      frame = 0;
      tracker.Reset(t.truth.poses[0]);
      state.ResumeTiming();
    }
    images.clear();
    for (const ImageU8& image : t.images[frame]) images.push_back(&image);
    const FrameResult r = tracker.Track(images);
    ++frame;
    sum.render += r.timing.render;
    sum.segmentation += r.timing.segmentation;
    sum.matching += r.timing.matching;
    sum.solve += r.timing.solve;
    sum.total += r.timing.total;
    rounds += r.rounds;
    settled += r.settled ? 1 : 0;
    rechecked += r.swap_rechecked ? 1 : 0;  // the swap re-track (track/tracker.h): one more set of rounds
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["frames_per_s"] = benchmark::Counter(n, benchmark::Counter::kIsRate);
  state.counters["render_ms"] = 1e3 * sum.render / n;
  state.counters["segmentation_ms"] = 1e3 * sum.segmentation / n;
  state.counters["matching_ms"] = 1e3 * sum.matching / n;
  state.counters["solve_ms"] = 1e3 * sum.solve / n;
  state.counters["total_ms"] = 1e3 * sum.total / n;
  state.counters["rounds"] = rounds / n;
  state.counters["settled"] = settled / n;
  state.counters["swap_rechecked"] = rechecked / n;
}

BENCHMARK(BM_TrackFrame)->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime()->MinTime(2.0);
BENCHMARK(BM_SegmentationEvolve)->Arg(1)->Arg(10)->Arg(20)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SegmentationShapeFromMask)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace legtrack

BENCHMARK_MAIN();
