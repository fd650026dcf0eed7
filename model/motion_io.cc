#include "model/motion_io.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "core/atomic_file.h"
#include "core/csv.h"
#include "core/error.h"
#include "core/joint_plausibility.h"
#include "core/opensim_storage.h"
#include "core/text.h"
#include "core/yaml_io.h"

namespace legtrack {
namespace {

constexpr double kRadToDeg = 180.0 / M_PI;
// Farther from the origin than this (metres), a pelvis position is not a position in metres.
constexpr double kMaxPlausiblePelvisPosition = 1e6;

std::vector<std::string> CsvHeader() {
  std::vector<std::string> header = {"frame", "time"};
  for (const auto& name : kRootParameterNames) header.emplace_back(name);
  for (const auto& name : kJointNames) header.emplace_back(name);
  return header;
}

std::string Where(const CsvTable& table, size_t row, const std::string& column) {
  return table.source.string() + " line " + std::to_string(table.line_numbers[row]) + ", column '" + column + "'";
}

}  // namespace

void WriteMotionCsv(const std::filesystem::path& path, const Motion& motion) {
  LEGTRACK_CHECK(motion.times.size() == motion.poses.size())
      << motion.times.size() << " times for " << motion.poses.size() << " poses";
  std::vector<std::vector<double>> rows;
  rows.reserve(motion.NumFrames());
  for (size_t i = 0; i < motion.NumFrames(); ++i) {
    const PoseParameters p = motion.poses[i].ToParameters();
    std::vector<double> row = {static_cast<double>(motion.first_frame + static_cast<int64_t>(i)), motion.times[i]};
    row.insert(row.end(), p.data(), p.data() + kNumPoseParameters);
    rows.push_back(std::move(row));
  }
  WriteNumericCsv(path, CsvHeader(), rows);
}

Motion ReadMotionCsv(const std::filesystem::path& path) {
  const CsvTable table = ReadNumericCsv(path);
  const std::vector<std::string> header = CsvHeader();
  std::vector<int> columns;
  std::vector<std::string> missing;
  for (const auto& name : header) {
    const int c = table.ColumnIndex(name);
    columns.push_back(c);
    if (c < 0) missing.push_back(name);
  }
  if (!missing.empty()) {
    ThrowInputError(path.string(), "missing column(s): " + Join(missing),
                    "An angles CSV needs frame, time, the 6 pelvis parameters and the 12 joint angles (radians)");
  }
  if (table.NumRows() == 0) ThrowInputError(path.string(), "the angles CSV has a header but no rows");

  Motion motion;
  motion.times.reserve(table.NumRows());
  motion.poses.reserve(table.NumRows());
  double first_frame = 0.0;
  for (size_t r = 0; r < table.NumRows(); ++r) {
    const auto& row = table.rows[r];
    const double frame = row[columns[0]];
    const double time = row[columns[1]];
    if (frame != std::floor(frame) || std::abs(frame) > 1e9) {
      ThrowInputError(Where(table, r, "frame"), "frame number " + FormatDouble(frame) + " is not an integer");
    }
    if (r == 0) {
      first_frame = frame;
    } else if (frame != first_frame + static_cast<double>(r)) {
      ThrowInputError(Where(table, r, "frame"),
                      "wrong frame numbering: expected frame " + FormatDouble(first_frame + r) + ", found " +
                          FormatDouble(frame),
                      "Frames must be consecutive integers, one row per frame");
    }
    if (!std::isfinite(time)) ThrowInputError(Where(table, r, "time"), "time is not finite");
    if (r > 0 && !(time > motion.times.back())) {
      ThrowInputError(Where(table, r, "time"),
                      "time " + FormatDouble(time) + " s does not increase (previous row: " +
                          FormatDouble(motion.times.back()) + " s)",
                      "Times must increase strictly from row to row");
    }
    PoseParameters p;
    for (int k = 0; k < kNumPoseParameters; ++k) {
      p[k] = row[columns[2 + k]];
      if (!std::isfinite(p[k])) ThrowInputError(Where(table, r, header[2 + k]), "value is not finite");
    }
    // Plausible values: a file in degrees (or millimetres), or a value such as 1e300, is named here,
    // not posed into a mesh far outside any picture.
    for (int k = 0; k < 3; ++k) {
      if (!(std::abs(p[k]) <= kMaxPlausiblePelvisPosition)) {
        ThrowInputError(Where(table, r, header[2 + k]),
                        header[2 + k] + " is " + FormatDouble(p[k]) + " m, more than " +
                            FormatDouble(kMaxPlausiblePelvisPosition / 1000) + " km from the origin",
                        "Positions are metres: check the column and the file's units");
      }
    }
    for (int k = 3; k < kNumRootParameters; ++k) {
      if (!(std::abs(p[k]) <= 2 * M_PI)) {
        ThrowInputError(Where(table, r, header[2 + k]),
                        header[2 + k] + " is " + FormatDouble(p[k]) + ", beyond a whole turn (" + FormatDegrees(p[k]) +
                            " read as radians)",
                        "The pelvis rotation is a rotation vector in radians; the file is probably in degrees: "
                        "convert it (x pi/180)");
      }
    }
    for (int j = 0; j < kNumJoints; ++j) {
      CheckPlausibleJointAngle(Where(table, r, header[2 + kNumRootParameters + j]), kJointNames[j],
                               p[kNumRootParameters + j]);
    }
    motion.times.push_back(time);
    motion.poses.push_back(LegPose::FromParameters(p));
  }
  motion.first_frame = static_cast<int>(first_frame);
  if (motion.NumFrames() >= 2) {
    motion.sample_rate = static_cast<double>(motion.NumFrames() - 1) / (motion.times.back() - motion.times.front());
  }
  return motion;
}

Eigen::Matrix3d OpenSimFromWorld() {
  Eigen::Matrix3d c;
  c << 1, 0, 0,  //
      0, 0, 1,   //
      0, -1, 0;
  return c;
}

OpenSimPelvis OpenSimPelvisFromWorld(const Rigid3d& world_from_pelvis) {
  const Eigen::Matrix3d c = OpenSimFromWorld();
  // The same axis map on both sides: ground_from_pelvis in OpenSim's frames.
  const Eigen::Matrix3d r = c * world_from_pelvis.rotation * c.transpose();
  // r = Rz(a) Rx(b) Ry(g):  r(2,1) = sin b, r(0,1) = -sin a cos b, r(1,1) = cos a cos b,
  //                         r(2,0) = -cos b sin g, r(2,2) = cos b cos g.
  OpenSimPelvis out;
  out.list = std::asin(std::clamp(r(2, 1), -1.0, 1.0));
  out.tilt = std::atan2(-r(0, 1), r(1, 1));
  out.rotation = std::atan2(-r(2, 0), r(2, 2));
  const Eigen::Vector3d t = c * world_from_pelvis.translation;
  out.tx = t.x(), out.ty = t.y(), out.tz = t.z();
  return out;
}

Rigid3d WorldFromPelvisFromOpenSim(const OpenSimPelvis& p) {
  const Eigen::Matrix3d r = (Eigen::AngleAxisd(p.tilt, Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(p.list, Eigen::Vector3d::UnitX()) *
                             Eigen::AngleAxisd(p.rotation, Eigen::Vector3d::UnitY()))
                                .toRotationMatrix();
  const Eigen::Matrix3d c = OpenSimFromWorld();
  return Rigid3d(c.transpose() * r * c, c.transpose() * Eigen::Vector3d(p.tx, p.ty, p.tz));
}

Motion ReadMotionMot(const std::filesystem::path& path) {
  const OpenSimStorage storage = ReadOpenSimStorage(path);
  const std::string file = path.string();
  if (!storage.WrittenByLegtrack()) {
    ThrowInputError(file, "is not a .mot legtrack wrote (no header line '" + std::string(kLegtrackMotionMarker) +
                              "'), so its joint names and knee sign are not known",
                    "Convert the recording with legtrack-convert, or give an angles CSV");
  }
  std::vector<std::string> names = {"time",      "pelvis_tilt", "pelvis_list", "pelvis_rotation",
                                    "pelvis_tx", "pelvis_ty",   "pelvis_tz"};
  for (const auto& joint : kJointNames) names.emplace_back(joint);
  std::vector<int> columns;
  std::vector<std::string> missing;
  for (const std::string& name : names) {
    columns.push_back(storage.ColumnIndex(name));
    if (columns.back() < 0) missing.push_back(name);
  }
  if (!missing.empty()) {
    ThrowInputError(file, "has no column " + Join(missing, ", "), "Give a .mot written by legtrack-convert or legtrack-track");
  }
  if (storage.NumRows() == 0) ThrowInputError(file, "has no rows", "Give a motion with at least one frame");
  const double angle_unit = storage.in_degrees ? 1.0 / kRadToDeg : 1.0;
  Motion motion;
  for (size_t i = 0; i < storage.NumRows(); ++i) {
    const std::vector<double>& row = storage.rows[i];
    const std::string where = file + ":" + std::to_string(storage.line_numbers[i]);
    const double t = row[columns[0]];
    if (!motion.times.empty() && !(t > motion.times.back())) {
      ThrowInputError(where, "time " + FormatDouble(t) + " s does not increase (previous " +
                                 FormatDouble(motion.times.back()) + " s)", "Give rows in time order, each time once");
    }
    const OpenSimPelvis p{row[columns[1]] * angle_unit, row[columns[2]] * angle_unit, row[columns[3]] * angle_unit,
                          row[columns[4]], row[columns[5]], row[columns[6]]};
    LegPose pose;
    pose.world_from_pelvis = WorldFromPelvisFromOpenSim(p);
    for (int j = 0; j < kNumJoints; ++j) {
      pose.angles[j] = row[columns[7 + j]] * angle_unit;
      CheckPlausibleJointAngle(where, kJointNames[j], pose.angles[j]);
    }
    motion.times.push_back(t);
    motion.poses.push_back(pose);
  }
  if (motion.NumFrames() > 1) {
    motion.sample_rate = (motion.NumFrames() - 1) / (motion.times.back() - motion.times.front());
  }
  return motion;
}

void WriteMotionMot(const std::filesystem::path& path, const Motion& motion, const std::string& name,
                    const std::vector<std::string>& extra_names, const std::vector<std::vector<double>>& extra_values) {
  LEGTRACK_CHECK(motion.times.size() == motion.poses.size())
      << motion.times.size() << " times for " << motion.poses.size() << " poses";
  LEGTRACK_CHECK(extra_names.empty() || extra_values.size() == motion.poses.size())
      << extra_values.size() << " rows of extra columns for " << motion.poses.size() << " poses";
  std::vector<std::string> labels = {"time",      "pelvis_tilt", "pelvis_list", "pelvis_rotation",
                                     "pelvis_tx", "pelvis_ty",   "pelvis_tz"};
  for (const auto& joint : kJointNames) labels.emplace_back(joint);
  for (const std::string& extra : extra_names) labels.push_back(extra);
  std::vector<std::vector<double>> rows;
  rows.reserve(motion.NumFrames());
  for (size_t i = 0; i < motion.NumFrames(); ++i) {
    const LegPose& pose = motion.poses[i];
    const OpenSimPelvis p = OpenSimPelvisFromWorld(pose.world_from_pelvis);
    std::vector<double> row = {motion.times[i],      p.tilt * kRadToDeg, p.list * kRadToDeg, p.rotation * kRadToDeg,
                               p.tx,                 p.ty,               p.tz};
    for (int j = 0; j < kNumJoints; ++j) row.push_back(pose.angles[j] * kRadToDeg);
    for (size_t e = 0; e < extra_names.size(); ++e) {
      LEGTRACK_CHECK(extra_values[i].size() == extra_names.size()) << "row " << i << " of the extra columns";
      row.push_back(extra_values[i][e] * kRadToDeg);
    }
    rows.push_back(std::move(row));
  }
  // The description starts with the marker by which readers know our names and signs
  // (OpenSimStorage::WrittenByLegtrack); the text is the same as before the marker was named.
  WriteOpenSimMotion(path, name, labels, rows, /*in_degrees=*/true,
                     std::string(kLegtrackMotionMarker) +
                         " Angles in degrees, translations in metres. Joint angles use legtrack's\n"
                     "anatomical signs (knee flexion positive). Pelvis in OpenSim's Y-up ground, rotations\n"
                     "Z (pelvis_tilt), X (pelvis_list), Y (pelvis_rotation), body-fixed.\n");
}

PoseFile ReadPoseYaml(const std::filesystem::path& path) {
  const YamlFile file = YamlFile::Load(path);
  const YamlMap root = file.RootMap();
  const YamlMap map = root.Map("pose");
  PoseParameters p;
  for (int i = 0; i < kNumRootParameters; ++i) p(i) = map.Get<double>(std::string(kRootParameterNames[i]));
  for (int j = 0; j < kNumJoints; ++j) {
    const std::string name(kJointNames[j]);
    p(kNumRootParameters + j) = map.Get<double>(name);
    if (!std::isfinite(p(kNumRootParameters + j))) map.Fail(name, "is not a finite number");
    CheckPlausibleJointAngle(map.Where(name), name, p(kNumRootParameters + j));
  }
  if (!p.allFinite()) root.Fail("pose", "holds a value that is not a finite number");
  map.Finish();
  PoseFile out;
  out.pose = LegPose::FromParameters(p);
  out.frame = root.GetOr<int>("frame", -1);
  if (root.Has("time")) {
    out.time = root.Get<double>("time");
    out.has_time = true;
  }
  root.Finish();
  return out;
}

void EmitPoseMap(YAML::Emitter& out, const LegPose& pose) {
  const PoseParameters p = pose.ToParameters();
  out << YAML::BeginMap;
  for (int i = 0; i < kNumRootParameters; ++i) {
    out << YAML::Key << std::string(kRootParameterNames[i]) << YAML::Value << YamlNumber(p(i));
  }
  for (int j = 0; j < kNumJoints; ++j) {
    out << YAML::Key << std::string(kJointNames[j]) << YAML::Value << YamlNumber(p(kNumRootParameters + j));
  }
  out << YAML::EndMap;
}

void WritePoseYaml(const std::filesystem::path& path, const PoseFile& pose) {
  YAML::Emitter out;
  out << YAML::BeginMap;
  out << YAML::Key << "pose" << YAML::Value;
  EmitPoseMap(out, pose.pose);
  if (pose.frame >= 0) out << YAML::Key << "frame" << YAML::Value << pose.frame;
  if (pose.has_time) out << YAML::Key << "time" << YAML::Value << YamlNumber(pose.time);
  out << YAML::EndMap;
  WriteYamlAtomically(path, out);
}

}  // namespace legtrack
