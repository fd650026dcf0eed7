#include "prior/prior_tool.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <numbers>
#include <sstream>

#include "core/csv.h"
#include "core/error.h"
#include "core/joint_plausibility.h"
#include "core/log.h"
#include "core/option_fields.h"
#include "core/output_transaction.h"
#include "core/text.h"
#include "prior/prior_file.h"

namespace legtrack {
namespace {

std::string Fixed(double value, int digits) {
  std::ostringstream out;
  out << std::fixed << std::setprecision(digits) << value;
  return out.str();
}

std::string RadAndDeg(double rad) {
  return Fixed(rad, 5) + " rad (" + Fixed(rad * 180.0 / std::numbers::pi, 3) + " deg)";
}

// What a recording was and whose names and signs its angles came in, for `info`:
// "OpenSim motion, knee sign of rajagopal (guessed from the knee angles)", "training-set CSV written
// by legtrack", "training-set CSV of unknown origin (read as legtrack's names and signs)".
std::string DescribeRecordingSource(const RecordingInfo& r) {
  std::string format = r.format;
  if (r.format == "csv") {
    format = "training-set CSV";
  } else if (r.format == "opensim") {
    format = "OpenSim motion";
  } else if (r.format == "trc" || r.format == "c3d") {
    format = std::string(r.format == "trc" ? "TRC" : "C3D") + " markers";  // legtrack-convert's trials: angles from our IK
  } else if (r.format.empty()) {
    format = "format not recorded";
  }
  const std::string guessed_prefix = "auto:";
  if (r.source_model == "legtrack") {
    if (r.format == "trc" || r.format == "c3d") return format + " converted by legtrack";
    if (r.format == "synthetic") return "synthetic, legtrack's names and signs";
    return format + " written by legtrack";
  }
  if (r.source_model == "unknown" || r.source_model == "csv" || r.source_model.empty()) {
    // "csv": prior files from before the CSV's origin was recorded.
    return format + " of unknown origin (read as legtrack's names and signs)";
  }
  if (r.source_model.compare(0, guessed_prefix.size(), guessed_prefix) == 0) {
    return format + ", knee sign of " + r.source_model.substr(guessed_prefix.size()) + " (guessed from the knee angles)";
  }
  return format + ", knee sign of " + r.source_model + " (named)";
}

// A kernel wider than half a turn smooths every pose into every other: the inputs were angles in
// degrees read as radians (caught at reading for values beyond 180 degrees), or far too few.
void CheckPlausibleSigma(double sigma, const BuildPriorOptions& options) {
  if (sigma <= kMaxPlausibleJointAngle) return;
  std::string inputs = options.inputs.front().string();
  if (options.inputs.size() > 1) inputs += " and " + CountOf(options.inputs.size() - 1, "other file");
  ThrowInputError(inputs, "the kernel width sigma would be " + RadAndDeg(sigma) +
                              ", wider than half a turn: no pose prior is that vague",
                  "Check that the angles are radians (a file in degrees gives a sigma 57 times too large), "
                  "and give more frames");
}

}  // namespace

void VisitFields(BuildPriorOptions& o, OptionVisitor& v) {
  v.Section({"training", "The training set", "--"}, [&] { VisitFields(o.training, v); });
  VisitChoice(v, {"sigma_rule", "Kernel-width rule (max_nearest_neighbor: the paper's)"},
              &o.sigma_rule, SigmaRuleToString, StringToSigmaRule, SigmaRuleNames());
  v.Field({"fixed_sigma", "Kernel width in radians (with the fixed sigma rule)", "--sigma"}, &o.fixed_sigma);
}

void BuildPriorOptions::Validate() const {
  training.Validate();
  kernel_width.Validate();
  if (inputs.empty()) ThrowInputError("build", "no input files", "Give one or more .csv/.mot/.sto angle files");
  if (out.empty()) ThrowInputError("--out", "no output prior file given", "Pass --out PRIOR.yaml");
  if (sigma_rule == SigmaRule::kFixed) {
    if (!(fixed_sigma > 0.0) || !std::isfinite(fixed_sigma)) {
      ThrowInputError("--sigma", "must be a positive number of radians with the fixed rule");
    }
    if (fixed_sigma > kMaxPlausibleJointAngle / 2) {
      ThrowInputError("--sigma", FormatDouble(fixed_sigma) + " is " + FormatDegrees(fixed_sigma) +
                                     " read as radians, wider than a quarter turn",
                      "Give sigma in radians (0.1 rad is 5.7 degrees)");
    }
  } else if (fixed_sigma != 0.0) {
    ThrowInputError("--sigma", "is given but the sigma rule is " + SigmaRuleToString(sigma_rule),
                    "Use --sigma-rule fixed with --sigma");
  }
}

std::string BuildPriorSummary::BriefReport() const {
  std::ostringstream out;
  out << "prior of " << CountOf(num_samples, "sample") << " in " << dimension << "-D from " << CountOf(num_trials, "trial") << ", sigma "
      << RadAndDeg(sigma) << " (" << SigmaRuleToString(sigma_rule) << ")";
  return out.str();
}

BuildPriorSummary BuildPrior(const BuildPriorOptions& options) {
  options.Validate();
  // Both outputs checked before minutes of work, and written together (nothing changes on failure).
  CheckOutputFile(options.out, "--out");
  CheckOutputFile(DefaultSamplesPath(options.out), "the prior's samples file");
  const TrainingSet set = BuildTrainingSet(options.inputs, options.training);
  KernelWidthOptions kernel_options = options.kernel_width;
  kernel_options.leave_one_trial_out |= options.sigma_rule == SigmaRule::kLeaveOneTrialOut;
  BuildPriorSummary summary;
  summary.kernel_width = ComputeKernelWidthReport(set.samples, set.trial, kernel_options);
  summary.num_samples = set.num_samples();
  summary.dimension = set.dimension();
  summary.num_trials = set.num_trials();
  summary.sigma_rule = options.sigma_rule;
  if (options.sigma_rule == SigmaRule::kFixed) {
    summary.sigma = options.fixed_sigma;
  } else if (options.sigma_rule == SigmaRule::kLeaveOneTrialOut && !summary.kernel_width.leave_one_trial_out->usable) {
    ThrowInputError("--sigma-rule leave_one_trial_out", summary.kernel_width.leave_one_trial_out->message,
                    "Give recordings of at least 2 trials, or choose another rule");
  } else {
    summary.sigma = summary.kernel_width.SigmaOf(options.sigma_rule);
  }
  if (!summary.kernel_width.isolated_sample_warning.empty()) LogWarning(summary.kernel_width.isolated_sample_warning);
  CheckPlausibleSigma(summary.sigma, options);
  OutputTransaction transaction;
  WritePrior(options.out, set, summary.sigma, options.sigma_rule, options.training);
  transaction.Commit();
  return summary;
}

void VisitFields(PriorInfoOptions& o, OptionVisitor& v) {
  v.Field({"leave_one_trial_out", "Skip the (slower) leave-one-trial-out rule", "!--no-leave-one-trial-out"},
          &o.leave_one_trial_out);
}

void VisitFields(EvalPriorOptions& o, OptionVisitor& v) {
  v.Section({"density", "The density's search", "--"}, [&] { VisitFields(o.density, v); });
  v.Field({"num_threads", "Threads for the queries", "--threads"}, &o.num_threads);
}

void VisitFields(SamplePriorOptions& o, OptionVisitor& v) {
  v.Field({"count", "Number of poses"}, &o.count);
  v.Field({"seed", "Random seed"}, &o.seed);
}

std::string PriorInfoReport(const std::filesystem::path& prior_path, const PriorInfoOptions& options) {
  const LoadedPrior prior = LoadPrior(prior_path);
  const TrainingSet& set = prior.training_set;
  KernelWidthOptions kernel_options;
  kernel_options.leave_one_trial_out = options.leave_one_trial_out;
  const KernelWidthReport report = ComputeKernelWidthReport(set.samples, set.trial, kernel_options);
  std::ostringstream out;
  out << "prior: " << prior_path.string() << "\n";
  out << "samples: " << set.num_samples() << " (" << report.nearest_neighbor.num_distinct << " distinct) at "
      << FormatDouble(set.sample_rate) << " Hz, " << CountOf(set.num_trials(), "recording") << "\n";
  out << "joints (" << set.dimension() << "):";
  for (const auto& name : set.joint_names) out << " " << name;
  out << "\n";
  out << "sigma: " << RadAndDeg(prior.file.sigma) << " (rule " << SigmaRuleToString(prior.file.sigma_rule) << ")\n";
  out << "sigma by rule:\n";
  out << "  max_nearest_neighbor  " << RadAndDeg(report.max_nearest_neighbor) << "  (paper, default)\n";
  out << "  silverman             " << RadAndDeg(report.silverman) << "\n";
  out << "  scott                 " << RadAndDeg(report.scott) << "\n";
  if (report.leave_one_trial_out) {
    const auto& l = *report.leave_one_trial_out;
    if (l.usable) {
      out << "  leave_one_trial_out   " << RadAndDeg(l.sigma) << "  (mean held-out log-likelihood "
          << FormatDouble(l.mean_log_likelihood) << "; " << l.message << ")\n";
    } else {
      out << "  leave_one_trial_out   not available: " << l.message << "\n";
    }
  }
  const auto& nn = report.nearest_neighbor;
  out << "nearest-neighbour distance (distinct samples, rad): min " << Fixed(nn.min, 5) << ", median "
      << Fixed(nn.median, 5) << ", mean " << Fixed(nn.mean, 5) << ", p99 " << Fixed(nn.p99, 5) << ", max "
      << Fixed(nn.max, 5) << " at sample " << nn.argmax_sample << "; max/p99 " << Fixed(nn.max_to_p99, 3) << "\n";
  if (!report.isolated_sample_warning.empty()) out << "warning: " << report.isolated_sample_warning << "\n";
  out << "per-joint range (deg):\n";
  for (int k = 0; k < set.dimension(); ++k) {
    const double lo = set.samples.row(k).minCoeff() * 180.0 / std::numbers::pi;
    const double hi = set.samples.row(k).maxCoeff() * 180.0 / std::numbers::pi;
    out << "  " << std::left << std::setw(18) << set.joint_names[k] << std::right << std::setw(9) << Fixed(lo, 2)
        << " .. " << std::setw(8) << Fixed(hi, 2) << "\n";
  }
  out << "recordings:\n";
  for (const auto& r : set.recordings) {
    // The rate to 0.001 Hz (a rate from a time column is 59.99999999999999 Hz in full).
    out << "  " << r.path << ": " << DescribeRecordingSource(r) << "; "
        << FormatDouble(std::round(r.source_rate * 1000) / 1000) << " Hz, " << CountOf(r.num_samples, "sample");
    if (!r.sha256.empty()) out << ", sha256 " << r.sha256.substr(0, 12);
    out << "\n";
  }
  return out.str();
}

int EvaluatePriorCsv(const std::filesystem::path& prior_path, const std::filesystem::path& queries_csv,
                     const std::filesystem::path& out_csv, const EvalPriorOptions& options) {
  const int num_threads = options.num_threads;
  if (num_threads < 1 || num_threads > 1024) ThrowInputError("--threads", std::to_string(num_threads) + " is out of range", "Give 1 to 1024 threads");
  const std::string extension = Lower(queries_csv.extension().string());
  if (extension == ".mot" || extension == ".sto") {
    ThrowInputError(queries_csv.string(), "is an OpenSim motion file; eval reads a CSV of the prior's joint columns in radians",
                    "Give the training.csv legtrack-convert writes beside the .mot (its trials' angles in radians, at --rate), "
                    "or an angles.csv of legtrack-model pose");
  }
  CheckOutputFile(out_csv, "--out");
  const LoadedPrior loaded = LoadPrior(prior_path);
  const CsvTable table = ReadNumericCsv(queries_csv);
  std::vector<int> columns;
  for (const auto& name : loaded.training_set.joint_names) columns.push_back(table.RequireColumn(name));
  const int d = static_cast<int>(columns.size());
  Eigen::MatrixXd queries(d, static_cast<int>(table.NumRows()));
  for (size_t i = 0; i < table.NumRows(); ++i) {
    for (int k = 0; k < d; ++k) {
      const double v = table.rows[i][columns[k]];
      if (!std::isfinite(v)) {
        ThrowInputError(queries_csv.string() + " line " + std::to_string(table.line_numbers[i]) + ", column '" +
                            loaded.training_set.joint_names[k] + "'",
                        "value is not finite", "Queries must be finite joint angles in radians");
      }
      CheckPlausibleJointAngle(queries_csv.string() + " line " + std::to_string(table.line_numbers[i]) +
                                   ", column '" + loaded.training_set.joint_names[k] + "'",
                               loaded.training_set.joint_names[k], v);
      queries(k, static_cast<int>(i)) = v;
    }
  }
  const ParzenPrior prior = MakeParzenPrior(loaded, options.density);
  Eigen::VectorXd log_density;
  Eigen::MatrixXd gradient;
  prior.EvaluateBatch(queries, &log_density, &gradient, num_threads);
  std::vector<std::string> header = {"log_density"};
  for (const auto& name : loaded.training_set.joint_names) header.push_back("d_" + name);
  std::vector<std::vector<double>> rows(queries.cols());
  for (int q = 0; q < queries.cols(); ++q) {
    rows[q].push_back(log_density[q]);
    for (int k = 0; k < d; ++k) rows[q].push_back(gradient(k, q));
  }
  WriteNumericCsv(out_csv, header, rows);
  return static_cast<int>(queries.cols());
}

void SamplePriorCsv(const std::filesystem::path& prior_path, const SamplePriorOptions& options,
                    const std::filesystem::path& out_csv) {
  const int count = options.count;
  if (count < 1) ThrowInputError("--count", "must be >= 1");
  const LoadedPrior loaded = LoadPrior(prior_path);
  if (count > kMaxSampledPoses) {
    // What the request would cost: the poses in memory twice (matrix and rows) and the CSV text.
    const double d = loaded.training_set.dimension();
    const double memory_gb = count * (2 * d * sizeof(double) + sizeof(std::vector<double>)) / 1e9;
    const double csv_gb = count * d * 22 / 1e9;
    ThrowInputError("--count " + std::to_string(count),
                    CountOf(count, "pose") + " of " + CountOf(loaded.training_set.dimension(), "joint") +
                        " would take about " + Fixed(memory_gb, 1) + " GB of memory and " + Fixed(csv_gb, 1) +
                        " GB of CSV; at most " + CountOf(kMaxSampledPoses, "pose") + " are drawn in one run",
                    "Ask for fewer, or run again with other --seed values and join the files");
  }
  CheckOutputFile(out_csv, "--out");
  const ParzenPrior prior = MakeParzenPrior(loaded);
  const Eigen::MatrixXd poses = prior.Sample(count, options.seed);
  std::vector<std::vector<double>> rows(count);
  for (int c = 0; c < count; ++c) rows[c].assign(poses.col(c).data(), poses.col(c).data() + poses.rows());
  WriteNumericCsv(out_csv, loaded.training_set.joint_names, rows);
}

}  // namespace legtrack
