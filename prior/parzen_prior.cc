#include "prior/parzen_prior.h"

#include <flann/flann.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <set>
#include <sstream>

#include "core/csv.h"
#include "core/enum_names.h"
#include "core/error.h"
#include "core/option_fields.h"
#include "core/parallel.h"
#include "prior/kernel_sum.h"
#include "core/text.h"

namespace legtrack {
namespace {

constexpr double kNegativeInfinity = -std::numeric_limits<double>::infinity();

// Running log-sum-exp of the kernel exponents e_i = -|s_i - x|^2 / (2 sigma^2), with the weighted
// sum of (s_i - x), all scaled by exp(-max_exponent).
struct KernelSum {
  double max_exponent = kNegativeInfinity;
  double sum = 0.0;
  std::array<double, kNumJoints> shift{};
  int count = 0;
  double min_squared_distance = std::numeric_limits<double>::infinity();

  void Rescale(double new_max, int d) {
    const double f = std::exp(max_exponent - new_max);  // 0 when max_exponent is -inf
    sum *= f;
    for (int k = 0; k < d; ++k) shift[k] *= f;
    max_exponent = new_max;
  }
};

// Sums kernels as FLANN's tree search reports samples inside the radius: no result list.
class KernelSumResultSet : public flann::ResultSet<double> {
 public:
  KernelSumResultSet(const double* samples, int d, const double* x, double inverse_two_sigma2, double radius2,
                     bool want_shift, KernelSum* out)
      : samples_(samples), d_(d), x_(x), inv_(inverse_two_sigma2), radius2_(radius2), want_shift_(want_shift),
        out_(out) {}
  bool full() const override { return true; }
  double worstDist() const override { return radius2_; }
  void addPoint(double squared_distance, size_t index) override {  // FLANN's L2 is squared
    KernelSum& s = *out_;
    ++s.count;
    s.min_squared_distance = std::min(s.min_squared_distance, squared_distance);
    const double e = -squared_distance * inv_;
    if (e > s.max_exponent) s.Rescale(e, want_shift_ ? d_ : 0);
    const double w = std::exp(e - s.max_exponent);
    s.sum += w;
    if (want_shift_) {
      const double* p = samples_ + index * static_cast<size_t>(d_);
      for (int k = 0; k < d_; ++k) s.shift[k] += w * (p[k] - x_[k]);
    }
  }

 private:
  const double* samples_;
  int d_;
  const double* x_;
  double inv_;
  double radius2_;
  bool want_shift_;
  KernelSum* out_;
};

}  // namespace

namespace {

constexpr EnumName<DensitySearch> kDensitySearchNames[] = {
    {DensitySearch::kAuto, "auto"},
    {DensitySearch::kBruteForce, "brute_force"},
    {DensitySearch::kTruncated, "truncated"},
    {DensitySearch::kBlockCulled, "block_culled"},
};

}  // namespace

std::string DensitySearchToString(DensitySearch search) { return EnumToName(kDensitySearchNames, search); }

DensitySearch StringToDensitySearch(const std::string& text, const std::string& where) {
  return EnumFromName(kDensitySearchNames, text, where, "density search");
}

void VisitFields(ParzenPriorOptions& o, OptionVisitor& v) {
  VisitChoice(v, {"search", "How queries visit the samples"}, &o.search, kDensitySearchNames, "density search");
  v.Field({"auto_brute_force_max_samples", "Automatic search: brute force up to this many samples", kNoFlag},
          &o.auto_brute_force_max_samples);
  v.Field({"log_density_tolerance", "Truncated search: bound on the log-density error", "--tolerance"},
          &o.log_density_tolerance);
  v.Field({"radius_margin", "Truncated search: first radius margin, sigmas", kNoFlag}, &o.radius_margin);
}

void ParzenPriorOptions::Validate() const {
  if (auto_brute_force_max_samples < 1) ThrowInputError("auto_brute_force_max_samples", "must be >= 1");
  if (!(log_density_tolerance > 0.0 && log_density_tolerance < 1.0)) {
    ThrowInputError("log_density_tolerance", "must be in (0, 1), got " + FormatDouble(log_density_tolerance),
                    "The default 1e-9 matches brute force to 1e-9 in log-density");
  }
  if (!(radius_margin >= 0.0) || !std::isfinite(radius_margin)) {
    ThrowInputError("radius_margin", "must be a finite number >= 0 (sigmas)");
  }
}

void PriorRowOptions::Validate() const {
  if (!(prior_weight >= 0.0) || !std::isfinite(prior_weight)) {
    ThrowInputError("prior_weight", "must be a finite number >= 0, got " + FormatDouble(prior_weight));
  }
  if (!(step > 0.0 && step <= 1.0)) ThrowInputError("step", "must be in (0, 1], got " + FormatDouble(step));
}

std::string ModeSearchSummary::BriefReport() const {
  std::ostringstream out;
  out << (converged ? "converged" : "not converged") << " after " << iterations << " mean-shift steps, log p "
      << FormatDouble(log_density) << ", |grad| " << FormatDouble(gradient_norm) << " 1/rad, last step "
      << FormatDouble(last_step) << " rad";
  return out.str();
}

struct ParzenPrior::Impl {
  std::vector<std::string> joint_names;
  std::vector<int> joint_indices;
  Eigen::MatrixXd samples;  // d x N, column-major: sample i contiguous
  int d = 0;
  int n = 0;
  double sigma = 0.0;
  double inverse_two_sigma2 = 0.0;
  double log_normalization = 0.0;
  ParzenPriorOptions options;
  DensitySearch search = DensitySearch::kBruteForce;
  std::unique_ptr<flann::KDTreeSingleIndex<flann::L2<double>>> index;
  double log_n_over_tol = 0.0;
  // kBruteForce and kBlockCulled: the samples in blocks (kernel_sum.h).
  std::unique_ptr<internal::KernelBlocks> blocks;

