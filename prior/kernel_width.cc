#include "prior/kernel_width.h"

#include <flann/flann.hpp>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>
#include <random>
#include <sstream>

#include "core/csv.h"
#include "core/enum_names.h"
#include "core/error.h"
#include "core/option_fields.h"
#include "prior/training_set.h"
#include "core/text.h"

namespace legtrack {
namespace {

// Distinct columns of `samples` (exact equality), with the index of one original column for each.
Eigen::MatrixXd DistinctColumns(const Eigen::MatrixXd& samples, std::vector<int>* original_index) {
  const int n = static_cast<int>(samples.cols());
  const int d = static_cast<int>(samples.rows());
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  auto less = [&](int a, int b) {
    for (int k = 0; k < d; ++k) {
      if (samples(k, a) != samples(k, b)) return samples(k, a) < samples(k, b);
    }
    return a < b;
  };
  std::sort(order.begin(), order.end(), less);
  original_index->clear();
  for (int i = 0; i < n; ++i) {
    if (i > 0 && samples.col(order[i]) == samples.col(order[i - 1])) continue;
    original_index->push_back(order[i]);
  }
  std::sort(original_index->begin(), original_index->end());  // keep time order for messages
  Eigen::MatrixXd distinct(d, static_cast<int>(original_index->size()));
  for (size_t i = 0; i < original_index->size(); ++i) distinct.col(static_cast<int>(i)) = samples.col((*original_index)[i]);
  return distinct;
}

double Quantile(std::vector<double> sorted_values, double q) {
  std::sort(sorted_values.begin(), sorted_values.end());
  const double position = q * static_cast<double>(sorted_values.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(position));
  const size_t hi = std::min(lo + 1, sorted_values.size() - 1);
  const double u = position - static_cast<double>(lo);
  return (1.0 - u) * sorted_values[lo] + u * sorted_values[hi];
}

// log sum_i exp(-|x - s_i|^2 / (2 sigma^2)) over the columns of `s` not in trial `skip_trial`.
double LogKernelSum(const Eigen::MatrixXd& s, const std::vector<int>& trial, int skip_trial,
                    const double* x, double inv_two_sigma2) {
  const int d = static_cast<int>(s.rows());
  double best = -std::numeric_limits<double>::infinity();
  double sum = 0.0;
  for (int i = 0; i < s.cols(); ++i) {
    if (trial[i] == skip_trial) continue;
    const double* p = s.col(i).data();
    double d2 = 0.0;
    for (int k = 0; k < d; ++k) {
      const double diff = p[k] - x[k];
      d2 += diff * diff;
    }
    const double e = -d2 * inv_two_sigma2;
    if (e > best) {
      sum = sum * std::exp(best - e) + 1.0;
      best = e;
    } else {
      sum += std::exp(e - best);
    }
  }
  return best + std::log(sum);
}

}  // namespace

namespace {

constexpr EnumName<SigmaRule> kSigmaRuleNames[] = {
    {SigmaRule::kMaxNearestNeighbor, "max_nearest_neighbor"},
    {SigmaRule::kSilverman, "silverman"},
    {SigmaRule::kScott, "scott"},
    {SigmaRule::kLeaveOneTrialOut, "leave_one_trial_out"},
    {SigmaRule::kFixed, "fixed"},
};

}  // namespace

std::string SigmaRuleToString(SigmaRule rule) { return EnumToName(kSigmaRuleNames, rule); }

std::vector<std::string> SigmaRuleNames() {
  std::vector<std::string> names;
  for (const EnumName<SigmaRule>& entry : kSigmaRuleNames) names.emplace_back(entry.name);
  return names;
}

SigmaRule StringToSigmaRule(const std::string& text, const std::string& where) {
  return EnumFromName(kSigmaRuleNames, text, where, "sigma rule");
}

NearestNeighborStatistics ComputeNearestNeighborStatistics(const Eigen::MatrixXd& samples) {
  NearestNeighborStatistics stats;
  stats.num_samples = static_cast<int>(samples.cols());
  Eigen::MatrixXd distinct = DistinctColumns(samples, &stats.sample_index);
  const size_t n = static_cast<size_t>(distinct.cols());
  const size_t d = static_cast<size_t>(distinct.rows());
  stats.num_distinct = static_cast<int>(n);
  LEGTRACK_CHECK(n >= 2) << "nearest-neighbour distances need 2 distinct samples, have " << n;

  // Columns of a column-major d x n matrix are the rows of a row-major n x d one: FLANN's layout.
  flann::Matrix<double> data(distinct.data(), n, d);
  flann::KDTreeSingleIndex<flann::L2<double>> index(data, flann::KDTreeSingleIndexParams(/*leaf_max_size=*/10));
  index.buildIndex();
  std::vector<size_t> indices(n * 2);
  std::vector<double> squared(n * 2);
  flann::Matrix<size_t> index_matrix(indices.data(), n, 2);
  flann::Matrix<double> squared_matrix(squared.data(), n, 2);
  flann::SearchParams params(flann::FLANN_CHECKS_UNLIMITED, /*eps=*/0.0f, /*sorted=*/true);
  params.cores = 1;
  index.knnSearch(data, index_matrix, squared_matrix, 2, params);

  stats.distances.resize(n);
  for (size_t i = 0; i < n; ++i) {
    // The point itself is at distance 0 and distinct points are farther, so one of the two
    // neighbours is i; the other is the nearest other sample. FLANN's L2 is squared.
    const size_t k = indices[2 * i] == i ? 1 : 0;
    stats.distances[i] = std::sqrt(squared[2 * i + k]);
  }
  const auto max_it = std::max_element(stats.distances.begin(), stats.distances.end());
  stats.max = *max_it;
  stats.argmax_sample = stats.sample_index[max_it - stats.distances.begin()];
  stats.min = *std::min_element(stats.distances.begin(), stats.distances.end());
  stats.mean = std::accumulate(stats.distances.begin(), stats.distances.end(), 0.0) / static_cast<double>(n);
  stats.median = Quantile(stats.distances, 0.5);
  stats.p99 = Quantile(stats.distances, 0.99);
  stats.max_to_p99 = stats.p99 > 0.0 ? stats.max / stats.p99 : std::numeric_limits<double>::infinity();
  return stats;
}

double AverageStandardDeviation(const Eigen::MatrixXd& samples) {
  const Eigen::VectorXd mean = samples.rowwise().mean();
  const double n = static_cast<double>(samples.cols());
  const Eigen::VectorXd variance = (samples.colwise() - mean).array().square().rowwise().sum() / std::max(1.0, n - 1.0);
  return std::sqrt(variance.mean());
}

double SilvermanSigma(const Eigen::MatrixXd& samples) {
  const double d = static_cast<double>(samples.rows());
  const double n = static_cast<double>(samples.cols());
  return std::pow(4.0 / (d + 2.0), 1.0 / (d + 4.0)) * std::pow(n, -1.0 / (d + 4.0)) * AverageStandardDeviation(samples);
}

double ScottSigma(const Eigen::MatrixXd& samples) {
  const double d = static_cast<double>(samples.rows());
  const double n = static_cast<double>(samples.cols());
  return std::pow(n, -1.0 / (d + 4.0)) * AverageStandardDeviation(samples);
}

void LeaveOneTrialOutOptions::Validate() const {
  if (max_evaluation_samples < 0) ThrowInputError("max_evaluation_samples", "must be >= 0 (0 = all samples)");
  if (!(relative_tolerance > 0.0)) ThrowInputError("relative_tolerance", "must be > 0");
}

void KernelWidthOptions::Validate() const {
  leave_one_trial_out_options.Validate();
  if (!(isolated_ratio_threshold > 1.0)) ThrowInputError("isolated_ratio_threshold", "must be > 1");
}

LeaveOneTrialOutResult LeaveOneTrialOutSigma(const Eigen::MatrixXd& samples, const std::vector<int>& trial,
                                             const NearestNeighborStatistics& nn,
                                             const LeaveOneTrialOutOptions& options) {
  options.Validate();
  LeaveOneTrialOutResult result;
  const int n = static_cast<int>(samples.cols());
  const double d = static_cast<double>(samples.rows());
  if (static_cast<int>(trial.size()) != n) {
    result.message = "no trial labels";
    return result;
  }
  const int num_trials = *std::max_element(trial.begin(), trial.end()) + 1;
  std::vector<int> trial_size(num_trials, 0);
  for (const int t : trial) ++trial_size[t];
  int trials_present = 0;
  for (const int c : trial_size) trials_present += c > 0;
  if (trials_present < 2) {
    result.message = "needs at least 2 trials (recordings), have " + std::to_string(trials_present);
    return result;
  }
  // Held-out points: all, or a seeded draw without replacement.
  std::vector<int> eval(n);
  std::iota(eval.begin(), eval.end(), 0);
  if (options.max_evaluation_samples > 0 && options.max_evaluation_samples < n) {
    std::mt19937_64 rng(static_cast<uint64_t>(options.random_seed));
    std::shuffle(eval.begin(), eval.end(), rng);
    eval.resize(options.max_evaluation_samples);
  }
  auto mean_log_likelihood = [&](double log_sigma) {
    const double sigma = std::exp(log_sigma);
    const double inv = 1.0 / (2.0 * sigma * sigma);
    const double log_norm = -0.5 * d * std::log(2.0 * std::numbers::pi * sigma * sigma);
    double total = 0.0;
    for (const int i : eval) {
      const int others = n - trial_size[trial[i]];
      total += LogKernelSum(samples, trial, trial[i], samples.col(i).data(), inv) - std::log(others) + log_norm;
    }
    ++result.num_evaluations;
    return total / static_cast<double>(eval.size());
  };
  const double lo = std::log(std::max(nn.median / 10.0, 1e-9));
  const double hi = std::log(10.0 * nn.max);
  // Coarse grid, then golden section around the best grid point.
  constexpr int kGrid = 13;
  std::vector<double> grid_value(kGrid);
  int best = 0;
  for (int g = 0; g < kGrid; ++g) {
    grid_value[g] = mean_log_likelihood(lo + (hi - lo) * g / (kGrid - 1));
    if (grid_value[g] > grid_value[best]) best = g;
  }
  result.at_bracket_edge = best == 0 || best == kGrid - 1;
  double a = lo + (hi - lo) * std::max(0, best - 1) / (kGrid - 1);
  double b = lo + (hi - lo) * std::min(kGrid - 1, best + 1) / (kGrid - 1);
  const double phi = (std::sqrt(5.0) - 1.0) / 2.0;
  double x1 = b - phi * (b - a), x2 = a + phi * (b - a);
  double f1 = mean_log_likelihood(x1), f2 = mean_log_likelihood(x2);
  while (b - a > options.relative_tolerance) {  // width in log sigma = relative width in sigma
    if (f1 > f2) {
      b = x2; x2 = x1; f2 = f1; x1 = b - phi * (b - a); f1 = mean_log_likelihood(x1);
    } else {
      a = x1; x1 = x2; f1 = f2; x2 = a + phi * (b - a); f2 = mean_log_likelihood(x2);
    }
  }
  const double log_sigma = f1 > f2 ? x1 : x2;
  result.sigma = std::exp(log_sigma);
  result.mean_log_likelihood = std::max(f1, f2);
  result.usable = true;
  std::ostringstream message;
  message << "held-out points " << eval.size() << " over " << CountOf(trials_present, "trial") << ", searched sigma in ["
          << FormatDouble(std::exp(lo)) << ", " << FormatDouble(std::exp(hi)) << "] rad";
  if (result.at_bracket_edge) message << "; optimum at the edge of the search range";
  result.message = message.str();
  return result;
}

double KernelWidthReport::SigmaOf(SigmaRule rule) const {
  switch (rule) {
    case SigmaRule::kMaxNearestNeighbor: return max_nearest_neighbor;
    case SigmaRule::kSilverman: return silverman;
    case SigmaRule::kScott: return scott;
    case SigmaRule::kLeaveOneTrialOut:
      LEGTRACK_CHECK(leave_one_trial_out.has_value() && leave_one_trial_out->usable) << "no leave-one-trial-out sigma";
      return leave_one_trial_out->sigma;
    case SigmaRule::kFixed: break;
  }
  LEGTRACK_CHECK(false) << "the fixed rule has no computed sigma";
  return 0.0;
}

KernelWidthReport ComputeKernelWidthReport(const Eigen::MatrixXd& samples, const std::vector<int>& trial,
                                           const KernelWidthOptions& options) {
  options.Validate();
  CheckTrainingSamples(samples, "kernel width");
  KernelWidthReport report;
  report.nearest_neighbor = ComputeNearestNeighborStatistics(samples);
  report.max_nearest_neighbor = report.nearest_neighbor.max;
  report.silverman = SilvermanSigma(samples);
  report.scott = ScottSigma(samples);
  if (options.leave_one_trial_out) {
    report.leave_one_trial_out =
        LeaveOneTrialOutSigma(samples, trial, report.nearest_neighbor, options.leave_one_trial_out_options);
  }
  const auto& nn = report.nearest_neighbor;
  if (nn.max_to_p99 > options.isolated_ratio_threshold) {
    std::ostringstream w;
    w << "sample " << nn.argmax_sample;
    if (static_cast<int>(trial.size()) == samples.cols()) w << " (trial " << trial[nn.argmax_sample] << ")";
    w << " sets sigma: its nearest-neighbour distance " << FormatDouble(nn.max) << " rad is "
      << FormatDouble(nn.max_to_p99) << " x the 99th percentile (" << FormatDouble(nn.p99)
      << " rad); check that sample for a glitch, or choose another rule";
    report.isolated_sample_warning = w.str();
  }
  return report;
}

void VisitFields(KernelWidthOptions& o, OptionVisitor& v) {
  v.Field({"leave_one_trial_out", "Compute the leave-one-trial-out kernel width too"}, &o.leave_one_trial_out);
  v.Field({"max_evaluation_samples", "Leave-one-trial-out: held-out points per candidate sigma (0: all)"},
          &o.leave_one_trial_out_options.max_evaluation_samples);
  v.Field({"random_seed", "Leave-one-trial-out: seed of the draw of held-out points"},
          &o.leave_one_trial_out_options.random_seed);
  v.Field({"relative_tolerance", "Leave-one-trial-out: relative width at which the search in sigma stops"},
          &o.leave_one_trial_out_options.relative_tolerance);
  v.Field({"isolated_ratio_threshold", "Warn when the largest nearest-neighbour distance exceeds the 99th percentile by this factor"},
          &o.isolated_ratio_threshold);
}

}  // namespace legtrack
