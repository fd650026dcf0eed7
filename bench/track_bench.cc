// The tracker's segmentation (track/segmentation.h) at the tracker's size: a 640x480 BGR frame, a
// roi of 200x400 px around a person (two legs, a trunk and arms drawn dark on a textured background,
// 25% of the pixels replaced by uniform noise as in the paper), default options (10 steps per call,
// densities once per call, band 8 px). Phi starts 3 px outside the truth, Phi0 is the truth, and
// every iteration restarts from that Phi, so each call does the same work.
// Counters: steps per second; band pixels. Measured (Release, one thread, CPU time, the machine shared
// with builds): 10 steps 3.1 ms per call, 1 step 2.6 ms (per call ~2.6 ms: image sums,
// reinitialisation, densities; per step ~0.06 ms), ShapeFromMask 1.1 ms. docs/METHODS.md,
// "track: segmentation".
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>

#include "sim/random.h"
#include "track/segmentation.h"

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

BENCHMARK(BM_SegmentationEvolve)->Arg(1)->Arg(10)->Arg(20)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SegmentationShapeFromMask)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace legtrack

BENCHMARK_MAIN();
