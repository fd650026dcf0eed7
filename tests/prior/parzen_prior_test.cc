#include "prior/parzen_prior.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <thread>

#include "core/error.h"
#include "prior/kernel_width.h"
#include "prior/synthetic.h"
#include "tests/jacobian_check.h"
#include "tests/prior/random_samples.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

std::vector<std::string> FirstJoints(int d) {
  std::vector<std::string> names;
  for (int k = 0; k < d; ++k) names.emplace_back(kJointNames[k]);
  return names;
}

using test::ExpectJacobianNear;
using test::NumericJacobian;
using test::RandomSamples;

// Independent reference: the normalised Gaussian mixture summed term by term in long double.
double ReferenceLogDensity(const Eigen::MatrixXd& s, double sigma, const double* x) {
  const int d = static_cast<int>(s.rows());
  long double sum = 0.0L;
  for (int i = 0; i < s.cols(); ++i) {
    long double d2 = 0.0L;
    for (int k = 0; k < d; ++k) d2 += std::pow(static_cast<long double>(s(k, i)) - x[k], 2);
    sum += std::exp(-d2 / (2.0L * sigma * sigma)) / std::pow(2.0L * std::numbers::pi_v<long double> * sigma * sigma, d / 2.0L);
  }
  return static_cast<double>(std::log(sum / s.cols()));
}

TEST(ParzenPrior, LogDensityEqualsAnIndependentBruteForceSum) {
  for (const int d : {1, 5, 12}) {
    const Eigen::MatrixXd s = RandomSamples(d, 300, 7 + d, 0.3);
    const ParzenPrior prior(FirstJoints(d), s, 0.15, {.search = DensitySearch::kBruteForce});
    const Eigen::MatrixXd q = RandomSamples(d, 20, 99, 0.4);
    for (int j = 0; j < q.cols(); ++j) {
      EXPECT_NEAR(prior.LogDensity(q.col(j).data()), ReferenceLogDensity(s, 0.15, q.col(j).data()), 1e-10)
          << "d = " << d << ", query " << j;
    }
  }
}

TEST(ParzenPrior, SingleSampleMatchesTheClosedFormGaussianIn12D) {
  const Eigen::MatrixXd s = RandomSamples(12, 1, 3, 0.3);
  const double sigma = 0.07;
  const ParzenPrior prior(FirstJoints(12), s, sigma);
  const Eigen::MatrixXd q = RandomSamples(12, 5, 4, 0.1);
  for (int j = 0; j < q.cols(); ++j) {
    const double d2 = (q.col(j) - s.col(0)).squaredNorm();
    const double expected = -6.0 * std::log(2.0 * std::numbers::pi * sigma * sigma) - d2 / (2.0 * sigma * sigma);
    EXPECT_NEAR(prior.LogDensity(q.col(j).data()), expected, 1e-12 * std::abs(expected));
  }
}

TEST(ParzenPrior, IntegratesToOneByQuadratureIn2D) {
  const Eigen::MatrixXd s = RandomSamples(2, 40, 11, 0.2);
  const double sigma = 0.05;
  const ParzenPrior prior(FirstJoints(2), s, sigma);
  const double lo = s.minCoeff() - 8 * sigma, hi = s.maxCoeff() + 8 * sigma;
  const int n = 800;
  const double h = (hi - lo) / n;
  double integral = 0.0;
  for (int a = 0; a < n; ++a)
    for (int b = 0; b < n; ++b) {
      const double x[2] = {lo + (a + 0.5) * h, lo + (b + 0.5) * h};
      integral += std::exp(prior.LogDensity(x)) * h * h;
    }
  EXPECT_NEAR(integral, 1.0, 1e-6);
}

TEST(ParzenPrior, IntegratesToOneByImportanceSamplingIn12DFromAWiderKde) {
  // E_q[p / q] = integral of p = 1 when q (the same samples, 1.2 sigma) covers p.
  const Eigen::MatrixXd s = RandomSamples(12, 50, 21, 0.3);
  const double sigma = 0.1;
  const ParzenPrior p(FirstJoints(12), s, sigma);
  const ParzenPrior q(FirstJoints(12), s, 1.2 * sigma);
  const int m = 200000;
  const Eigen::MatrixXd x = q.Sample(m, 5);
  double sum = 0.0;
  for (int i = 0; i < m; ++i) sum += std::exp(p.LogDensity(x.col(i).data()) - q.LogDensity(x.col(i).data()));
  EXPECT_NEAR(sum / m, 1.0, 0.01);
}

