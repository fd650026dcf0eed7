#include "prior/kernel_sum.h"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "prior/parzen_prior.h"
#include "prior/synthetic.h"
#include "tests/prior/random_samples.h"
#include "tests/test_util.h"

namespace legtrack::internal {
namespace {

std::vector<KernelInstructionSet> AvailableSets() {
  std::vector<KernelInstructionSet> sets;
  for (const auto set : {KernelInstructionSet::kPortable, KernelInstructionSet::kAvx2}) {
    if (KernelInstructionSetAvailable(set)) sets.push_back(set);
  }
  return sets;
}

using test::RandomSamples;

// Independent reference in long double: log sum_i exp(e_i) and the mean shift m - x.
struct Reference {
  double log_sum = 0.0;
  std::vector<double> shift;
};

Reference ReferenceSum(const Eigen::MatrixXd& s, double sigma, const double* x) {
  const int d = static_cast<int>(s.rows());
  std::vector<long double> e(s.cols());
  long double max_e = -1e4000L;
  for (int i = 0; i < s.cols(); ++i) {
    long double d2 = 0.0L;
    for (int k = 0; k < d; ++k) d2 += (static_cast<long double>(s(k, i)) - x[k]) * (static_cast<long double>(s(k, i)) - x[k]);
    e[i] = -d2 / (2.0L * sigma * sigma);
    max_e = std::max(max_e, e[i]);
  }
  long double sum = 0.0L;
  std::vector<long double> shift(d, 0.0L);
  for (int i = 0; i < s.cols(); ++i) {
    const long double w = std::exp(e[i] - max_e);
    sum += w;
    for (int k = 0; k < d; ++k) shift[k] += w * (static_cast<long double>(s(k, i)) - x[k]);
  }
  Reference r;
  r.log_sum = static_cast<double>(max_e + std::log(sum));
  for (int k = 0; k < d; ++k) r.shift.push_back(static_cast<double>(shift[k] / sum));
  return r;
}

// Queries near the data (drawn from the density), between the data and far from it.
Eigen::MatrixXd Queries(const Eigen::MatrixXd& s, double sigma, int near, uint64_t seed) {
  const int d = static_cast<int>(s.rows());
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> pick(0, static_cast<int>(s.cols()) - 1);
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::MatrixXd q(d, near + 6);
  for (int j = 0; j < near; ++j) {
    for (int k = 0; k < d; ++k) q(k, j) = s(k, pick(rng)) + sigma * normal(rng);
  }
  const Eigen::VectorXd mean = s.rowwise().mean();
  for (int j = 0; j < 6; ++j) {
    const double distance = std::pow(10.0, j - 2);  // 0.01 .. 1000 rad from a sample
    Eigen::VectorXd direction(d);
    for (int k = 0; k < d; ++k) direction[k] = normal(rng);
    q.col(near + j) = (j % 2 == 0 ? s.col(pick(rng)) : mean) + distance * direction.normalized();
  }
  return q;
}

// Checks every available build, culled and not, against the reference: |log error| <= tol (plus
// double rounding of the log itself) and the mean shift within tol (D + |m - x|), D the largest
// distance of a sample from the query (parzen_prior.h).
void ExpectWithinTheBound(const Eigen::MatrixXd& s, double sigma, double tolerance, const Eigen::MatrixXd& queries,
                          const char* what) {
  const KernelBlocks blocks(s.data(), static_cast<int>(s.rows()), static_cast<int>(s.cols()), sigma, tolerance);
  for (int j = 0; j < queries.cols(); ++j) {
    const double* x = queries.col(j).data();
    const Reference ref = ReferenceSum(s, sigma, x);
    const double far = (s.colwise() - queries.col(j)).colwise().norm().maxCoeff();
    const double shift_norm = Eigen::Map<const Eigen::VectorXd>(ref.shift.data(), s.rows()).norm();
    for (const auto set : AvailableSets()) {
      for (const bool cull : {false, true}) {
        KernelSumResult result, log_only;
        SumKernelsWith(set, blocks.layout(), x, cull, true, &result);
        SumKernelsWith(set, blocks.layout(), x, cull, false, &log_only);
        const double log_sum = result.max_exponent + std::log(result.sum);
        const double allowed = (cull ? tolerance : 0.0) + 1e-13 * std::max(1.0, std::abs(ref.log_sum));
        EXPECT_NEAR(log_sum, ref.log_sum, allowed)
            << what << " " << KernelInstructionSetToString(set) << (cull ? " culled" : " all") << " query " << j;
        EXPECT_NEAR(log_only.max_exponent + std::log(log_only.sum), log_sum, 1e-13 * std::max(1.0, std::abs(log_sum)))
            << what << " query " << j;
        for (int k = 0; k < s.rows(); ++k) {
          EXPECT_NEAR(result.shift[k] / result.sum, ref.shift[k],
                      (cull ? tolerance : 0.0) * (far + shift_norm) + 1e-12 * std::max(sigma, shift_norm))
              << what << " " << KernelInstructionSetToString(set) << " query " << j << " joint " << k;
        }
      }
    }
  }
}

TEST(KernelSum, EveryBuildAgreesWithALongDoubleSumOnRandomData) {
  for (const int d : {1, 5, 12}) {
    for (const int n : {1, 7, 300, 5000}) {
      const Eigen::MatrixXd s = RandomSamples(d, n, 11 * d + n, 0.3);
      const double sigma = 0.05 + 0.02 * d;
      ExpectWithinTheBound(s, sigma, 1e-9, Queries(s, sigma, 20, n), "random");
    }
  }
}

TEST(KernelSum, EveryBuildAgreesWithALongDoubleSumOnWalkingData) {
  for (const int n : {480, 10000, 40000}) {
    const TrainingSet set = GenerateWalkingLikeTrainingSet({.num_samples = n});
    const double sigma = 0.045;  // about the paper's rule on these sets
    ExpectWithinTheBound(set.samples, sigma, 1e-9, Queries(set.samples, sigma, n > 10000 ? 15 : 40, 3), "walking");
  }
}

TEST(KernelSum, ALooseToleranceSkipsMoreAndStillKeepsItsBound) {
  // The bound is the whole guarantee, so check it where it bites: at tol = 1e-3 the culled sums
  // differ from the exact ones measurably, never by more than tol.
  const TrainingSet set = GenerateWalkingLikeTrainingSet({.num_samples = 20000});
  const double sigma = 0.045;
  const Eigen::MatrixXd queries = Queries(set.samples, sigma, 60, 5).leftCols(60);
  const KernelBlocks strict(set.samples.data(), 12, set.num_samples(), sigma, 1e-9);
  const KernelBlocks loose(set.samples.data(), 12, set.num_samples(), sigma, 1e-3);
  double largest_error = 0.0;
  int strict_blocks = 0, loose_blocks = 0;
  for (int j = 0; j < queries.cols(); ++j) {
    const double* x = queries.col(j).data();
    const Reference ref = ReferenceSum(set.samples, sigma, x);
    KernelSumResult a, b;
    SumKernels(strict.layout(), x, true, false, &a);
    SumKernels(loose.layout(), x, true, false, &b);
    const double error = std::abs(b.max_exponent + std::log(b.sum) - ref.log_sum);
    EXPECT_LE(error, 1e-3) << "query " << j;
    largest_error = std::max(largest_error, error);
    strict_blocks += a.blocks_summed;
    loose_blocks += b.blocks_summed;
  }
  EXPECT_GT(largest_error, 1e-9);  // the loose run dropped more than the strict bound allows
  EXPECT_LT(loose_blocks, strict_blocks);
  // Near the data the strict run skips most blocks: walking data fill a small part of the space.
  EXPECT_LT(strict_blocks, 0.5 * queries.cols() * strict.layout().num_blocks);
}

TEST(KernelSum, BuildsAgreeWithEachOther) {
  const std::vector<KernelInstructionSet> sets = AvailableSets();
  if (sets.size() < 2) GTEST_SKIP() << "only the portable build runs on this CPU";
  const TrainingSet set = GenerateWalkingLikeTrainingSet({.num_samples = 3000});
  const KernelBlocks blocks(set.samples.data(), 12, set.num_samples(), 0.04, 1e-9);
  const Eigen::MatrixXd queries = Queries(set.samples, 0.04, 50, 8);
  for (int j = 0; j < queries.cols(); ++j) {
    KernelSumResult a;
    SumKernelsWith(KernelInstructionSet::kPortable, blocks.layout(), queries.col(j).data(), true, true, &a);
    for (const auto other : sets) {
      KernelSumResult b;
      SumKernelsWith(other, blocks.layout(), queries.col(j).data(), true, true, &b);
      EXPECT_EQ(a.blocks_summed, b.blocks_summed) << KernelInstructionSetToString(other) << " query " << j;
      EXPECT_NEAR(a.max_exponent + std::log(a.sum), b.max_exponent + std::log(b.sum),
                  1e-12 * std::max(1.0, std::abs(a.max_exponent)))
          << KernelInstructionSetToString(other) << " query " << j;
    }
  }
}

TEST(KernelSum, BlocksHoldEverySampleOnceInsideTheirBalls) {
  const TrainingSet set = GenerateWalkingLikeTrainingSet({.num_samples = 5000});
  const KernelBlocks blocks(set.samples.data(), 12, set.num_samples(), 0.04, 1e-9);
  const KernelBlockLayout& layout = blocks.layout();
  std::vector<int> order = blocks.order();
  std::vector<int> sorted = order;
  std::sort(sorted.begin(), sorted.end());
  for (int i = 0; i < set.num_samples(); ++i) ASSERT_EQ(sorted[i], i);
  int start = 0;
  for (int b = 0; b < layout.num_blocks; ++b) {
    ASSERT_GE(layout.count[b], 1);
    ASSERT_LE(layout.count[b], layout.stride);
    if (b + 1 < layout.num_blocks) {
      EXPECT_EQ(layout.count[b], layout.stride) << "only the last block is partial";
    }
    for (int i = 0; i < layout.count[b]; ++i) {
      double d2 = 0.0;
      for (int k = 0; k < 12; ++k) {
        const double c = layout.centre[k * layout.num_blocks + b];
        const double y = layout.data[(static_cast<size_t>(b) * 13 + k + 1) * layout.stride + i];
        EXPECT_NEAR(c + y, set.samples(k, order[start + i]), 1e-15);
        d2 += y * y;
      }
      EXPECT_LE(std::sqrt(d2), layout.radius[b]);
    }
    start += layout.count[b];
  }
  EXPECT_EQ(start, set.num_samples());
}

TEST(KernelSum, ManyBlocksRaiseTheBlockSizeToKeepTheStackScratchBounded) {
  const Eigen::MatrixXd s = RandomSamples(2, kMaxKernelBlocks * kKernelChunk + 1, 4, 1.0);
  const KernelBlocks blocks(s.data(), 2, static_cast<int>(s.cols()), 0.01, 1e-9);
  EXPECT_LE(blocks.layout().num_blocks, kMaxKernelBlocks);
  EXPECT_EQ(blocks.layout().stride, 2 * kKernelChunk);
  ExpectWithinTheBound(s, 0.01, 1e-9, Queries(s, 0.01, 3, 1), "big");
}

TEST(KernelSum, FarQueriesThroughThePriorStayFiniteAndPointToTheData) {
  for (const int n : {480, 10000, 40000}) {
    const TrainingSet set = GenerateWalkingLikeTrainingSet({.num_samples = n});
    const ParzenPrior prior(set.joint_names, set.samples, 0.045);
    ASSERT_EQ(prior.search(), DensitySearch::kBlockCulled);
    for (const double distance : {2.0, 20.0, 200.0, 2000.0}) {
      Eigen::VectorXd x = set.samples.col(n / 3);
      x[kKneeAngleL] += distance;
      x[kAnkleAngleR] -= 0.5 * distance;
      double g[12];
      const double log_p = prior.LogDensityAndGradient(x.data(), g);
      ASSERT_TRUE(std::isfinite(log_p)) << n << " " << distance;
      const Reference ref = ReferenceSum(set.samples, 0.045, x.data());
      EXPECT_NEAR(log_p - prior.log_normalization(), ref.log_sum, 1e-9 + 1e-13 * std::abs(ref.log_sum));
      // The gradient (m - x) / sigma^2 points to the kernel mean, which lies in the data.
      const Eigen::Map<const Eigen::VectorXd> gradient(g, 12);
      const Eigen::Map<const Eigen::VectorXd> shift(ref.shift.data(), 12);
      EXPECT_GT(gradient.dot(shift) / (gradient.norm() * shift.norm()), 1.0 - 1e-9) << n << " " << distance;
      int nearest = 0;
      (set.samples.colwise() - x).colwise().squaredNorm().minCoeff(&nearest);
      const Eigen::VectorXd home = set.samples.col(nearest) - x;
      EXPECT_GT(gradient.dot(home) / (gradient.norm() * home.norm()), 0.99) << n << " " << distance;
    }
  }
}

TEST(KernelSum, InstructionSetNamesRoundTrip) {
  test::ExpectEnumNamesRoundTrip({KernelInstructionSet::kPortable, KernelInstructionSet::kAvx2},
                                 KernelInstructionSetToString, StringToKernelInstructionSet);
}

}  // namespace
}  // namespace legtrack::internal
