#include "capture/marker_recording.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>
#include <optional>

#include "core/error.h"
#include "core/enum_names.h"
#include "core/text.h"

namespace legtrack {
namespace {

const Eigen::Vector3d kMissing = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());

constexpr EnumName<UpAxis> kUpAxisNames[] = {{UpAxis::kAuto, "auto"}, {UpAxis::kY, "y"}, {UpAxis::kZ, "z"}};
// The first name of each unit is the one written; the spelled-out ones are accepted when reading.
constexpr EnumName<LengthUnit> kLengthUnitNames[] = {
    {LengthUnit::kMillimetre, "mm", "millimetres"},
    {LengthUnit::kCentimetre, "cm", "centimetres"},
    {LengthUnit::kMetre, "m", "metres"},
    {LengthUnit::kMillimetre, "millimeter"}, {LengthUnit::kMillimetre, "millimeters"},
    {LengthUnit::kMillimetre, "millimetre"}, {LengthUnit::kMillimetre, "millimetres"},
    {LengthUnit::kCentimetre, "centimeter"}, {LengthUnit::kCentimetre, "centimeters"},
    {LengthUnit::kCentimetre, "centimetre"}, {LengthUnit::kCentimetre, "centimetres"},
    {LengthUnit::kMetre, "meter"},           {LengthUnit::kMetre, "meters"},
    {LengthUnit::kMetre, "metre"},           {LengthUnit::kMetre, "metres"},
};
constexpr EnumName<PointKind> kPointKindNames[] = {
    {PointKind::kMarker, "marker"}, {PointKind::kAngle, "angle"},   {PointKind::kForce, "force"},
    {PointKind::kMoment, "moment"}, {PointKind::kPower, "power"},   {PointKind::kScalar, "scalar"},
    {PointKind::kReaction, "reaction"}, {PointKind::kModeled, "modeled"},
};

// The tables' names are lower case; the files' values are read in any case, surrounding spaces ignored.
template <typename Enum, size_t N>
Enum FromNameInAnyCase(const EnumName<Enum> (&table)[N], const std::string& text, const std::string& where,
                       const std::string& what) {
  if (const std::optional<Enum> value = FindEnumByName(table, Lower(Trim(text)))) return *value;
  return EnumFromName(table, text, where, what);
}

}  // namespace

std::string UpAxisToString(UpAxis axis) { return EnumToName(kUpAxisNames, axis); }

UpAxis StringToUpAxis(const std::string& text, const std::string& where) {
  return FromNameInAnyCase(kUpAxisNames, text, where, "up axis");
}

Eigen::Matrix3d WorldFromFileAxes(UpAxis up_axis) {
  LEGTRACK_CHECK(up_axis != UpAxis::kAuto) << "resolve the up axis before asking for its rotation";
  if (up_axis == UpAxis::kZ) return Eigen::Matrix3d::Identity();
  Eigen::Matrix3d world_from_file;
  // +90 degrees about x: file y (up) -> world z, file z -> world -y.
  world_from_file << 1, 0, 0,  //
      0, 0, -1,                //
      0, 1, 0;
  return world_from_file;
}

std::string LengthUnitToString(LengthUnit unit) { return EnumToName(kLengthUnitNames, unit); }

LengthUnit StringToLengthUnit(const std::string& text, const std::string& where) {
  return FromNameInAnyCase(kLengthUnitNames, text, where, "units");
}

double MetresPerUnit(LengthUnit unit) {
  switch (unit) {
    case LengthUnit::kMillimetre: return 0.001;
    case LengthUnit::kCentimetre: return 0.01;
    case LengthUnit::kMetre: return 1.0;
  }
  return 1.0;
}

std::string PointKindToString(PointKind kind) { return EnumToName(kPointKindNames, kind); }

PointKind StringToPointKind(const std::string& text, const std::string& where) {
  return FromNameInAnyCase(kPointKindNames, text, where, "point kind");
}

namespace {
constexpr EnumName<RecordingFormat> kRecordingFormatNames[] = {
    {RecordingFormat::kUnknown, "unknown"}, {RecordingFormat::kTrc, "trc"}, {RecordingFormat::kC3d, "c3d"}};
}  // namespace

std::string RecordingFormatToString(RecordingFormat format) { return EnumToName(kRecordingFormatNames, format); }

RecordingFormat StringToRecordingFormat(const std::string& name, const std::string& where) {
  return EnumFromName(kRecordingFormatNames, name, where, "recording format");
}

