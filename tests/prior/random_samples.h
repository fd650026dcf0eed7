// Test-only sample sets for the prior's tests: independent Gaussian coordinates.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <random>

namespace legtrack::test {

// d x n samples (one a column), every coordinate drawn from N(0, scale^2) by a generator seeded with
// `seed`, column by column: the same arguments give the same set.
inline Eigen::MatrixXd RandomSamples(int d, int n, std::uint64_t seed, double scale) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, scale);
  Eigen::MatrixXd s(d, n);
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < d; ++k) s(k, i) = normal(rng);
  }
  return s;
}

}  // namespace legtrack::test
