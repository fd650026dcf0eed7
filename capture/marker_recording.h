// One in-memory type for marker-based motion-capture recordings, whatever file they came from
// (TRC: capture/trc.h, C3D: capture/c3d.h, either by extension: capture/recording_io.h).
//
// Conventions every reader guarantees:
// - Positions are in METRES in the project's world frame (DESIGN.md: z up). A file whose vertical axis is
//   Y (OpenSim's ground: x forward, y up, z right) is turned by +90 degrees about x on reading:
//   world = (x, -z, y), so x stays forward, y points left and z up. A Z-up file is taken as is.
//   WorldFromFileAxes() gives the rotation, and the TRC writer applies its inverse.
// - Gaps are NaN: a sample is valid exactly when all three coordinates are finite, and a reader that sees
//   any coordinate of a sample missing (empty cell, NaN, negative C3D residual) stores all three as NaN.
//   IsValid(frame, marker) is the test to use; there is no separate mask that could disagree.
// - Times are in seconds on the recording's own clock (as the TRC's Time column says; for C3D,
//   frame index / rate, so the first stored frame is at t = 0). frame_numbers() keeps the file's own frame
//   numbers (TRC Frame# column; C3D first frame from TRIAL:ACTUAL_START_FIELD or the header).
// - Markers are looked up by their exact name in the file. Aliases (R.ASIS vs RASI) are the marker-set
//   stage's job, not the recording's.
// - Points that are not markers (C3D model outputs such as Plug-in Gait angles, forces, moments and
//   powers) are kept apart in non_marker_points(), with the units the file names.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <unordered_map>
#include <vector>

#include <Eigen/Core>

namespace legtrack {

// The file's vertical axis. kAuto means "what the format and its header say" (see each reader's options).
enum class UpAxis { kAuto, kY, kZ };
// "auto", "y", "z".
std::string UpAxisToString(UpAxis axis);
// Accepts "auto", "y", "z" (any case, surrounding spaces ignored); anything else throws InputError
// naming `where`, the text and the accepted names.
UpAxis StringToUpAxis(const std::string& text, const std::string& where = "up_axis");

// Rotation world_from_file for a file whose vertical axis is `up_axis` (kY or kZ; kAuto is a programming
// error). Y up: world = (x, -z, y), a +90 degree rotation about x. Z up: identity.
Eigen::Matrix3d WorldFromFileAxes(UpAxis up_axis);

// Length units that marker files name. kMillimetre is "mm", kCentimetre "cm", kMetre "m".
enum class LengthUnit { kMillimetre, kCentimetre, kMetre };
// "mm", "cm", "m".
std::string LengthUnitToString(LengthUnit unit);
// Accepts mm/millimeter(s)/millimetre(s), cm/centimeter(s)/centimetre(s), m/meter(s)/metre(s), any case,
// surrounding spaces ignored. InputError for anything else, naming `where` (callers give the file and
// line or parameter), the text and the accepted units.
LengthUnit StringToLengthUnit(const std::string& text, const std::string& where = "units");
// Metres per unit: 0.001, 0.01, 1.
double MetresPerUnit(LengthUnit unit);

// What a C3D POINT entry is. kMarker: a trajectory of a physical or virtual marker (the default for any
// point not listed in a POINT type list). The others come from the POINT:ANGLES, FORCES, MOMENTS, POWERS,
// SCALARS, REACTIONS and MODELED name lists (and any pair in POINT:TYPE_GROUPS).
enum class PointKind { kMarker, kAngle, kForce, kMoment, kPower, kScalar, kReaction, kModeled };
// "marker", "angle", "force", "moment", "power", "scalar", "reaction", "modeled".
std::string PointKindToString(PointKind kind);
// The inverse of PointKindToString (any case); throws InputError naming `where` for anything else.
PointKind StringToPointKind(const std::string& text, const std::string& where = "");

// A C3D point that is not a marker, e.g. Plug-in Gait's RKneeAngles.
// Values are exactly as stored in the file: no unit conversion and no axis change (an angle triple is not a
// vector in the lab frame), except kModeled points, which are positions and get the markers' treatment
// (metres, world frame; units "m").
struct NonMarkerPoint {
  std::string name;
  PointKind kind = PointKind::kAngle;
  // Units as the file names them (POINT:ANGLE_UNITS "deg", FORCE_UNITS "N", MOMENT_UNITS "Nmm",
  // POWER_UNITS "W", ...); empty when the file does not say.
  std::string units;
  // One triple per frame (frame-aligned with the recording); NaN where the file marks the sample invalid.
  std::vector<Eigen::Vector3d> values;

  bool IsValid(int frame) const;
};

// An event stored in the file (C3D EVENT group: "Foot Strike" / "Foot Off" with context "Left"/"Right").
struct RecordingEvent {
  std::string label;
  std::string context;
  // Seconds on the recording's clock (MarkerRecording::times()); may lie outside the recorded frames.
  double time = 0.0;
};

// The file format a recording was read from.
enum class RecordingFormat { kUnknown, kTrc, kC3d };
// "unknown", "trc", "c3d".
std::string RecordingFormatToString(RecordingFormat format);
// InputError naming `where`, listing the valid names, for another name.
RecordingFormat StringToRecordingFormat(const std::string& name, const std::string& where = "recording format");

class MarkerRecording {
 public:
  MarkerRecording() = default;
  // A recording of `num_frames` frames at `frame_rate` Hz with every sample missing, times i / frame_rate
  // and frame numbers 1..num_frames. Marker names must be unique and non-empty (InputError otherwise,
  // naming `source` when given).
  MarkerRecording(std::vector<std::string> marker_names, double frame_rate, int num_frames,
                  const std::filesystem::path& source = {});

