#include "prior/training_set.h"

#include "core/option_fields.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <set>

#include "core/atomic_file.h"
#include "core/csv.h"
#include "core/error.h"
#include "core/hash.h"
#include "core/joint_plausibility.h"
#include "core/joints.h"
#include "core/log.h"
#include "core/opensim_storage.h"
#include "core/text.h"

namespace legtrack {
namespace {

constexpr double kDegree = std::numbers::pi / 180.0;

const SourceModel* FindSourceModel(const std::string& name) {
  for (const auto& model : SourceModelTable()) {
    if (model.name == name) return &model;
  }
  return nullptr;
}

std::string KnownModelNames() {
  return "auto, " + Join(SourceModelTable(), ", ", [](const SourceModel& model) { return model.name; });
}

void CheckIncreasingTime(const std::vector<double>& time, const std::vector<int>& lines,
                         const std::string& file) {
  for (size_t i = 1; i < time.size(); ++i) {
    if (!(time[i] > time[i - 1])) {
      ThrowInputError(file + " line " + std::to_string(lines[i]),
                      "time " + FormatDouble(time[i]) + " does not increase (previous " +
                          FormatDouble(time[i - 1]) + ")",
                      "Remove repeated or unordered frames");
    }
  }
}

double EstimateRate(const std::vector<double>& time) {
  if (time.size() < 2) return 0.0;
  return static_cast<double>(time.size() - 1) / (time.back() - time.front());
}

void MarkLocked(AngleRecording* recording, double locked_range) {
  for (int j = 0; j < kNumJoints; ++j) {
    if (!recording->present[j] || recording->angles.empty()) continue;
    double lo = recording->angles[0][j], hi = lo;
    for (const auto& a : recording->angles) {
      lo = std::min(lo, a[j]);
      hi = std::max(hi, a[j]);
    }
    recording->locked[j] = (hi - lo) < locked_range;
  }
}

// legtrack's own comment line among a CSV's comments (it starts with kLegtrackTrainingSetMarker), or null.
const std::string* LegtrackComment(const std::vector<std::string>& comments) {
  for (const std::string& comment : comments) {
    if (comment.starts_with(kLegtrackTrainingSetMarker)) return &comment;
  }
  return nullptr;
}

// The rate legtrack's comment line states ("<marker>: ..., 60 Hz; ..."), 0 when it states none.
double StatedRate(const std::string& comment) {
  const size_t hz = comment.find(" Hz");
  if (hz == std::string::npos) return 0.0;
  size_t start = hz;
  while (start > 0 && comment[start - 1] != ' ') --start;
  double rate = 0.0;
  return ParseDouble(comment.substr(start, hz - start), &rate) && rate > 0.0 && std::isfinite(rate) ? rate : 0.0;
}

AngleRecording ReadCsvRecording(std::string_view text, const std::filesystem::path& path,
                                const TrainingSetOptions& options) {
  const CsvTable table = ParseNumericCsv(text, path);
  AngleRecording recording;
  recording.info.format = "csv";
  const std::string* ours = LegtrackComment(table.comments);
  recording.info.source_model = ours != nullptr ? "legtrack" : "unknown";
  recording.info.num_source_rows = static_cast<int>(table.NumRows());
  recording.angles.assign(table.NumRows(), {});
  bool any_joint = false;
  for (int j = 0; j < kNumJoints; ++j) {
    const int column = table.ColumnIndex(std::string(kJointNames[j]));
    if (column < 0) continue;
    any_joint = true;
    recording.present[j] = true;
    for (size_t i = 0; i < table.NumRows(); ++i) recording.angles[i][j] = table.rows[i][column];
  }
  if (!any_joint) {
    ThrowInputError(path.string(), "no joint-angle column (columns present: " + Join(table.header) + ")",
                    "A training-set CSV has a header of joint names from DESIGN.md, e.g. hip_flexion_r");
  }
  for (size_t i = 0; i < table.NumRows(); ++i) {
    for (size_t c = 0; c < table.header.size(); ++c) {
      if (!std::isfinite(table.rows[i][c])) {
        ThrowInputError(path.string() + " line " + std::to_string(table.line_numbers[i]) + ", column " +
                            std::to_string(c + 1) + " ('" + table.header[c] + "')",
                        "value is not finite", "Remove or fix the frame");
      }
    }
  }
  for (int j = 0; j < kNumJoints; ++j) {
    const int column = table.ColumnIndex(std::string(kJointNames[j]));
    for (size_t i = 0; column >= 0 && i < table.NumRows(); ++i) {
      CheckPlausibleJointAngle(path.string() + " line " + std::to_string(table.line_numbers[i]) + ", column '" +
                                   std::string(kJointNames[j]) + "'",
                               kJointNames[j], table.rows[i][column],
                               "give the OpenSim .mot with inDegrees=yes instead (a training-set CSV is radians)");
    }
  }
  const int time_column = table.ColumnIndex("time");
  if (time_column >= 0) {
    for (const auto& row : table.rows) recording.time.push_back(row[time_column]);
    CheckIncreasingTime(recording.time, table.line_numbers, path.string());
    recording.info.source_rate = EstimateRate(recording.time);
  } else {
    // legtrack's own CSVs state their rate in the marker comment ("..., 60 Hz; ..."): a training.csv
    // written at --rate 100 and read at 60 Hz would otherwise give a sigma 0.6 times too small.
    const double stated_rate = ours != nullptr ? StatedRate(*ours) : 0.0;
    if (options.csv_rate > 0.0) {
      recording.info.source_rate = options.csv_rate;
      if (stated_rate > 0.0 && std::abs(stated_rate - options.csv_rate) > 1e-9 * stated_rate) {
        LogWarning(path.string() + ": its header says " + FormatDouble(stated_rate) + " Hz, read at csv_rate " +
                   FormatDouble(options.csv_rate) + " Hz as asked (leave csv_rate out to use the header's rate)");
      }
    } else {
      recording.info.source_rate = stated_rate > 0.0 ? stated_rate : options.sample_rate;
    }
  }
  const int trial_column = table.ColumnIndex("trial");
  if (trial_column >= 0) {
    for (size_t i = 0; i < table.NumRows(); ++i) {
      const double v = table.rows[i][trial_column];
      if (v != std::floor(v) || v < 0) {
        ThrowInputError(path.string() + " line " + std::to_string(table.line_numbers[i]) + ", column 'trial'",
                        "trial must be a non-negative integer, found " + FormatDouble(v));
      }
      recording.trial_column.push_back(static_cast<int>(v));
    }
  }
  return recording;
}

AngleRecording ReadOpenSimRecording(std::string_view text, const std::filesystem::path& path,
                                    const TrainingSetOptions& options) {
  const OpenSimStorage storage = ParseOpenSimStorage(text, path);
  AngleRecording recording;
  recording.info.format = "opensim";
  recording.info.num_source_rows = static_cast<int>(storage.NumRows());
  const int time_column = storage.ColumnIndex("time");
  if (time_column < 0) {
    ThrowInputError(path.string(), "no 'time' column", "OpenSim motion files start with a time column");
  }
  const double scale = storage.in_degrees ? kDegree : 1.0;
  recording.angles.assign(storage.NumRows(), {});
  for (const auto& row : storage.rows) recording.time.push_back(row[time_column]);
  CheckIncreasingTime(recording.time, storage.line_numbers, path.string());
  recording.info.source_rate = EstimateRate(recording.time);
  for (int j = 0; j < kNumJoints; ++j) {
    const int column = storage.ColumnIndex(std::string(kJointNames[j]));
    if (column < 0) continue;
    recording.present[j] = true;
    for (size_t i = 0; i < storage.NumRows(); ++i) {
      recording.angles[i][j] = storage.rows[i][column] * scale;
      CheckPlausibleJointAngle(
          path.string() + " line " + std::to_string(storage.line_numbers[i]) + ", column '" +
              std::string(kJointNames[j]) + "'",
          kJointNames[j], recording.angles[i][j],
          storage.in_degrees ? ""
                             : std::string(storage.has_in_degrees_key ? "its header says inDegrees=no"
                                                                      : "its header has no inDegrees line (radians)") +
                                   ": write inDegrees=yes there if the values are degrees");
    }
  }
  // Knee sign through the model table.
  bool guessed = false;
  const SourceModel* model = &ResolveSourceModel(storage, options.source_model, &guessed);
  if (guessed) recording.info.source_model = "auto:";
  recording.info.source_model += model->name;
  if (model->knee_flexion_negative) {
    for (auto& a : recording.angles) {
      a[kKneeAngleR] = -a[kKneeAngleR];
      a[kKneeAngleL] = -a[kKneeAngleL];
    }
  }
  return recording;
}

}  // namespace

std::optional<KneeSignGuess> GuessKneeSign(const OpenSimStorage& storage) {
  const double scale = storage.in_degrees ? kDegree : 1.0;
  std::vector<double> knee;
  for (const int j : {kKneeAngleR, kKneeAngleL}) {
    const int column = storage.ColumnIndex(std::string(kJointNames[j]));
    if (column < 0) continue;
    for (const auto& row : storage.rows) {
      if (std::isfinite(row[column])) knee.push_back(row[column] * scale);
    }
  }
  if (knee.empty()) return std::nullopt;
  std::nth_element(knee.begin(), knee.begin() + static_cast<std::ptrdiff_t>(knee.size() / 2), knee.end());
  KneeSignGuess guess;
  guess.median_knee = knee[knee.size() / 2];
  guess.negative = guess.median_knee < -5.0 * kDegree;
  return guess;
}

const SourceModel& ResolveSourceModel(const OpenSimStorage& storage, const std::string& source_model, bool* guessed) {
  std::string model_name = source_model;
  const bool ours = storage.WrittenByLegtrack();
  if (guessed != nullptr) *guessed = model_name == "auto" && !ours;
  if (model_name == "auto" && ours) {
    model_name = "legtrack";  // the header says so: our names and signs, nothing to guess
  } else if (model_name == "auto") {
    const std::optional<KneeSignGuess> guess = GuessKneeSign(storage);
    const bool negative = guess && guess->negative;
    model_name = negative ? "gait2354" : "rajagopal";
    LogInfo(storage.source.string() + ": knee flexion taken as " + (negative ? "negative" : "positive") +
            " (median knee angle); name the model with --source-model to override");
  }
  const SourceModel* model = FindSourceModel(model_name);
  if (model == nullptr) {
    ThrowInputError("source model '" + model_name + "'", "unknown", "Known: " + KnownModelNames());
  }
  if (ours && model->knee_flexion_negative) {
    LogWarning(storage.source.string() + ": the header says legtrack wrote it (knee flexion positive), yet " +
               model->name + " was named: the knee angles are negated. Leave the source model at auto for "
               "legtrack's files");
  }
  return *model;
}

const std::vector<SourceModel>& SourceModelTable() {
  static const std::vector<SourceModel> table = {
      {"gait2354", true, "OpenSim gait2354: knee_angle in [-120, 10] deg, negative in flexion"},
      {"gait2392", true, "OpenSim gait2392: same knee joint as gait2354"},
      {"hamner", true, "Hamner 2010 running model (gait2392 family): knee negative in flexion"},
      {"rajagopal", false, "Rajagopal 2016 walker_knee: knee_angle positive in flexion"},
      {"lai_uhlrich", false, "Lai-Uhlrich / Lai-Arnold (Rajagopal family): knee positive in flexion"},
      {"addbiomechanics", false, "AddBiomechanics outputs (Rajagopal family models): knee positive"},
      {"legtrack", false, "this project's own .mot exports: DESIGN.md signs"},
  };
  return table;
}

void VisitFields(TrainingSetOptions& o, OptionVisitor& v) {
  v.Field({"sample_rate", "Sample rate every input is resampled to, Hz", "--rate"}, &o.sample_rate);
  v.Field({"csv_rate",
           "Rate of CSV inputs without a time column, Hz (0: the rate in legtrack's own header line, e.g. "
           "training.csv's, else already at the sample rate)"},
          &o.csv_rate);
  v.Field({"joints", "Joints of the prior (default: all common, free ones)"}, &o.joints);
  v.Field({"source_model",
           "Model of .mot/.sto inputs for the knee sign: auto (legtrack's own files by their header, others by "
           "the median knee angle), gait2354, gait2392, hamner, rajagopal, lai_uhlrich, addbiomechanics, legtrack"},
          &o.source_model);
  v.Field({"locked_range", "A column whose range is below this is reported as locked, radians", kNoFlag},
          &o.locked_range);
}

void TrainingSetOptions::Validate() const {
  if (!(sample_rate > 0.0) || !(sample_rate <= 10000.0)) {
    ThrowInputError("sample_rate", "must be a rate in (0, 10000] Hz, got " + FormatDouble(sample_rate),
                    "The default is 60 Hz");
  }
  if (!(csv_rate >= 0.0) || !std::isfinite(csv_rate)) {
    ThrowInputError("csv_rate", "must be >= 0 Hz (0 = already at sample_rate), got " + FormatDouble(csv_rate));
  }
  if (!(locked_range >= 0.0)) ThrowInputError("locked_range", "must be >= 0 radians");
  std::set<std::string> seen;
  for (const auto& joint : joints) {
    if (JointIndexFromName(joint) < 0) {
      ThrowInputError("joints", "'" + joint + "' is not a joint name",
                      "Use names from DESIGN.md, e.g. hip_flexion_r, knee_angle_l");
    }
    if (!seen.insert(joint).second) ThrowInputError("joints", "'" + joint + "' is listed twice");
  }
  if (source_model != "auto" && FindSourceModel(source_model) == nullptr) {
    ThrowInputError("source_model", "'" + source_model + "' is unknown", "Known: " + KnownModelNames());
  }
}

AngleRecording ReadAngleRecording(const std::filesystem::path& path, const TrainingSetOptions& options) {
  const std::string extension = Lower(path.extension().string());
  const bool csv = extension == ".csv";
  if (!csv && extension != ".mot" && extension != ".sto") {
    ThrowInputError(path.string(), "unknown angle file type '" + extension + "'",
                    "Give a training-set .csv or an OpenSim .mot/.sto file");
  }
  // The file read once: the recorded SHA-256 is of the bytes parsed.
  return ParseAngleRecording(ReadFileToString(path), path, options);
}

AngleRecording ParseAngleRecording(std::string_view text, const std::filesystem::path& path,
                                   const TrainingSetOptions& options) {
  const bool csv = Lower(path.extension().string()) == ".csv";
  AngleRecording recording = csv ? ReadCsvRecording(text, path, options) : ReadOpenSimRecording(text, path, options);
  recording.info.path = path.string();
  recording.info.sha256 = Sha256OfBytes(text);
  MarkLocked(&recording, options.locked_range);
  return recording;
}

std::vector<std::array<double, 12>> ResampleLinear(const std::vector<double>& times,
                                                   const std::vector<std::array<double, 12>>& values,
                                                   double rate) {
  LEGTRACK_CHECK(times.size() == values.size() && !times.empty() && rate > 0.0);
  std::vector<std::array<double, 12>> out;
  const double t0 = times.front();
  const double span = times.back() - t0;
  // Tolerate rounding in the last sample time (e.g. 2.37 s written as 2.3699999).
  const int count = static_cast<int>(std::floor(span * rate + 1e-6)) + 1;
  out.reserve(count);
  size_t segment = 0;
  for (int k = 0; k < count; ++k) {
    const double t = std::min(t0 + k / rate, times.back());
    while (segment + 2 < times.size() && times[segment + 1] < t) ++segment;
    if (times.size() == 1) {
      out.push_back(values[0]);
      continue;
    }
    const double ta = times[segment], tb = times[segment + 1];
    const double u = std::clamp((t - ta) / (tb - ta), 0.0, 1.0);
    std::array<double, 12> v;
    for (int j = 0; j < 12; ++j) v[j] = (1.0 - u) * values[segment][j] + u * values[segment + 1][j];
    out.push_back(v);
  }
  return out;
}

int CountDistinctSamples(const Eigen::MatrixXd& samples) {
  std::vector<std::vector<double>> rows(samples.cols());
  for (int i = 0; i < samples.cols(); ++i) {
    rows[i].assign(samples.col(i).data(), samples.col(i).data() + samples.rows());
  }
  std::sort(rows.begin(), rows.end());
  return static_cast<int>(std::unique(rows.begin(), rows.end()) - rows.begin());
}

void CheckTrainingSamples(const Eigen::MatrixXd& samples, const std::string& where) {
  if (!samples.allFinite()) {
    ThrowInputError(where, "the training samples contain NaN or infinite values", "Remove those frames");
  }
  const int distinct = samples.cols() == 0 ? 0 : CountDistinctSamples(samples);
  if (distinct < 2) {
    ThrowInputError(where,
                    "the training set has " + CountOf(distinct, "distinct sample") + " (" +
                        CountOf(samples.cols(), "row") + "); at least 2 are needed",
                    "The kernel width is the largest distance to the nearest other sample: give more "
                    "frames or recordings");
  }
}

TrainingSet BuildTrainingSet(const std::vector<std::filesystem::path>& inputs, const TrainingSetOptions& options) {
  options.Validate();
  if (inputs.empty()) ThrowInputError("training set", "no input files", "Give at least one angle file");
  std::vector<AngleRecording> recordings;
  for (const auto& path : inputs) recordings.push_back(ReadAngleRecording(path, options));

  // The prior's joints.
  std::vector<int> joints;
  if (!options.joints.empty()) {
    for (int j = 0; j < kNumJoints; ++j) {
      if (std::find(options.joints.begin(), options.joints.end(), std::string(kJointNames[j])) !=
          options.joints.end()) {
        joints.push_back(j);
      }
    }
    for (const auto& recording : recordings) {
      for (const int j : joints) {
        if (!recording.present[j]) {
          std::vector<std::string> have;
          for (int k = 0; k < kNumJoints; ++k) {
            if (recording.present[k]) have.emplace_back(kJointNames[k]);
          }
          ThrowInputError(recording.info.path,
                          "has no coordinate '" + std::string(kJointNames[j]) + "' (joint coordinates present: " +
                              Join(have) + ")",
                          "Leave the joint out of the prior's joints or use a file that has it");
        }
        if (recording.locked[j]) {
          LogWarning(recording.info.path + ": '" + std::string(kJointNames[j]) +
                     "' is constant (locked in the model?); it still enters the prior");
        }
      }
    }
  } else {
    for (int j = 0; j < kNumJoints; ++j) {
      bool keep = true;
      for (const auto& recording : recordings) {
        if (!recording.present[j] || recording.locked[j]) {
          if (recording.present[j]) {
            LogInfo(recording.info.path + ": '" + std::string(kJointNames[j]) +
                    "' is locked (constant); left out of the prior");
          }
          keep = false;
        }
      }
      if (keep) joints.push_back(j);
    }
    if (joints.empty()) {
      ThrowInputError(inputs.front().string(), "no joint coordinate is present (and free) in every input",
                      "Name the joints, or build separate priors from files with the same coordinates");
    }
  }

  TrainingSet set;
  set.sample_rate = options.sample_rate;
  for (const int j : joints) set.joint_names.emplace_back(kJointNames[j]);
  std::vector<std::array<double, 12>> all;
  for (auto& recording : recordings) {
    // Group rows into trials: a CSV `trial` column splits a file.
    std::map<int, std::vector<size_t>> groups;
    for (size_t i = 0; i < recording.angles.size(); ++i) {
      groups[recording.trial_column.empty() ? 0 : recording.trial_column[i]].push_back(i);
    }
    int first_trial = -1;
    for (const auto& [trial_value, rows] : groups) {
      std::vector<std::array<double, 12>> values;
      std::vector<double> time;
      for (const size_t i : rows) {
        values.push_back(recording.angles[i]);
        if (!recording.time.empty()) time.push_back(recording.time[i]);
      }
      if (time.empty()) {
        const double rate = recording.info.source_rate;
        for (size_t i = 0; i < values.size(); ++i) time.push_back(static_cast<double>(i) / rate);
      }
      const bool same_rate = std::abs(EstimateRate(time) - options.sample_rate) <= 1e-9 * options.sample_rate ||
                             values.size() < 2;
      // The size of the result, before it is allocated (a --rate of 1e9 ended in bad_alloc).
      const double count = same_rate ? values.size() : std::floor((time.back() - time.front()) * options.sample_rate) + 1;
      if (static_cast<double>(all.size()) + count > kMaxTrainingSamples) {
        ThrowInputError(recording.info.path,
                        "resampled to " + FormatDouble(options.sample_rate) + " Hz the training set would hold " +
                            std::to_string(std::llround(static_cast<double>(all.size()) + count)) + " samples (" +
                            std::to_string(std::llround((all.size() + count) * 12 * 8 / 1e6)) +
                            " MB); at most " + std::to_string(kMaxTrainingSamples) + " are used",
                        "Resample to a lower rate (--rate, 60 Hz by default), or give fewer recordings");
      }
      const auto resampled = same_rate ? values : ResampleLinear(time, values, options.sample_rate);
      RecordingInfo info = recording.info;
      info.num_samples = static_cast<int>(resampled.size());
      if (groups.size() > 1) info.path += "#trial=" + std::to_string(trial_value);
      set.recordings.push_back(info);
      const int trial_index = static_cast<int>(set.recordings.size()) - 1;
      if (first_trial < 0) first_trial = trial_index;
      for (const auto& v : resampled) {
        all.push_back(v);
        set.trial.push_back(trial_index);
      }
    }
  }
  set.samples.resize(static_cast<int>(joints.size()), static_cast<int>(all.size()));
  for (size_t i = 0; i < all.size(); ++i) {
    for (size_t k = 0; k < joints.size(); ++k) set.samples(static_cast<int>(k), static_cast<int>(i)) = all[i][joints[k]];
  }
  std::string where = inputs.front().string();
  if (inputs.size() > 1) where += " and " + CountOf(inputs.size() - 1, "other file");
  CheckTrainingSamples(set.samples, where);
  return set;
}

void WriteTrainingSetCsv(const std::filesystem::path& path, const TrainingSet& set) {
  std::vector<std::string> header = set.joint_names;
  header.push_back("trial");
  std::vector<std::vector<double>> rows(set.num_samples());
  for (int i = 0; i < set.num_samples(); ++i) {
    rows[i].assign(set.samples.col(i).data(), set.samples.col(i).data() + set.dimension());
    rows[i].push_back(set.trial.empty() ? 0.0 : set.trial[i]);
  }
  WriteNumericCsv(path, header, rows,
                  {std::string(kLegtrackTrainingSetMarker) +
                   ": joint angles in radians, legtrack's names and signs (knee flexion positive), " +
                   FormatDouble(set.sample_rate) + " Hz; trial = index of the recording in the prior file"});
}

TrainingSet ReadTrainingSetCsv(const std::filesystem::path& path, const std::vector<std::string>& joint_names) {
  const CsvTable table = ReadNumericCsv(path);
  TrainingSet set;
  set.joint_names = joint_names;
  std::vector<int> columns;
  for (const auto& name : joint_names) columns.push_back(table.RequireColumn(name));
  const int trial_column = table.ColumnIndex("trial");
  set.samples.resize(static_cast<int>(joint_names.size()), static_cast<int>(table.NumRows()));
  for (size_t i = 0; i < table.NumRows(); ++i) {
    for (size_t k = 0; k < columns.size(); ++k) {
      const double v = table.rows[i][columns[k]];
      if (!std::isfinite(v)) {
        ThrowInputError(path.string() + " line " + std::to_string(table.line_numbers[i]) + ", column '" +
                            joint_names[k] + "'",
                        "value is not finite", "Rebuild the prior");
      }
      CheckPlausibleJointAngle(path.string() + " line " + std::to_string(table.line_numbers[i]) + ", column '" +
                                   joint_names[k] + "'",
                               joint_names[k], v, "rebuild the prior from angles in radians");
      set.samples(static_cast<int>(k), static_cast<int>(i)) = v;
    }
    set.trial.push_back(trial_column >= 0 ? static_cast<int>(table.rows[i][trial_column]) : 0);
  }
  CheckTrainingSamples(set.samples, path.string());
  return set;
}

}  // namespace legtrack
