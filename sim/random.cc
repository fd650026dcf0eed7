#include "sim/random.h"

#include <cmath>

#include "core/error.h"

namespace legtrack {
namespace {

std::uint64_t SplitMix64(std::uint64_t* state) {
  std::uint64_t z = (*state += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

std::uint64_t Mix(std::uint64_t a, std::uint64_t b) {
  std::uint64_t state = a ^ (b + 0x9e3779b97f4a7c15ULL + (a << 6) + (a >> 2));
  return SplitMix64(&state);
}

std::uint64_t RotateLeft(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

constexpr double kTwoPi = 6.283185307179586476925286766559;

}  // namespace

std::uint64_t DeriveSeed(std::uint64_t random_seed, std::string_view camera, std::int64_t frame,
                         std::uint64_t stream) {
  std::uint64_t name_hash = 0xcbf29ce484222325ULL;  // FNV-1a 64
  for (char c : camera) {
    name_hash ^= static_cast<unsigned char>(c);
    name_hash *= 0x100000001b3ULL;
  }
  std::uint64_t seed = Mix(random_seed, name_hash);
  seed = Mix(seed, static_cast<std::uint64_t>(frame));
  return Mix(seed, stream);
}

SeededRandom::SeededRandom(std::uint64_t seed) {
  std::uint64_t s = seed;
  for (std::uint64_t& word : state_) word = SplitMix64(&s);
}

std::uint64_t SeededRandom::Next() {
  const std::uint64_t result = RotateLeft(state_[1] * 5, 7) * 9;
  const std::uint64_t t = state_[1] << 17;
  state_[2] ^= state_[0];
  state_[3] ^= state_[1];
  state_[1] ^= state_[2];
  state_[0] ^= state_[3];
  state_[2] ^= t;
  state_[3] = RotateLeft(state_[3], 45);
  return result;
}

double SeededRandom::Uniform01() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }

std::int64_t SeededRandom::UniformInt(std::int64_t low, std::int64_t high) {
  LEGTRACK_CHECK(high >= low) << "UniformInt(" << low << ", " << high << ")";
  const std::uint64_t range = static_cast<std::uint64_t>(high) - static_cast<std::uint64_t>(low) + 1;
  if (range == 0) return static_cast<std::int64_t>(Next());  // the full 64-bit range
  // Reject the lowest (2^64 mod range) values so that every residue is equally likely.
  const std::uint64_t threshold = (0 - range) % range;
  std::uint64_t r = Next();
  while (r < threshold) r = Next();
  return low + static_cast<std::int64_t>(r % range);
}

double SeededRandom::Normal(double mean, double sigma) {
  // 1 - u is in (0, 1], so the log is finite.
  const double u1 = 1.0 - Uniform01();
  const double u2 = Uniform01();
  return mean + sigma * std::sqrt(-2.0 * std::log(u1)) * std::cos(kTwoPi * u2);
}

double SeededRandom::TruncatedNormal(double sigma, double limit) {
  LEGTRACK_CHECK(limit > 0.0) << "TruncatedNormal limit " << limit;
  if (sigma == 0.0) return 0.0;
  for (;;) {
    const double x = Normal(0.0, sigma);
    if (std::abs(x) <= limit * std::abs(sigma)) return x;
  }
}

}  // namespace legtrack