  int NumFrames() const { return static_cast<int>(times_.size()); }
  int NumMarkers() const { return static_cast<int>(marker_names_.size()); }
  const std::vector<std::string>& marker_names() const { return marker_names_; }

  // Samples per second (Hz) as the file states it.
  double frame_rate() const { return frame_rate_; }
  void set_frame_rate(double hz) { frame_rate_ = hz; }
  // Seconds, one per frame.
  const std::vector<double>& times() const { return times_; }
  double Time(int frame) const { return times_.at(frame); }
  void SetTime(int frame, double seconds) { times_.at(frame) = seconds; }
  // The file's frame numbers, one per frame.
  const std::vector<int>& frame_numbers() const { return frame_numbers_; }
  void SetFrameNumber(int frame, int number) { frame_numbers_.at(frame) = number; }

  // Index of the marker with exactly this name, or -1.
  int MarkerIndex(const std::string& name) const;
  bool HasMarker(const std::string& name) const { return MarkerIndex(name) >= 0; }
  // Index of the marker; throws InputError naming the source file, the name and the markers present.
  int RequireMarker(const std::string& name) const;

  // Position of a marker in metres, world frame; NaN coordinates where the sample is missing.
  // Frame and marker indices are checked (LEGTRACK_CHECK).
  const Eigen::Vector3d& Position(int frame, int marker) const;
  // Sets a sample (metres, world frame). Any non-finite coordinate makes the whole sample missing.
  void SetPosition(int frame, int marker, const Eigen::Vector3d& position_in_world);
  void SetMissing(int frame, int marker);
  // True when the sample is present (all three coordinates finite).
  bool IsValid(int frame, int marker) const;
  // Number of frames in which the marker is present.
  int NumValidFrames(int marker) const;
  // Number of missing samples over all frames and markers.
  int NumMissingSamples() const;
  // The marker's positions over all frames (metres, world; NaN where missing).
  std::vector<Eigen::Vector3d> Trajectory(int marker) const;

  // Non-marker points (C3D only; empty for TRC), in file order.
  const std::vector<NonMarkerPoint>& non_marker_points() const { return non_marker_points_; }
  std::vector<NonMarkerPoint>& mutable_non_marker_points() { return non_marker_points_; }
  // The non-marker point with exactly this name, or nullptr.
  const NonMarkerPoint* FindNonMarkerPoint(const std::string& name) const;

  const std::vector<RecordingEvent>& events() const { return events_; }
  std::vector<RecordingEvent>& mutable_events() { return events_; }

  // Where the recording came from (for messages and provenance).
  const std::filesystem::path& source() const { return source_; }
  void set_source(const std::filesystem::path& path) { source_ = path; }
  RecordingFormat source_format() const { return source_format_; }
  void set_source_format(RecordingFormat format) { source_format_ = format; }
  // The length unit of the file (positions here are always metres).
  LengthUnit source_units() const { return source_units_; }
  void set_source_units(LengthUnit unit) { source_units_ = unit; }
  // The vertical axis the reader resolved for the file (kY or kZ; kAuto only for a recording built in memory).
  UpAxis source_up_axis() const { return source_up_axis_; }
  void set_source_up_axis(UpAxis axis) { source_up_axis_ = axis; }

  // Analog data the C3D reader skipped (channel count and rate in Hz; 0 when none). Kept for reports only.
  int skipped_analog_channels() const { return skipped_analog_channels_; }
  double skipped_analog_rate() const { return skipped_analog_rate_; }
  void set_skipped_analog(int channels, double rate_hz) {
    skipped_analog_channels_ = channels;
    skipped_analog_rate_ = rate_hz;
  }

  // The subject's measurements the file carries, metres, by our names: "knee_width_r",
  // "knee_width_l", "ankle_width_r", "ankle_width_l", and "body_mass" in kg (from a C3D's PROCESSING
  // group, where Plug-in Gait keeps the operator's measured widths and the mass). Empty when the file
  // has none.
  const std::map<std::string, double>& subject_measurements() const { return subject_measurements_; }
  void set_subject_measurement(const std::string& name, double metres) { subject_measurements_[name] = metres; }

  // Free-form facts about the file for reports, e.g. "c3d.processor" = "intel", "c3d.storage" = "float",
  // "manufacturer" = "Vicon Nexus 1.4.116.45512", "subjects" = "BELT_C", "trc.header_name" = ...
  const std::map<std::string, std::string>& metadata() const { return metadata_; }
  std::map<std::string, std::string>& mutable_metadata() { return metadata_; }

 private:
  size_t SampleIndex(int frame, int marker) const;

  std::vector<std::string> marker_names_;
  std::unordered_map<std::string, int> index_of_name_;
  double frame_rate_ = 0.0;
  std::vector<double> times_;
  std::vector<int> frame_numbers_;
  // Frame-major: positions_[frame * NumMarkers() + marker].
  std::vector<Eigen::Vector3d> positions_;
  std::vector<NonMarkerPoint> non_marker_points_;
  std::vector<RecordingEvent> events_;
  std::filesystem::path source_;
  RecordingFormat source_format_ = RecordingFormat::kUnknown;
  LengthUnit source_units_ = LengthUnit::kMetre;
  UpAxis source_up_axis_ = UpAxis::kAuto;
  int skipped_analog_channels_ = 0;
  double skipped_analog_rate_ = 0.0;
  std::map<std::string, std::string> metadata_;
  std::map<std::string, double> subject_measurements_;
};

}  // namespace legtrack