  void BlockSum(const double* x, bool want_shift, KernelSum* s) const {
    internal::KernelSumResult r;
    internal::SumKernels(blocks->layout(), x, search == DensitySearch::kBlockCulled, want_shift, &r);
    s->max_exponent = r.max_exponent;
    s->sum = r.sum;
    for (int k = 0; k < d; ++k) s->shift[k] = r.shift[k];
  }

  void RadiusSum(const double* x, double radius2, bool want_shift, KernelSum* s) const {
    *s = KernelSum();
    KernelSumResultSet result(samples.data(), d, x, inverse_two_sigma2, radius2, want_shift, s);
    index->findNeighbors(result, x, flann::SearchParams(flann::FLANN_CHECKS_UNLIMITED, 0.0f, false));
  }

  // log of the omitted-to-kept weight bound B (see the header).
  double LogTruncationBound(const KernelSum& s, double radius2) const {
    if (s.count == 0) return std::numeric_limits<double>::infinity();
    if (s.count >= n) return kNegativeInfinity;
    return std::log(static_cast<double>(n - s.count)) - (radius2 - s.min_squared_distance) * inverse_two_sigma2;
  }

  void Truncated(const double* x, bool want_shift, KernelSum* s) const {
    const double sigma2 = sigma * sigma;
    double radius2 = sigma2 * (options.radius_margin * options.radius_margin + 2.0 * log_n_over_tol);
    RadiusSum(x, radius2, want_shift, s);
    const double log_tol = std::log(options.log_density_tolerance);
    if (LogTruncationBound(*s, radius2) <= log_tol) return;
    double min_d2 = s->min_squared_distance;
    if (s->count == 0) {
      // Far from the data: the nearest sample sizes the radius (1-NN fallback).
      flann::KNNSimpleResultSet<double> nearest(1);
      index->findNeighbors(nearest, x, flann::SearchParams(flann::FLANN_CHECKS_UNLIMITED, 0.0f, false));
      min_d2 = nearest.worstDist();
    }
    // Slightly more than the bound needs, so that rounding in FLANN's distances cannot break it.
    radius2 = min_d2 + 2.0 * sigma2 * log_n_over_tol * (1.0 + 1e-12) + 1e-300;
    RadiusSum(x, radius2, want_shift, s);
    LEGTRACK_CHECK(s->count > 0) << "radius search around the nearest sample found nothing";
  }

