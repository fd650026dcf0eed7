// Training sets for the pose prior: joint-angle samples (radians, kJointNames order, possibly a
// named subset of the 12 joints) gathered from angle files and resampled to one rate.
//
// Why one rate: the paper's kernel width is the largest nearest-neighbour distance, and in a time
// series the nearest neighbour is usually the next frame, so sigma ~ peak joint speed x frame
// interval. Mixing 100 Hz and 60 Hz recordings would make sigma a property of the slowest camera.
//
// Inputs:
//   - training-set CSV: a header with joint names (radians, our names and signs), optional `time`
//     (seconds) and `trial` columns; without `time` the rows are taken to be at `csv_rate`, else at
//     the rate legtrack's own comment line states, else at `sample_rate`. Comment lines ('#') may
//     precede the header; legtrack's own start with kLegtrackTrainingSetMarker.
//   - OpenSim .mot/.sto: degrees or radians as `inDegrees` says; names (also version-3 labels such
//     as /jointset/hip_r/hip_flexion_r/value) and signs mapped through SourceModelTable().
#pragma once

#include <Eigen/Core>
#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace legtrack {

// How a foreign model's coordinates map to ours. Names are OpenSim's in every known model; only the
// knee sign differs (gait2354, gait2392 and Hamner store knee flexion as negative).
struct SourceModel {
  std::string name;              // "gait2354", "rajagopal", ...
  bool knee_flexion_negative;    // knee_angle_{r,l} is negated on reading
  std::string note;              // where the convention comes from
};
// The table of known models.
const std::vector<SourceModel>& SourceModelTable();

struct OpenSimStorage;
// What the knee columns of a file of unknown model say about its knee sign: the median of the finite
// knee_angle_{r,l} samples (radians) and whether it is below -5 degrees (knee flexion negative, as
// gait2354 stores it). Empty when the file has no knee column.
struct KneeSignGuess {
  double median_knee = 0.0;
  bool negative = false;
};
std::optional<KneeSignGuess> GuessKneeSign(const OpenSimStorage& storage);

// The entry of SourceModelTable() named `source_model`, or for "auto": "legtrack" when the header
// says legtrack wrote the file (OpenSimStorage::WrittenByLegtrack), else the one the storage's knee
// columns suggest: knee flexion negative (gait2354) when the median of knee_angle_{r,l} is below
// -5 degrees, else positive (rajagopal); logged, naming the file. `*guessed` (optional) tells whether
// the knee columns decided. A named model whose knee sign contradicts legtrack's header is used and
// warned about. InputError for an unknown name, listing the known ones.
const SourceModel& ResolveSourceModel(const OpenSimStorage& storage, const std::string& source_model,
                                      bool* guessed = nullptr);

// One input file as it went into a training set (provenance for the prior file).
struct RecordingInfo {
  std::string path;           // as given (relative paths stay relative)
  std::string sha256;         // content hash of the file's bytes
  std::string format;         // "csv" or "opensim" (legtrack-convert: the marker file's "trc", "c3d")
  // Whose names and signs the angles came in. .mot/.sto: the entry of SourceModelTable() used,
  // "auto:<name>" when guessed from the knee angles (ResolveSourceModel). CSV (always read as
  // legtrack's names and signs): "legtrack" when its comment says legtrack wrote it
  // (kLegtrackTrainingSetMarker), else "unknown". Prior files written before this distinction say
  // "csv" for either.
  std::string source_model;
  double source_rate = 0.0;   // Hz of the file (its time column, else csv_rate, else the rate its
                              // legtrack comment line states, else sample_rate)
  int num_source_rows = 0;
  int num_samples = 0;        // rows after resampling
};

struct TrainingSet {
  std::vector<std::string> joint_names;  // the prior's joints, a subset of kJointNames in that order
  Eigen::MatrixXd samples;               // dimension x N, column i is sample i (radians)
  std::vector<int> trial;                // N entries: index into `recordings` (leave-one-trial-out)
  double sample_rate = 60.0;             // Hz, the rate every recording was resampled to
  std::vector<RecordingInfo> recordings;

  int dimension() const { return static_cast<int>(samples.rows()); }
  int num_samples() const { return static_cast<int>(samples.cols()); }
  int num_trials() const { return static_cast<int>(recordings.size()); }
};

