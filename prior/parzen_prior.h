// The Parzen (kernel density) pose prior of Section 3 of the paper, with an isotropic Gaussian kernel
// of width sigma in the d-dimensional joint space of the prior (d = its number of joints, <= 12):
//
//   p(theta) = 1/N sum_i (2 pi sigma^2)^(-d/2) exp(-|theta_i - theta|^2 / (2 sigma^2))
//
// (the paper's eq. 9 prints the 1-D factor; in d dimensions it is (2 pi sigma^2)^(-d/2)). Everything
// is computed in log space by log-sum-exp, so queries far from the data give a finite, correct value
// and a gradient that still points to the data. The gradient of log p is eq. (10) with the weights of
// eq. (11): grad = (m - theta) / sigma^2, m the kernel-weighted mean of the samples (the mean-shift
// target).
//
// Units: radians for angles and sigma, 1/rad for the gradient. Vectors passed as `const double*`
// hold dimension() values in joint_names() order; JointAngles overloads take the full 12-vector
// (kJointNames order) and use the prior's joints only (uniform over the others and over the root).
//
// Search methods (DensitySearch): kBruteForce sums every sample in vectorised blocks; kTruncated
// sums the samples of a FLANN radius search, with a bound on the weight left out; kBlockCulled sums
// blocks nearest first and stops once the bound on the rest is at most tol x the sum so far; kAuto
// picks by N. Their bounds and measured speeds: docs/METHODS.md#prior-the-parzen-priors-sums-priorparzen_priorh.
// All query methods are const and thread-safe: one prior serves many tracker threads.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/joints.h"

namespace legtrack {

enum class DensitySearch { kAuto, kBruteForce, kTruncated, kBlockCulled };
// "auto", "brute_force", "truncated", "block_culled".
std::string DensitySearchToString(DensitySearch search);
// InputError naming `where`, the text and the accepted names for an unknown name.
DensitySearch StringToDensitySearch(const std::string& text, const std::string& where = "search");

struct ParzenPriorOptions {
  // How queries visit the samples (the header comment; docs/METHODS.md). kAuto picks by N.
  DensitySearch search = DensitySearch::kAuto;
  // kAuto uses brute force up to this many samples (>= 1), block culling above: up to 4 blocks of
  // 64 samples, where there is little to cull.
  int auto_brute_force_max_samples = 256;
  // kTruncated and kBlockCulled: bound on |log p_truncated - log p| per query (> 0, < 1). Smaller
  // costs more samples: the kept radius grows like sqrt(2 ln(N / tol)) sigma (about 8 sigma at
  // N = 1e5, tol = 1e-9, for FLANN; somewhat less for block culling, whose bound uses the sum).
  double log_density_tolerance = 1e-9;
  // kTruncated: the first radius allows the nearest sample up to this many sigmas away without the
  // fallback (>= 0). Near the data d_min < sigma almost always; far queries fall back anyway.
  double radius_margin = 1.0;
  // Throws InputError naming the field.
  void Validate() const;
};

class OptionVisitor;
// The fields of ParzenPriorOptions as declared options (core/option_fields.h).
void VisitFields(ParzenPriorOptions& options, OptionVisitor& visit);

// The solver rows of the prior (DESIGN.md "Prior in the solver"). With tau = step * sigma^2 in
// theta_j <- theta_j + tau * d_t theta_j (eq. 10), the 1/sigma^2 cancels and row k reads, in
// increments like the image rows:  weight[k] * delta_theta_{joint[k]} = rhs[k],
// rhs[k] = weight[k] * step * (m_j - theta_j), m the kernel-weighted mean (eq. 11 weights).
struct PriorRowOptions {
  // Scale of the prior rows against the image rows (>= 0). Image rows are in metres and prior rows
  // in radians, so this is in metres per radian; the row weight is
  // prior_weight * sqrt(num_correspondences) (duplicating every correspondence then leaves the
  // solution unchanged). 1 = the paper's "equal weighting"; the tracking stage tunes it.
  double prior_weight = 1.0;
  // tau / sigma^2 of the paper (0.125 "yielded stable results"), range (0, 1]: 1 jumps to the
  // mean-shift target in one step.
  double step = 0.125;
  void Validate() const;
};

struct PriorRows {
  int num_rows = 0;                     // = the prior's dimension
  std::array<int, kNumJoints> joint{};  // joint index (kJointNames); column 6 + joint in the 18-vector
  std::array<double, kNumJoints> weight{};  // coefficient of delta_theta_joint
  std::array<double, kNumJoints> rhs{};     // right-hand side, radians x weight
  double log_density = 0.0;             // log p at the query
};

// Outcome of FindMode (a Summary, not an exception).
struct ModeSearchSummary {
  bool converged = false;
  int iterations = 0;
  double log_density = 0.0;    // at the end point
  double gradient_norm = 0.0;  // |grad log p| at the end point, 1/rad
  double last_step = 0.0;      // length of the last mean-shift step, rad
  std::string BriefReport() const;
};

class ParzenPrior {
 public:
  // joint_names: the prior's joints (each in kJointNames, no repeats); samples: dimension x N,
  // radians; sigma > 0 radians. InputError for a bad name, a non-finite sample, sigma <= 0,
  // fewer than 1 sample, or invalid options.
  ParzenPrior(std::vector<std::string> joint_names, Eigen::MatrixXd samples, double sigma,
              const ParzenPriorOptions& options = {});
  ~ParzenPrior();
  ParzenPrior(ParzenPrior&&) noexcept;
  ParzenPrior& operator=(ParzenPrior&&) noexcept;

