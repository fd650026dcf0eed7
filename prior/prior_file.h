// The prior file (YAML) and its samples CSV, as DESIGN.md fixes them:
//   samples: <path of the samples CSV, relative to the prior file>
//   joint_names: [...]            sigma: <rad>         sigma_rule: max_nearest_neighbor | ...
//   sample_rate: <Hz>             num_samples: <N>
//   recordings: [{path, sha256, format, source_model, source_rate, num_source_rows, num_samples}]
//   build: {sample_rate, csv_rate, joints, source_model}   (the resolved options it was built with)
//   program: "legtrack x.y.z"
// The samples CSV has the joint columns (radians) and `trial` (index into recordings).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "prior/kernel_width.h"
#include "prior/parzen_prior.h"
#include "prior/training_set.h"

namespace legtrack {

struct PriorFile {
  std::filesystem::path samples;  // relative to the prior file's folder (as written)
  std::vector<std::string> joint_names;
  double sigma = 0.0;             // radians
  SigmaRule sigma_rule = SigmaRule::kMaxNearestNeighbor;
  double sample_rate = 60.0;      // Hz
  int num_samples = 0;
  std::vector<RecordingInfo> recordings;
  TrainingSetOptions build;       // options the training set was built with
  std::string program;            // VersionString() of the writer
};

// The samples CSV name written beside `prior_path`: "<stem>.samples.csv".
std::filesystem::path DefaultSamplesPath(const std::filesystem::path& prior_path);

// Writes the samples CSV (beside the prior, DefaultSamplesPath) and then the YAML, each atomically;
// the YAML, written last, is what makes the pair visible as a prior.
void WritePrior(const std::filesystem::path& prior_path, const TrainingSet& set, double sigma, SigmaRule rule,
                const TrainingSetOptions& build);

struct LoadedPrior {
  std::filesystem::path path;  // the YAML
  PriorFile file;
  TrainingSet training_set;    // samples, trials, joint names, rate and recordings from the file
};

// Reads a prior file and its samples. InputError (file:line:col, key) for a missing or unknown key,
// a wrong type, an unknown sigma rule or joint name, sigma <= 0, and a samples CSV that disagrees
// with the YAML (missing joint column, row count different from num_samples, bad numbers).
LoadedPrior LoadPrior(const std::filesystem::path& prior_path);

// The density of a loaded prior.
ParzenPrior MakeParzenPrior(const LoadedPrior& prior, const ParzenPriorOptions& options = {});

}  // namespace legtrack
