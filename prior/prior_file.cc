#include "prior/prior_file.h"

#include <yaml-cpp/yaml.h>

#include "core/cli.h"
#include "core/error.h"
#include "core/csv.h"
#include "core/joint_plausibility.h"
#include "core/joints.h"
#include "core/yaml_io.h"
#include "core/text.h"
#include "core/yaml_kind.h"

namespace legtrack {

std::filesystem::path DefaultSamplesPath(const std::filesystem::path& prior_path) {
  return prior_path.parent_path() / (prior_path.stem().string() + ".samples.csv");
}

void WritePrior(const std::filesystem::path& prior_path, const TrainingSet& set, double sigma, SigmaRule rule,
                const TrainingSetOptions& build) {
  LEGTRACK_CHECK(sigma > 0.0 && set.num_samples() > 0);
  const std::filesystem::path samples_path = DefaultSamplesPath(prior_path);
  WriteTrainingSetCsv(samples_path, set);

  YAML::Emitter out;
  out << YAML::BeginMap;
  out << YAML::Key << "samples" << YAML::Value << samples_path.filename().string();
  out << YAML::Key << "joint_names" << YAML::Value << YAML::Flow << set.joint_names;
  out << YAML::Key << "sigma" << YAML::Value << YamlNumber(sigma);
  out << YAML::Key << "sigma_rule" << YAML::Value << SigmaRuleToString(rule);
  out << YAML::Key << "sample_rate" << YAML::Value << YamlNumber(set.sample_rate);
  out << YAML::Key << "num_samples" << YAML::Value << set.num_samples();
  out << YAML::Key << "recordings" << YAML::Value << YAML::BeginSeq;
  for (const auto& r : set.recordings) {
    out << YAML::BeginMap;
    out << YAML::Key << "path" << YAML::Value << r.path;
    out << YAML::Key << "sha256" << YAML::Value << r.sha256;
    out << YAML::Key << "format" << YAML::Value << r.format;
    out << YAML::Key << "source_model" << YAML::Value << r.source_model;
    out << YAML::Key << "source_rate" << YAML::Value << YamlNumber(r.source_rate);
    out << YAML::Key << "num_source_rows" << YAML::Value << r.num_source_rows;
    out << YAML::Key << "num_samples" << YAML::Value << r.num_samples;
    out << YAML::EndMap;
  }
  out << YAML::EndSeq;
  out << YAML::Key << "build" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "sample_rate" << YAML::Value << YamlNumber(build.sample_rate);
  out << YAML::Key << "csv_rate" << YAML::Value << YamlNumber(build.csv_rate);
  out << YAML::Key << "joints" << YAML::Value << YAML::Flow << build.joints;
  out << YAML::Key << "source_model" << YAML::Value << build.source_model;
  out << YAML::Key << "locked_range" << YAML::Value << YamlNumber(build.locked_range);
  out << YAML::EndMap;
  out << YAML::Key << "program" << YAML::Value << VersionString();
  out << YAML::EndMap;
  WriteYamlAtomically(prior_path, out);
}

LoadedPrior LoadPrior(const std::filesystem::path& prior_path) {
  const YamlFile yaml = YamlFile::Load(prior_path);
  RejectOtherLegtrackKind(yaml, "a pose prior file", "Give the PRIOR.yaml that legtrack-prior build writes");
  const YamlMap root = yaml.RootMap();
  LoadedPrior loaded;
  loaded.path = prior_path;
  PriorFile& f = loaded.file;
  f.samples = root.Get<std::string>("samples");
  f.joint_names = root.Get<std::vector<std::string>>("joint_names");
  for (const auto& name : f.joint_names) {
    if (JointIndexFromName(name) < 0) root.Fail("joint_names", "'" + name + "' is not a joint name");
  }
  if (f.joint_names.empty()) root.Fail("joint_names", "is empty");
  f.sigma = root.Get<double>("sigma");
  if (!(f.sigma > 0.0)) root.Fail("sigma", "must be > 0 radians");
  if (!(f.sigma <= kMaxPlausibleJointAngle)) {
    root.Fail("sigma", FormatDouble(f.sigma) + " is " + FormatDegrees(f.sigma) + " read as radians, wider than half a turn",
              "The prior was built from angles in degrees, or edited: rebuild it from angles in radians");
  }
  const std::string rule = root.Get<std::string>("sigma_rule");
  f.sigma_rule = StringToSigmaRule(rule, root.Where("sigma_rule"));
  f.sample_rate = root.Get<double>("sample_rate");
  if (!(f.sample_rate > 0.0)) root.Fail("sample_rate", "must be > 0 Hz");
  f.num_samples = root.Get<int>("num_samples");
  for (const YamlMap& r : root.MapList("recordings")) {
    RecordingInfo info;
    info.path = r.Get<std::string>("path");
    info.sha256 = r.Get<std::string>("sha256");
    info.format = r.GetOr<std::string>("format", "");
    info.source_model = r.GetOr<std::string>("source_model", "");
    info.source_rate = r.GetOr<double>("source_rate", 0.0);
    info.num_source_rows = r.GetOr<int>("num_source_rows", 0);
    info.num_samples = r.GetOr<int>("num_samples", 0);
    r.Finish();
    f.recordings.push_back(info);
  }
  if (root.Has("build")) {
    const YamlMap b = root.Map("build");
    f.build.sample_rate = b.GetOr<double>("sample_rate", f.sample_rate);
    f.build.csv_rate = b.GetOr<double>("csv_rate", 0.0);
    f.build.joints = b.GetOr<std::vector<std::string>>("joints", {});
    f.build.source_model = b.GetOr<std::string>("source_model", "auto");
    f.build.locked_range = b.GetOr<double>("locked_range", f.build.locked_range);
    b.Finish();
  }
  f.program = root.GetOr<std::string>("program", "");
  root.Finish();

  const std::filesystem::path samples_path = prior_path.parent_path() / f.samples;
  loaded.training_set = ReadTrainingSetCsv(samples_path, f.joint_names);
  if (loaded.training_set.num_samples() != f.num_samples) {
    root.Fail("num_samples",
              "says " + std::to_string(f.num_samples) + " but " + samples_path.string() + " has " +
                  CountOf(loaded.training_set.num_samples(), "row"),
              "The samples file does not belong to this prior; rebuild it");
  }
  for (const int t : loaded.training_set.trial) {
    if (t < 0 || (!f.recordings.empty() && t >= static_cast<int>(f.recordings.size()))) {
      root.Fail("recordings", "the samples name trial " + std::to_string(t) + " but " +
                                  CountOf(f.recordings.size(), "recording") +
                                  (f.recordings.size() == 1 ? " is" : " are") + " listed");
    }
  }
  loaded.training_set.sample_rate = f.sample_rate;
  loaded.training_set.recordings = f.recordings;
  return loaded;
}

ParzenPrior MakeParzenPrior(const LoadedPrior& prior, const ParzenPriorOptions& options) {
  return ParzenPrior(prior.training_set.joint_names, prior.training_set.samples, prior.file.sigma, options);
}

}  // namespace legtrack