  int dimension() const;
  int num_samples() const;
  double sigma() const;
  const std::vector<std::string>& joint_names() const;
  const std::vector<int>& joint_indices() const;  // into kJointNames
  const Eigen::MatrixXd& samples() const;         // dimension x N
  DensitySearch search() const;                   // resolved (never kAuto)
  // -log N - d/2 log(2 pi sigma^2): log p = this + log sum_i exp(-|.|^2 / (2 sigma^2)).
  double log_normalization() const;

  // log p(x).
  double LogDensity(const double* x) const;
  // log p(x) and, if gradient != nullptr, d log p / dx (dimension() values, 1/rad).
  double LogDensityAndGradient(const double* x, double* gradient) const;
  // log p(x) and the kernel-weighted mean m of the samples (eq. 11 weights) into `mean`.
  double KernelMean(const double* x, double* mean) const;

  // Full 12-vector versions (the tracker's): the prior's joints are taken from `angles`.
  double LogDensity(const JointAngles& angles) const;
  // Gradient as a 12-vector, zero for joints outside the prior.
  double LogDensityAndGradient(const JointAngles& angles, JointAngles* gradient) const;
  // The appended solver rows at `angles` for a frame with `num_correspondences` image
  // correspondences (>= 0; 0 gives weight 0 rows).
  PriorRows ComputePriorRows(const JointAngles& angles, int num_correspondences,
                             const PriorRowOptions& options = {}) const;

  // Batch evaluation: queries dimension x M; log_density gets M values, gradient (if not null)
  // dimension x M. num_threads >= 1 splits the queries over threads.
  void EvaluateBatch(const Eigen::MatrixXd& queries, Eigen::VectorXd* log_density, Eigen::MatrixXd* gradient,
                     int num_threads = 1) const;

  // Mean-shift iteration x <- m(x) from `start` until the step is below `tolerance` radians or
  // `max_iterations`. Each step does not decrease the density (Comaniciu & Meer 2002).
  ModeSearchSummary FindMode(const double* start, double* mode, int max_iterations = 500,
                             double tolerance = 1e-10) const;

  // `count` poses drawn from the density: a uniformly chosen sample plus N(0, sigma^2 I). Same seed,
  // same poses. Returns dimension x count.
  Eigen::MatrixXd Sample(int count, uint64_t seed) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace legtrack
