// The library side of `legtrack-prior` (build, info, eval, sample): the executable only parses the
// command line and calls these, so tests run the same code.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "prior/kernel_width.h"
#include "prior/parzen_prior.h"
#include "prior/training_set.h"

namespace legtrack {

struct BuildPriorOptions {
  std::vector<std::filesystem::path> inputs;  // angle files (.csv, .mot, .sto), one trial each
  std::filesystem::path out;                  // PRIOR.yaml; samples go to <stem>.samples.csv beside it
  TrainingSetOptions training;                // rates, joints, source model
  // Rule that sets the prior's sigma; kFixed uses fixed_sigma.
  SigmaRule sigma_rule = SigmaRule::kMaxNearestNeighbor;
  // Radians (> 0), only with kFixed.
  double fixed_sigma = 0.0;
  KernelWidthOptions kernel_width;
  void Validate() const;
};

// The options of BuildPriorOptions as declared fields (core/option_fields.h); inputs and out are the
// command's arguments, not options.
void VisitFields(BuildPriorOptions& options, OptionVisitor& visit);

struct BuildPriorSummary {
  int num_samples = 0;
  int dimension = 0;
  int num_trials = 0;
  double sigma = 0.0;
  SigmaRule sigma_rule = SigmaRule::kMaxNearestNeighbor;
  KernelWidthReport kernel_width;
  std::string BriefReport() const;
};

// Checks the output paths, reads the inputs, computes sigma, writes the prior and its samples
// together (one OutputTransaction: nothing is written, or replaced, when an input is bad, a sigma
// beyond half a turn comes out (angles in degrees?), or a write fails).
BuildPriorSummary BuildPrior(const BuildPriorOptions& options);

struct PriorInfoOptions {
  // Also the kernel width by leave-one-trial-out likelihood (slower: one density per held-out trial).
  bool leave_one_trial_out = true;
};
void VisitFields(PriorInfoOptions& options, OptionVisitor& visit);

// The text `legtrack-prior info` prints: N, rate, trials, joints, sigma of the file and by each rule,
// nearest-neighbour statistics, per-joint ranges, and the isolated-sample warning if any.
std::string PriorInfoReport(const std::filesystem::path& prior_path, const PriorInfoOptions& options = {});

struct EvalPriorOptions {
  ParzenPriorOptions density;  // the search and its tolerance
  // Threads for the queries. Range [1, 1024].
  int num_threads = 1;
};
void VisitFields(EvalPriorOptions& options, OptionVisitor& visit);

// Evaluates the prior at every row of `queries_csv` (its columns must include the prior's joints,
// radians; other columns are ignored) and writes `out_csv`: log_density, then d_<joint> for each
// joint (1/rad), one row per query, full double precision. Returns the number of queries.
int EvaluatePriorCsv(const std::filesystem::path& prior_path, const std::filesystem::path& queries_csv,
                     const std::filesystem::path& out_csv, const EvalPriorOptions& options = {});

// The most poses SamplePriorCsv draws in one run (about 200 MB of memory, 260 MB of CSV for 12 joints).
inline constexpr int kMaxSampledPoses = 1000000;

struct SamplePriorOptions {
  // Number of poses drawn. Range [1, kMaxSampledPoses].
  int count = 100;
  // Random seed: the same seed draws the same poses.
  uint64_t seed = 1;
};
void VisitFields(SamplePriorOptions& options, OptionVisitor& visit);

// Writes options.count poses drawn from the prior (columns: the prior's joints, radians). InputError
// for a count outside [1, kMaxSampledPoses], saying what the request would cost.
void SamplePriorCsv(const std::filesystem::path& prior_path, const SamplePriorOptions& options,
                    const std::filesystem::path& out_csv);

}  // namespace legtrack