struct TrainingSetOptions {
  // Rate every input is resampled to, Hz, in (0, 10000]. DESIGN default 60 Hz, the paper's camera rate.
  // Change only together with the tracker's frame rate: sigma scales with the frame interval.
  double sample_rate = 60.0;
  // Rate of CSV inputs that have no `time` column, Hz; 0 = the rate legtrack's comment line states
  // (training.csv, a prior's samples CSV), else already at `sample_rate` (no resampling).
  double csv_rate = 0.0;
  // The joints of the prior (names from kJointNames). Empty = every joint that all inputs have and
  // that is not locked (constant) in any of them.
  std::vector<std::string> joints;
  // Entry of SourceModelTable() for .mot/.sto inputs, or "auto": "legtrack" for the files legtrack
  // wrote (their header says so), otherwise knee flexion is taken as negative when the median knee
  // angle of the file is below -5 degrees (walking, running and jumping all
  // spend most time in flexion). Name the model when a recording could be mostly hyperextended.
  std::string source_model = "auto";
  // A column whose range (max - min) is below this is reported as locked, radians (>= 0).
  double locked_range = 1e-6;
  // Throws InputError naming the field when a value is out of range.
  void Validate() const;
};

// TrainingSetOptions as declared fields (core/option_fields.h).
class OptionVisitor;
void VisitFields(TrainingSetOptions& options, OptionVisitor& visit);

// A recording's angles before resampling: time in seconds (empty for CSV without time), all 12
// joints in our names and signs (radians); `present[j]` says whether joint j was in the file.
struct AngleRecording {
  RecordingInfo info;
  std::vector<double> time;
  std::vector<std::array<double, 12>> angles;
  std::array<bool, 12> present{};
  std::array<bool, 12> locked{};
  std::vector<int> trial_column;  // CSV `trial` values per row, empty if absent
};

// Reads one angle file (format from its extension: .csv, or .mot/.sto). InputError for a missing
// file, bad numbers (line, column), NaN/inf, a joint angle beyond 180 degrees (a file in degrees read
// as radians, or a value such as 1e300: CheckPlausibleJointAngle), unknown source model,
// non-increasing time.
AngleRecording ReadAngleRecording(const std::filesystem::path& path, const TrainingSetOptions& options);
// The same for the file's text already read (e.g. a reader that also looks at other columns of the
// .mot parses the bytes once); the format from `path`'s extension (.csv, else OpenSim), messages name
// `path`.
AngleRecording ParseAngleRecording(std::string_view text, const std::filesystem::path& path,
                                   const TrainingSetOptions& options);

// Linear interpolation of a sampled signal (times strictly increasing) onto t0 + k / rate for every
// k with t0 + k / rate <= t_last (t0 = times.front()). Returns the values at the new times.
std::vector<std::array<double, 12>> ResampleLinear(const std::vector<double>& times,
                                                   const std::vector<std::array<double, 12>>& values,
                                                   double rate);

// The most samples a training set holds (every joint of 5 million samples is 480 MB).
inline constexpr int kMaxTrainingSamples = 5000000;

// Reads, maps, resamples and stacks the inputs (each file is one trial; a CSV with a `trial` column
// gives one trial per distinct value). InputError when an input lacks a requested joint (naming the
// file, the joint and what it has), when no joint is common to all inputs, or when the result has
// fewer than 2 distinct samples.
TrainingSet BuildTrainingSet(const std::vector<std::filesystem::path>& inputs, const TrainingSetOptions& options);

// Number of distinct samples (exact equality of all coordinates).
int CountDistinctSamples(const Eigen::MatrixXd& samples);

// The first comment of the training-set CSVs legtrack writes (WriteTrainingSetCsv): a CSV whose
// comment before the header starts with it is recorded as source_model "legtrack".
inline constexpr std::string_view kLegtrackTrainingSetMarker = "legtrack training set";

// The samples CSV of a prior file and legtrack-convert's training.csv: the comment line
// "# legtrack training set: ..." (kLegtrackTrainingSetMarker, the units, signs and rate), the header
// joint_names + "trial", one row per sample, full precision.
void WriteTrainingSetCsv(const std::filesystem::path& path, const TrainingSet& set);
// Reads it back; `joint_names` are required columns, `trial` optional (all 0 when absent). Fills
// joint_names, samples and trial; recordings and sample_rate are the caller's.
TrainingSet ReadTrainingSetCsv(const std::filesystem::path& path, const std::vector<std::string>& joint_names);

// Throws InputError naming `where` if the samples have fewer than 2 distinct rows or a non-finite
// value (the kernel-width rule needs a nearest other sample).
void CheckTrainingSamples(const Eigen::MatrixXd& samples, const std::string& where);

}  // namespace legtrack
