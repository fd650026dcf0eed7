#include "prior/kernel_width.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <limits>

#include "core/error.h"
#include "core/joints.h"
#include "prior/synthetic.h"
#include "tests/prior/random_samples.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

using ::testing::HasSubstr;

TEST(KernelWidth, SigmaEqualsTheExactMaximumNearestNeighbourDistanceOnRandomData) {
  for (const int d : {2, 12}) {
    Eigen::MatrixXd s = test::RandomSamples(d, 700, 5 + d, 1.0);
    // Duplicates are ignored for sigma (their NN distance would be 0, and they must not hide the
    // true neighbour of the others).
    s.col(10) = s.col(20);
    s.col(11) = s.col(20);
    double expected = 0.0;
    for (int i = 0; i < s.cols(); ++i) {
      double best = std::numeric_limits<double>::infinity();
      for (int j = 0; j < s.cols(); ++j) {
        if (s.col(i) == s.col(j)) continue;
        best = std::min(best, (s.col(i) - s.col(j)).norm());
      }
      expected = std::max(expected, best);
    }
    const NearestNeighborStatistics nn = ComputeNearestNeighborStatistics(s);
    EXPECT_NEAR(nn.max, expected, 1e-12) << "d = " << d;
    EXPECT_EQ(nn.num_distinct, 698);
    EXPECT_GT(nn.min, 0.0);
    EXPECT_LE(nn.p99, nn.max);
  }
}

TEST(KernelWidth, AnIsolatedSampleThatDrivesSigmaIsNamed) {
  TrainingSet set = GenerateWalkingLikeTrainingSet({.num_samples = 480});
  set.samples(kKneeAngleR, 123) += 1.0;  // a glitch
  const KernelWidthReport report = ComputeKernelWidthReport(set.samples, set.trial);
  EXPECT_EQ(report.nearest_neighbor.argmax_sample, 123);
  EXPECT_GT(report.nearest_neighbor.max_to_p99, 2.0);
  EXPECT_THAT(report.isolated_sample_warning, HasSubstr("sample 123"));
  const KernelWidthReport clean =
      ComputeKernelWidthReport(GenerateWalkingLikeTrainingSet({.num_samples = 480}).samples, {});
  EXPECT_EQ(clean.isolated_sample_warning, "");
}

TEST(KernelWidth, RulesOfThumbFollowTheirFormulas) {
  const TrainingSet set = GenerateWalkingLikeTrainingSet({.num_samples = 1000});
  const double s = AverageStandardDeviation(set.samples);
  EXPECT_NEAR(ScottSigma(set.samples), std::pow(1000.0, -1.0 / 16.0) * s, 1e-15);
  EXPECT_NEAR(SilvermanSigma(set.samples), std::pow(4.0 / 14.0, 1.0 / 16.0) * std::pow(1000.0, -1.0 / 16.0) * s,
              1e-15);
}

TEST(KernelWidth, LeaveOneTrialOutFindsAnInteriorMaximum) {
  const TrainingSet set = GenerateWalkingLikeTrainingSet({.num_samples = 720, .samples_per_trial = 180});
  const NearestNeighborStatistics nn = ComputeNearestNeighborStatistics(set.samples);
  const LeaveOneTrialOutResult result = LeaveOneTrialOutSigma(set.samples, set.trial, nn);
  ASSERT_TRUE(result.usable) << result.message;
  EXPECT_FALSE(result.at_bracket_edge) << result.message;
  EXPECT_GT(result.sigma, 0.0);
  // It is a maximum: nearby sigmas score lower.
  LeaveOneTrialOutOptions options;
  options.max_evaluation_samples = 0;
  const auto score = [&](double sigma) {
    double total = 0.0;
    for (int i = 0; i < set.num_samples(); ++i) {
      double best = -1e300, sum = 0.0;
      int others = 0;
      for (int j = 0; j < set.num_samples(); ++j) {
        if (set.trial[j] == set.trial[i]) continue;
        ++others;
        const double e = -(set.samples.col(i) - set.samples.col(j)).squaredNorm() / (2 * sigma * sigma);
        if (e > best) {
          sum = sum * std::exp(best - e) + 1;
          best = e;
        } else {
          sum += std::exp(e - best);
        }
      }
      total += best + std::log(sum / others) - 6.0 * std::log(2 * M_PI * sigma * sigma);
    }
    return total;
  };
  EXPECT_GT(score(result.sigma), score(result.sigma * 1.3));
  EXPECT_GT(score(result.sigma), score(result.sigma / 1.3));
}

TEST(KernelWidth, LeaveOneTrialOutNeedsTwoTrials) {
  TrainingSet set = GenerateWalkingLikeTrainingSet({.num_samples = 100, .samples_per_trial = 100});
  const LeaveOneTrialOutResult result =
      LeaveOneTrialOutSigma(set.samples, set.trial, ComputeNearestNeighborStatistics(set.samples));
  EXPECT_FALSE(result.usable);
  EXPECT_THAT(result.message, HasSubstr("at least 2 trials"));
}

TEST(KernelWidth, SigmaRuleNamesRoundTrip) {
  for (const SigmaRule r : {SigmaRule::kMaxNearestNeighbor, SigmaRule::kSilverman, SigmaRule::kScott,
                            SigmaRule::kLeaveOneTrialOut, SigmaRule::kFixed}) {
    EXPECT_EQ(StringToSigmaRule(SigmaRuleToString(r)), r);
  }
  EXPECT_THAT(test::ErrorOf([] { StringToSigmaRule("median", "--sigma-rule"); }),
              HasSubstr("--sigma-rule: unknown sigma rule 'median'. Use one of: max_nearest_neighbor, silverman, scott, "
                        "leave_one_trial_out, fixed"));
  EXPECT_NO_THROW(KernelWidthOptions{}.Validate());
}

}  // namespace
}  // namespace legtrack