  double Evaluate(const double* x, double* shift) const {
    KernelSum s;
    if (search == DensitySearch::kTruncated) {
      Truncated(x, shift != nullptr, &s);
    } else {
      BlockSum(x, shift != nullptr, &s);
    }
    if (shift != nullptr) {
      for (int k = 0; k < d; ++k) shift[k] = s.shift[k] / s.sum;
    }
    return s.max_exponent + std::log(s.sum) + log_normalization;
  }
};

ParzenPrior::ParzenPrior(std::vector<std::string> joint_names, Eigen::MatrixXd samples, double sigma,
                         const ParzenPriorOptions& options)
    : impl_(std::make_unique<Impl>()) {
  options.Validate();
  Impl& m = *impl_;
  if (joint_names.empty() || static_cast<int>(joint_names.size()) > kNumJoints) {
    ThrowInputError("prior joints", "need 1 to 12 joint names, got " + std::to_string(joint_names.size()));
  }
  std::set<std::string> seen;
  for (const auto& name : joint_names) {
    const int j = JointIndexFromName(name);
    if (j < 0) ThrowInputError("prior joints", "'" + name + "' is not a joint name", "Use DESIGN.md's names");
    if (!seen.insert(name).second) ThrowInputError("prior joints", "'" + name + "' is listed twice");
    m.joint_indices.push_back(j);
  }
  if (samples.rows() != static_cast<int>(joint_names.size())) {
    ThrowInputError("prior samples", "have " + CountOf(samples.rows(), "row") + " for " +
                                         CountOf(joint_names.size(), "joint"));
  }
  if (samples.cols() < 1) ThrowInputError("prior samples", "the training set is empty");
  if (!samples.allFinite()) ThrowInputError("prior samples", "contain NaN or infinite values");
  if (!(sigma > 0.0) || !std::isfinite(sigma)) {
    ThrowInputError("sigma", "must be a positive finite number of radians, got " + FormatDouble(sigma));
  }
  m.joint_names = std::move(joint_names);
  m.samples = std::move(samples);
  m.d = static_cast<int>(m.samples.rows());
  m.n = static_cast<int>(m.samples.cols());
  m.sigma = sigma;
  m.inverse_two_sigma2 = 1.0 / (2.0 * sigma * sigma);
  m.log_normalization = -std::log(static_cast<double>(m.n)) - 0.5 * m.d * std::log(2.0 * std::numbers::pi * sigma * sigma);
  m.options = options;
  m.search = options.search;
  if (m.search == DensitySearch::kAuto) {
    m.search = m.n <= options.auto_brute_force_max_samples ? DensitySearch::kBruteForce : DensitySearch::kBlockCulled;
  }
  m.log_n_over_tol = std::log(static_cast<double>(m.n)) - std::log(options.log_density_tolerance);
  if (m.search != DensitySearch::kTruncated) {
    m.blocks = std::make_unique<internal::KernelBlocks>(m.samples.data(), m.d, m.n, sigma, options.log_density_tolerance);
  } else {
    flann::Matrix<double> data(m.samples.data(), static_cast<size_t>(m.n), static_cast<size_t>(m.d));
    m.index = std::make_unique<flann::KDTreeSingleIndex<flann::L2<double>>>(
        data, flann::KDTreeSingleIndexParams(/*leaf_max_size=*/16));
    m.index->buildIndex();
  }
}

ParzenPrior::~ParzenPrior() = default;
ParzenPrior::ParzenPrior(ParzenPrior&&) noexcept = default;
ParzenPrior& ParzenPrior::operator=(ParzenPrior&&) noexcept = default;

int ParzenPrior::dimension() const { return impl_->d; }
int ParzenPrior::num_samples() const { return impl_->n; }
double ParzenPrior::sigma() const { return impl_->sigma; }
const std::vector<std::string>& ParzenPrior::joint_names() const { return impl_->joint_names; }
const std::vector<int>& ParzenPrior::joint_indices() const { return impl_->joint_indices; }
const Eigen::MatrixXd& ParzenPrior::samples() const { return impl_->samples; }
DensitySearch ParzenPrior::search() const { return impl_->search; }
double ParzenPrior::log_normalization() const { return impl_->log_normalization; }

double ParzenPrior::LogDensity(const double* x) const { return impl_->Evaluate(x, nullptr); }

double ParzenPrior::LogDensityAndGradient(const double* x, double* gradient) const {
  if (gradient == nullptr) return impl_->Evaluate(x, nullptr);
  const double log_p = impl_->Evaluate(x, gradient);  // shift = m - x
  const double inv_sigma2 = 1.0 / (impl_->sigma * impl_->sigma);
  for (int k = 0; k < impl_->d; ++k) gradient[k] *= inv_sigma2;
  return log_p;
}

double ParzenPrior::KernelMean(const double* x, double* mean) const {
  const double log_p = impl_->Evaluate(x, mean);
  for (int k = 0; k < impl_->d; ++k) mean[k] += x[k];
  return log_p;
}

double ParzenPrior::LogDensity(const JointAngles& angles) const {
  std::array<double, kNumJoints> x;
  for (int k = 0; k < impl_->d; ++k) x[k] = angles[impl_->joint_indices[k]];
  return LogDensity(x.data());
}

double ParzenPrior::LogDensityAndGradient(const JointAngles& angles, JointAngles* gradient) const {
  std::array<double, kNumJoints> x, g;
  for (int k = 0; k < impl_->d; ++k) x[k] = angles[impl_->joint_indices[k]];
  const double log_p = LogDensityAndGradient(x.data(), gradient ? g.data() : nullptr);
  if (gradient != nullptr) {
    gradient->setZero();
    for (int k = 0; k < impl_->d; ++k) (*gradient)[impl_->joint_indices[k]] = g[k];
  }
  return log_p;
}

PriorRows ParzenPrior::ComputePriorRows(const JointAngles& angles, int num_correspondences,
                                        const PriorRowOptions& options) const {
  LEGTRACK_CHECK(num_correspondences >= 0) << num_correspondences;
  LEGTRACK_CHECK(options.prior_weight >= 0.0 && options.step > 0.0 && options.step <= 1.0)
      << "invalid PriorRowOptions (call Validate() where they are read)";
  std::array<double, kNumJoints> x, shift;
  for (int k = 0; k < impl_->d; ++k) x[k] = angles[impl_->joint_indices[k]];
  PriorRows rows;
  rows.log_density = impl_->Evaluate(x.data(), shift.data());  // shift = m - theta
  rows.num_rows = impl_->d;
  const double weight = options.prior_weight * std::sqrt(static_cast<double>(num_correspondences));
  for (int k = 0; k < impl_->d; ++k) {
    rows.joint[k] = impl_->joint_indices[k];
    rows.weight[k] = weight;
    rows.rhs[k] = weight * options.step * shift[k];
  }
  return rows;
}

void ParzenPrior::EvaluateBatch(const Eigen::MatrixXd& queries, Eigen::VectorXd* log_density,
                                Eigen::MatrixXd* gradient, int num_threads) const {
  LEGTRACK_CHECK(queries.rows() == impl_->d) << "queries have " << queries.rows() << " rows, prior " << impl_->d;
  LEGTRACK_CHECK(log_density != nullptr && num_threads >= 1);
  const int m = static_cast<int>(queries.cols());
  log_density->resize(m);
  if (gradient != nullptr) gradient->resize(impl_->d, m);
  auto work = [&](int64_t begin, int64_t end) {
    for (int64_t q = begin; q < end; ++q) {
      (*log_density)[q] =
          LogDensityAndGradient(queries.col(q).data(), gradient ? gradient->col(q).data() : nullptr);
    }
  };
  ParallelForRanges(0, m, work, {.num_threads = std::min(num_threads, std::max(1, m))});
}

ModeSearchSummary ParzenPrior::FindMode(const double* start, double* mode, int max_iterations,
                                        double tolerance) const {
  const int d = impl_->d;
  std::array<double, kNumJoints> x, mean;
  std::copy(start, start + d, x.begin());
  ModeSearchSummary summary;
  for (summary.iterations = 0; summary.iterations < max_iterations; ++summary.iterations) {
    KernelMean(x.data(), mean.data());
    double step2 = 0.0;
    for (int k = 0; k < d; ++k) step2 += (mean[k] - x[k]) * (mean[k] - x[k]);
    x = mean;
    summary.last_step = std::sqrt(step2);
    if (summary.last_step < tolerance) {
      summary.converged = true;
      ++summary.iterations;
      break;
    }
  }
  std::array<double, kNumJoints> g;
  summary.log_density = LogDensityAndGradient(x.data(), g.data());
  double g2 = 0.0;
  for (int k = 0; k < d; ++k) g2 += g[k] * g[k];
  summary.gradient_norm = std::sqrt(g2);
  std::copy(x.begin(), x.begin() + d, mode);
  return summary;
}

Eigen::MatrixXd ParzenPrior::Sample(int count, uint64_t seed) const {
  LEGTRACK_CHECK(count >= 0);
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> pick(0, impl_->n - 1);
  std::normal_distribution<double> normal(0.0, impl_->sigma);
  Eigen::MatrixXd out(impl_->d, count);
  for (int c = 0; c < count; ++c) {
    const int i = pick(rng);
    for (int k = 0; k < impl_->d; ++k) out(k, c) = impl_->samples(k, i) + normal(rng);
  }
  return out;
}

}  // namespace legtrack
