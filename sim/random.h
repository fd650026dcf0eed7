// Portable seeded random numbers for the simulator. The standard library's distributions are
// implementation-defined (libstdc++ and libc++ turn the same engine output into different normals),
// so the simulator draws through this class: the same seed gives the same numbers with any standard
// library, and Normal() uses only std::log, std::sqrt and std::cos, so byte-identical images need at
// most the same libm.
//
// Per-frame, per-camera streams: DeriveSeed(random_seed, camera, frame, stream) hashes the user's
// random_seed with the camera name, the frame index and a stream id (one per kind of draw), so every
// (camera, frame, disturbance) has its own generator. Results then do not depend on the order in
// which threads render frames, and switching one disturbance on or off does not change the draws of
// another.
#pragma once

#include <cstdint>
#include <string_view>

namespace legtrack {

// The frame argument of DeriveSeed for draws that are the same in every frame (e.g. the enduring
// bars of a camera).
constexpr std::int64_t kEveryFrame = -1;

// A 64-bit seed from the user's random_seed, a camera name, a frame index (or kEveryFrame) and a
// stream id: FNV-1a over the name, combined with the other three by SplitMix64 finalisers. Any
// change of an argument gives an unrelated seed.
std::uint64_t DeriveSeed(std::uint64_t random_seed, std::string_view camera, std::int64_t frame,
                         std::uint64_t stream);

// xoshiro256** (Blackman and Vigna 2018), seeded through SplitMix64. Not thread-safe: one per stream.
class SeededRandom {
 public:
  explicit SeededRandom(std::uint64_t seed);

  std::uint64_t Next();
  // Uniform in [0, 1) with 53 random bits.
  double Uniform01();
  // Uniform in [low, high).
  double Uniform(double low, double high) { return low + (high - low) * Uniform01(); }
  // Uniform integer in [low, high] (inclusive), unbiased (rejection sampling). Aborts if high < low.
  std::int64_t UniformInt(std::int64_t low, std::int64_t high);
  // Normal with the given mean and standard deviation (Box-Muller; each call consumes two uniforms).
  double Normal(double mean, double sigma);
  // Normal(0, sigma) redrawn until |x| <= limit * sigma (limit > 0): perturbations with a hard bound.
  double TruncatedNormal(double sigma, double limit);

 private:
  std::uint64_t state_[4];
};

}  // namespace legtrack