TEST(ParzenPrior, GradientMatchesFiniteDifferences) {
  const TrainingSet set = GenerateWalkingLikeTrainingSet({.num_samples = 600});
  for (const DensitySearch search : {DensitySearch::kBruteForce, DensitySearch::kTruncated, DensitySearch::kBlockCulled}) {
    const ParzenPrior prior(set.joint_names, set.samples, 0.08, {.search = search});
    const Eigen::MatrixXd queries = prior.Sample(10, 17);
    for (int j = 0; j < queries.cols(); ++j) {
      Eigen::VectorXd x = queries.col(j);
      Eigen::RowVectorXd gradient(12);
      prior.LogDensityAndGradient(x.data(), gradient.data());
      const auto log_density = [&](const Eigen::VectorXd& q) { return Eigen::VectorXd::Constant(1, prior.LogDensity(q.data())); };
      // 1e-5: the truncated and block-culled sums are exact only to log_density_tolerance (1e-9).
      ExpectJacobianNear(gradient, NumericJacobian(log_density, x, Eigen::VectorXd::Constant(12, 1e-6)),
                         "log-density gradient, " + DensitySearchToString(search) + " query " + std::to_string(j), 1e-5);
    }
  }
}

TEST(ParzenPrior, MeanShiftClimbsToAMode) {
  const TrainingSet set = GenerateWalkingLikeTrainingSet({.num_samples = 480});
  const ParzenPrior prior(set.joint_names, set.samples, 0.06);
  Eigen::VectorXd x = set.samples.col(100) + Eigen::VectorXd::Constant(12, 0.05);
  double previous = prior.LogDensity(x.data());
  for (int it = 0; it < 30; ++it) {
    Eigen::VectorXd m(12);
    prior.KernelMean(x.data(), m.data());
    x = m;
    const double now = prior.LogDensity(x.data());
    EXPECT_GE(now, previous - 1e-12) << "step " << it;
    previous = now;
  }
  Eigen::VectorXd mode(12);
  const ModeSearchSummary summary = prior.FindMode(x.data(), mode.data(), 2000, 1e-9);
  EXPECT_TRUE(summary.converged) << summary.BriefReport();
  EXPECT_LT(summary.gradient_norm, 1e-4) << summary.BriefReport();
  EXPECT_GE(summary.log_density, previous);
}

TEST(ParzenPrior, TwoLegsExampleHasLowDensityWhereAGaussianPutsItsPeak) {
  // Section 3: left leg in front / right leg back, and the reverse. A Gaussian fitted to the two
  // samples peaks at the mean (both legs in the middle); the Parzen estimate with sigma below half
  // the samples' distance keeps two modes and puts little density there.
  Eigen::MatrixXd s = Eigen::MatrixXd::Zero(12, 2);
  s(kHipFlexionR, 0) = 0.4;
  s(kHipFlexionL, 0) = -0.3;
  s(kKneeAngleL, 0) = 0.2;
  s(kHipFlexionR, 1) = -0.3;
  s(kHipFlexionL, 1) = 0.4;
  s(kKneeAngleR, 1) = 0.2;
  const double distance = (s.col(0) - s.col(1)).norm();
  const Eigen::VectorXd middle = s.rowwise().mean();
  const ParzenPrior parzen(FirstJoints(12), s, 0.25 * distance);
  const double at_sample = parzen.LogDensity(s.col(0).data());
  const double at_middle = parzen.LogDensity(middle.data());
  EXPECT_LT(at_middle, at_sample - 1.0);
  // The Gaussian fitted to the samples (covariance regularised by sigma^2 I, it has rank 1) is
  // highest at the middle.
  const double sigma = 0.25 * distance;
  const Eigen::MatrixXd centred = s.colwise() - middle;
  const Eigen::MatrixXd covariance = centred * centred.transpose() + sigma * sigma * Eigen::MatrixXd::Identity(12, 12);
  const Eigen::MatrixXd information = covariance.inverse();
  auto gaussian_log = [&](const Eigen::VectorXd& x) { return -0.5 * (x - middle).dot(information * (x - middle)); };
  EXPECT_GT(gaussian_log(middle), gaussian_log(s.col(0)));
  // The default rule (sigma = max NN distance = the distance itself) merges the two modes.
  const double sigma_rule = ComputeNearestNeighborStatistics(s).max;
  EXPECT_NEAR(sigma_rule, distance, 1e-12);
  const ParzenPrior merged(FirstJoints(12), s, sigma_rule);
  EXPECT_GT(merged.LogDensity(middle.data()), merged.LogDensity(s.col(0).data()));
}

