// Kernel width (sigma, radians) of the Parzen prior.
//
// The paper's rule (the default): sigma = max over training samples of the distance to the nearest
// other sample, "the next sample is always within one standard deviation". Computed exactly with
// FLANN's KDTreeSingleIndex (exact search; FLANN's L2 distances are squared, we take the root).
// Duplicate samples are removed for this computation only (a duplicate's nearest neighbour is at
// distance 0); the density keeps every sample.
//
// Consequences worth knowing: in a time series the nearest neighbour is usually the next frame, so
// sigma ~ peak joint speed x frame interval (hence one sample rate for all data), and one isolated
// sample (a glitch, a lone trial) sets sigma for everyone: the report names it. Modes closer than
// about 2 sigma merge: with the default rule the paper's two-legs example (left leg front / right
// leg back and the reverse, two samples only) gets sigma = their distance and one merged mode at the
// midpoint; a smaller sigma keeps the two modes apart (see tests/prior).
//
// Alternatives (reported by `legtrack-prior info`): Silverman's and Scott's rules of thumb for an
// isotropic Gaussian kernel, and leave-one-trial-out maximum likelihood (leave-one-sample-out is
// degenerate on time series: the neighbouring frame makes sigma -> 0).
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

namespace legtrack {

enum class SigmaRule {
  kMaxNearestNeighbor,   // the paper's rule (default)
  kSilverman,            // (4 / (d + 2))^(1/(d+4)) n^(-1/(d+4)) s, s = RMS of per-joint std devs
  kScott,                // n^(-1/(d+4)) s
  kLeaveOneTrialOut,     // argmax_sigma sum_t sum_{x in t} log p_{not t}(x; sigma)
  kFixed,                // given by the user
};
std::string SigmaRuleToString(SigmaRule rule);  // "max_nearest_neighbor", "silverman", ...
// InputError naming `where`, the text and the accepted names when `text` names no rule.
SigmaRule StringToSigmaRule(const std::string& text, const std::string& where = "sigma_rule");
// The rules' names, in the order of the enum.
std::vector<std::string> SigmaRuleNames();

struct NearestNeighborStatistics {
  int num_samples = 0;
  int num_distinct = 0;
  // Per distinct sample: distance to the nearest other distinct sample (radians) and the index of
  // one original sample with those coordinates.
  std::vector<double> distances;
  std::vector<int> sample_index;
  double min = 0.0, median = 0.0, mean = 0.0, p99 = 0.0, max = 0.0;  // radians
  int argmax_sample = -1;  // original sample index with the largest NN distance
  double max_to_p99 = 0.0; // max / p99: >> 1 means one isolated sample sets sigma
};

// Exact nearest-neighbour distances (FLANN KDTreeSingleIndex, single tree, exact search). Samples:
// dimension x N, radians. Requires >= 2 distinct samples (checked). Cost O(N log N) for low intrinsic
// dimension; about 0.1-0.3 s for N = 100,000 in 12-D walking data here.
NearestNeighborStatistics ComputeNearestNeighborStatistics(const Eigen::MatrixXd& samples);

// RMS over joints of the per-joint standard deviation (the scale the rules of thumb use), radians.
double AverageStandardDeviation(const Eigen::MatrixXd& samples);
double SilvermanSigma(const Eigen::MatrixXd& samples);
double ScottSigma(const Eigen::MatrixXd& samples);

struct LeaveOneTrialOutOptions {
  // Held-out points evaluated per candidate sigma (spread over trials by a seeded draw); the cost of
  // one candidate is this x N kernel evaluations. 0 = every sample. Range >= 0.
  int max_evaluation_samples = 400;
  // Seed of the draw above (any value); fixed so that reports are reproducible.
  int random_seed = 1;
  // Golden-section search in log(sigma) stops when the bracket is below this relative width (> 0).
  double relative_tolerance = 1e-3;
  void Validate() const;
};

struct LeaveOneTrialOutResult {
  bool usable = false;       // false with fewer than 2 trials
  std::string message;       // why not usable, or where the optimum lies
  double sigma = 0.0;        // radians
  double mean_log_likelihood = 0.0;  // per held-out point at sigma
  int num_evaluations = 0;
  bool at_bracket_edge = false;  // optimum at the search bound (the likelihood may keep rising)
};

// Maximises the held-out log-likelihood over sigma in [nn.min/10 (or 1e-6), 10 x nn.max]: for each
// trial, its points are scored by the density of all other trials. `trial[i]` labels sample i.
LeaveOneTrialOutResult LeaveOneTrialOutSigma(const Eigen::MatrixXd& samples, const std::vector<int>& trial,
                                             const NearestNeighborStatistics& nn,
                                             const LeaveOneTrialOutOptions& options = {});

// Every rule for one training set (what `legtrack-prior info` prints).
struct KernelWidthReport {
  NearestNeighborStatistics nearest_neighbor;
  double max_nearest_neighbor = 0.0;  // the paper's sigma
  double silverman = 0.0;
  double scott = 0.0;
  std::optional<LeaveOneTrialOutResult> leave_one_trial_out;  // computed when asked
  // Non-empty when one isolated sample drives sigma (max / p99 above the threshold): names the
  // sample and the ratio.
  std::string isolated_sample_warning;
  // The sigma of a rule (kFixed: not available, checked).
  double SigmaOf(SigmaRule rule) const;
};

struct KernelWidthOptions {
  // Compute leave-one-trial-out too (cost: about 25 x max_evaluation_samples x N kernels).
  bool leave_one_trial_out = false;
  LeaveOneTrialOutOptions leave_one_trial_out_options;
  // Warn when max NN distance / 99th-percentile NN distance exceeds this (> 1). 2 means the sample
  // that sets sigma is twice as far from its neighbour as 99% of the others are.
  double isolated_ratio_threshold = 2.0;
  void Validate() const;
};

// KernelWidthOptions as declared fields (core/option_fields.h), the leave-one-trial-out options flat
// beside leave_one_trial_out: max_evaluation_samples, random_seed, relative_tolerance.
class OptionVisitor;
void VisitFields(KernelWidthOptions& options, OptionVisitor& visit);

// `trial` may be empty (leave-one-trial-out then reports itself unusable).
KernelWidthReport ComputeKernelWidthReport(const Eigen::MatrixXd& samples, const std::vector<int>& trial,
                                           const KernelWidthOptions& options = {});

}  // namespace legtrack