bool NonMarkerPoint::IsValid(int frame) const {
  const Eigen::Vector3d& v = values.at(frame);
  return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z());
}

MarkerRecording::MarkerRecording(std::vector<std::string> marker_names, double frame_rate, int num_frames,
                                 const std::filesystem::path& source)
    : marker_names_(std::move(marker_names)), frame_rate_(frame_rate), source_(source) {
  LEGTRACK_CHECK(num_frames >= 0) << "num_frames " << num_frames;
  const std::string where = source.empty() ? std::string("marker recording") : source.string();
  for (size_t i = 0; i < marker_names_.size(); ++i) {
    if (marker_names_[i].empty()) {
      ThrowInputError(where, "marker " + std::to_string(i + 1) + " has an empty name",
                      "Every marker needs a unique name");
    }
    const auto [it, inserted] = index_of_name_.emplace(marker_names_[i], static_cast<int>(i));
    if (!inserted) {
      ThrowInputError(where,
                      "marker name '" + marker_names_[i] + "' appears twice (markers " +
                          std::to_string(it->second + 1) + " and " + std::to_string(i + 1) + ")",
                      "Rename one of them; look-ups by name would be ambiguous");
    }
  }
  times_.resize(num_frames);
  frame_numbers_.resize(num_frames);
  for (int f = 0; f < num_frames; ++f) {
    times_[f] = frame_rate > 0 ? f / frame_rate : 0.0;
    frame_numbers_[f] = f + 1;
  }
  positions_.assign(static_cast<size_t>(num_frames) * marker_names_.size(), kMissing);
}

int MarkerRecording::MarkerIndex(const std::string& name) const {
  const auto it = index_of_name_.find(name);
  return it == index_of_name_.end() ? -1 : it->second;
}

int MarkerRecording::RequireMarker(const std::string& name) const {
  const int index = MarkerIndex(name);
  if (index < 0) {
    ThrowInputError(source_.empty() ? std::string("marker recording") : source_.string(),
                    "no marker named '" + name + "' (markers present: " + Join(marker_names_, " ") + ")",
                    "Check the marker set against the recording");
  }
  return index;
}

size_t MarkerRecording::SampleIndex(int frame, int marker) const {
  LEGTRACK_CHECK(frame >= 0 && frame < NumFrames()) << "frame " << frame << " of " << NumFrames();
  LEGTRACK_CHECK(marker >= 0 && marker < NumMarkers()) << "marker " << marker << " of " << NumMarkers();
  return static_cast<size_t>(frame) * marker_names_.size() + marker;
}

const Eigen::Vector3d& MarkerRecording::Position(int frame, int marker) const {
  return positions_[SampleIndex(frame, marker)];
}

void MarkerRecording::SetPosition(int frame, int marker, const Eigen::Vector3d& position_in_world) {
  const bool finite = std::isfinite(position_in_world.x()) && std::isfinite(position_in_world.y()) &&
                      std::isfinite(position_in_world.z());
  positions_[SampleIndex(frame, marker)] = finite ? position_in_world : kMissing;
}

void MarkerRecording::SetMissing(int frame, int marker) { positions_[SampleIndex(frame, marker)] = kMissing; }

bool MarkerRecording::IsValid(int frame, int marker) const {
  // SetPosition keeps either all three coordinates finite or all NaN.
  return !std::isnan(positions_[SampleIndex(frame, marker)].x());
}

int MarkerRecording::NumValidFrames(int marker) const {
  int count = 0;
  for (int f = 0; f < NumFrames(); ++f) count += IsValid(f, marker) ? 1 : 0;
  return count;
}

int MarkerRecording::NumMissingSamples() const {
  int count = 0;
  for (const auto& p : positions_) count += std::isnan(p.x()) ? 1 : 0;
  return count;
}

std::vector<Eigen::Vector3d> MarkerRecording::Trajectory(int marker) const {
  std::vector<Eigen::Vector3d> out;
  out.reserve(NumFrames());
  for (int f = 0; f < NumFrames(); ++f) out.push_back(Position(f, marker));
  return out;
}

const NonMarkerPoint* MarkerRecording::FindNonMarkerPoint(const std::string& name) const {
  for (const auto& p : non_marker_points_) {
    if (p.name == name) return &p;
  }
  return nullptr;
}

}  // namespace legtrack