TEST(ParzenPrior, TruncatedSearchAgreesWithBruteForceWithinTheStatedBound) {
  const TrainingSet set = GenerateWalkingLikeTrainingSet({.num_samples = 8000});
  const double sigma = ComputeNearestNeighborStatistics(set.samples).max;
  const ParzenPrior brute(set.joint_names, set.samples, sigma, {.search = DensitySearch::kBruteForce});
  for (const DensitySearch search : {DensitySearch::kTruncated, DensitySearch::kBlockCulled}) {
  const ParzenPrior truncated(set.joint_names, set.samples, sigma, {.search = search});
  Eigen::MatrixXd queries = brute.Sample(300, 3);
  // Queries between, near and far from the data.
  queries.rightCols(100) = RandomSamples(12, 100, 8, 0.6);
  for (int j = 0; j < queries.cols(); ++j) {
    double gb[12], gt[12];
    const double lb = brute.LogDensityAndGradient(queries.col(j).data(), gb);
    const double lt = truncated.LogDensityAndGradient(queries.col(j).data(), gt);
    EXPECT_NEAR(lt, lb, 1e-9 + 1e-13 * std::abs(lb)) << "query " << j;
    const double scale = Eigen::Map<Eigen::VectorXd>(gb, 12).norm();
    for (int k = 0; k < 12; ++k) EXPECT_NEAR(gt[k], gb[k], 1e-7 * std::max(1.0, scale)) << "query " << j;
  }
  }
}

TEST(ParzenPrior, FarQueriesStayFiniteWithAGradientPointingToTheData) {
  const TrainingSet set = GenerateWalkingLikeTrainingSet({.num_samples = 1000});
  for (const DensitySearch search : {DensitySearch::kBruteForce, DensitySearch::kTruncated, DensitySearch::kBlockCulled}) {
    const ParzenPrior prior(set.joint_names, set.samples, 0.02, {.search = search});
    for (const double distance : {1.0, 10.0, 100.0}) {
      Eigen::VectorXd x = set.samples.col(0);
      x[kKneeAngleR] += distance;
      x[kHipFlexionL] -= distance;
      double g[12];
      const double log_p = prior.LogDensityAndGradient(x.data(), g);
      EXPECT_TRUE(std::isfinite(log_p)) << distance;
      // Far away the nearest sample dominates: grad = (nearest - x) / sigma^2.
      int nearest = 0;
      (set.samples.colwise() - x).colwise().squaredNorm().minCoeff(&nearest);
      const Eigen::VectorXd home = set.samples.col(nearest) - x;
      const Eigen::Map<Eigen::VectorXd> gradient(g, 12);
      EXPECT_GT(gradient.dot(home) / (gradient.norm() * home.norm()), 0.999) << distance;
      EXPECT_NEAR(log_p, prior.log_normalization() - home.squaredNorm() / (2 * 0.02 * 0.02),
                  1e-6 * home.squaredNorm() / (2 * 0.02 * 0.02) + std::log(1000.0))
          << distance;
    }
  }
}

TEST(ParzenPrior, ConcurrentQueriesGiveTheSameResultsAsSerialOnes) {
  const TrainingSet set = GenerateWalkingLikeTrainingSet({.num_samples = 5000});
  for (const DensitySearch search : {DensitySearch::kBruteForce, DensitySearch::kTruncated, DensitySearch::kBlockCulled}) {
    const ParzenPrior prior(set.joint_names, set.samples, 0.05, {.search = search});
    const Eigen::MatrixXd queries = prior.Sample(400, 9);
    Eigen::VectorXd serial, parallel;
    Eigen::MatrixXd serial_gradient, parallel_gradient;
    prior.EvaluateBatch(queries, &serial, &serial_gradient, 1);
    prior.EvaluateBatch(queries, &parallel, &parallel_gradient, 4);
    EXPECT_EQ(serial, parallel);
    EXPECT_EQ(serial_gradient, parallel_gradient);
  }
}

TEST(ParzenPrior, PriorRowsPullEachJointTowardsTheKernelMeanAsDesignWrites) {
  const TrainingSet set = GenerateWalkingLikeTrainingSet({.num_samples = 480});
  std::vector<std::string> joints = {"hip_flexion_r", "knee_angle_r", "knee_angle_l"};
  Eigen::MatrixXd subset(3, set.num_samples());
  subset.row(0) = set.samples.row(kHipFlexionR);
  subset.row(1) = set.samples.row(kKneeAngleR);
  subset.row(2) = set.samples.row(kKneeAngleL);
  const ParzenPrior prior(joints, subset, 0.05);
  JointAngles theta = set.samples.col(40);
  theta[kKneeAngleR] += 0.1;
  const PriorRows rows = prior.ComputePriorRows(theta, 400, {.prior_weight = 0.5, .step = 0.125});
  ASSERT_EQ(rows.num_rows, 3);
  const double x[3] = {theta[kHipFlexionR], theta[kKneeAngleR], theta[kKneeAngleL]};
  double m[3];
  EXPECT_DOUBLE_EQ(rows.log_density, prior.KernelMean(x, m));
  const int expected_joint[3] = {kHipFlexionR, kKneeAngleR, kKneeAngleL};
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(rows.joint[k], expected_joint[k]);
    EXPECT_DOUBLE_EQ(rows.weight[k], 0.5 * 20.0);  // prior_weight * sqrt(400)
    EXPECT_NEAR(rows.rhs[k], 10.0 * 0.125 * (m[k] - x[k]), 1e-14);
  }
  EXPECT_LT(rows.rhs[1], 0.0);  // the displaced knee is pulled back
  // The rows equal tau * gradient with tau = 0.125 sigma^2 (eq. 10), scaled by the weight.
  JointAngles gradient;
  prior.LogDensityAndGradient(theta, &gradient);
  EXPECT_NEAR(rows.rhs[1], 10.0 * 0.125 * 0.05 * 0.05 * gradient[kKneeAngleR], 1e-12);
  EXPECT_EQ(gradient[kAnkleAngleR], 0.0);
}

TEST(ParzenPrior, SamplesAreReproducibleAndSpreadBySigma) {
  const Eigen::MatrixXd s = Eigen::MatrixXd::Zero(3, 1);
  const ParzenPrior prior(FirstJoints(3), s, 0.2);
  const Eigen::MatrixXd a = prior.Sample(20000, 42);
  EXPECT_EQ(a, prior.Sample(20000, 42));
  const double rms = std::sqrt(a.array().square().mean());
  EXPECT_NEAR(rms, 0.2, 0.005);
}

TEST(ParzenPrior, BadConstructionArgumentsAreInputErrors) {
  const Eigen::MatrixXd s = RandomSamples(2, 10, 1, 0.3);
  EXPECT_THROW(ParzenPrior(FirstJoints(2), s, 0.0), InputError);
  EXPECT_THROW(ParzenPrior({"hip_flexion_r", "elbow"}, s, 0.1), InputError);
  EXPECT_THROW(ParzenPrior(FirstJoints(3), s, 0.1), InputError);
  Eigen::MatrixXd bad = s;
  bad(0, 3) = std::nan("");
  EXPECT_THROW(ParzenPrior(FirstJoints(2), bad, 0.1), InputError);
  EXPECT_THROW(ParzenPrior(FirstJoints(2), s, 0.1, {.log_density_tolerance = 0.0}), InputError);
}

TEST(ParzenPrior, DefaultOptionsValidate) {
  EXPECT_NO_THROW(ParzenPriorOptions{}.Validate());
  EXPECT_NO_THROW(PriorRowOptions{}.Validate());
  EXPECT_THROW((PriorRowOptions{.step = 0.0}).Validate(), InputError);
  for (const DensitySearch s :
       {DensitySearch::kAuto, DensitySearch::kBruteForce, DensitySearch::kTruncated, DensitySearch::kBlockCulled}) {
    EXPECT_EQ(StringToDensitySearch(DensitySearchToString(s)), s);
  }
  EXPECT_THAT(test::ErrorOf([] { StringToDensitySearch("kd_tree", "--search"); }),
              ::testing::HasSubstr("--search: unknown density search 'kd_tree'. Use one of: auto, brute_force, truncated, block_culled"));
}

TEST(ParzenPrior, AutoSearchPicksBruteForceForSmallAndTruncatedForLargeSets) {
  const Eigen::MatrixXd s = RandomSamples(3, 50, 1, 0.3);
  EXPECT_EQ(ParzenPrior(FirstJoints(3), s, 0.1).search(), DensitySearch::kBruteForce);
  EXPECT_EQ(ParzenPrior(FirstJoints(3), s, 0.1, {.auto_brute_force_max_samples = 10}).search(),
            DensitySearch::kBlockCulled);
}

}  // namespace
}  // namespace legtrack
