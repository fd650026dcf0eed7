// Motion files: the project's angles CSV (DESIGN.md "Tracking results") and an OpenSim .mot export.
//
// angles.csv: header `frame,time,pelvis_tx,pelvis_ty,pelvis_tz,pelvis_rx,pelvis_ry,pelvis_rz,` then
// the 12 joint names (kJointNames order); one row per frame; metres, radians, seconds; the pelvis
// rotation as a rotation vector (world_from_pelvis, world z up). Every number in its shortest exact
// form, so translations, times and angles reread bit-identical (the rotation goes through
// ExpSO3/LogSO3 and rereads to about 1e-16 rad). Extra columns are allowed and ignored on reading.
//
// .mot (OpenSim Storage, version 1, tab-separated, `inDegrees=yes`): columns time, pelvis_tilt,
// pelvis_list, pelvis_rotation (degrees), pelvis_tx, pelvis_ty, pelvis_tz (metres), then the 12 joint
// angles in degrees with OUR names and OUR signs (knee flexion positive; gait2354 and Hamner store it
// negative, so flip knee_angle_* before feeding such a model). The pelvis is converted to OpenSim's
// Y-up ground (see OpenSimPelvisFromWorld). The header's free text starts with the line "Written by
// legtrack." (core/opensim_storage.h kLegtrackMotionMarker), by which legtrack-prior and the
// convert stage's reference comparison read the file with our signs instead of guessing the knee
// sign. The table is written and read by core/ (opensim_storage).
#pragma once

#include <filesystem>
#include <string>

#include "model/motion.h"

namespace YAML {
class Emitter;
}

namespace legtrack {

// Writes angles.csv atomically (core/csv.h WriteNumericCsv). Frame numbers first_frame + i.
void WriteMotionCsv(const std::filesystem::path& path, const Motion& motion);

// Reads angles.csv. Throws InputError naming the file (and line, column where there is one) for: a
// missing frame/time/pelvis/joint column (all missing names listed), a value that is not a number
// (NaN included), an implausible value (a joint angle beyond 180 degrees, e.g. a file in degrees:
// CheckPlausibleJointAngle; a pelvis rotation beyond a whole turn; a position beyond 1000 km), a
// frame number that is not an integer or not the previous one plus 1, a time that does not increase
// strictly, a file without rows. sample_rate is estimated from the frames and times
// ((last frame - first frame) / (last time - first time); 60 Hz for a single frame).
Motion ReadMotionCsv(const std::filesystem::path& path);

// Reads a .mot legtrack wrote (WriteMotionMot: the header line kLegtrackMotionMarker, our joint names
// and signs, the pelvis in OpenSim's Y-up ground), e.g. legtrack-convert's, back into a Motion: the
// inverse of WriteMotionMot (extra columns ignored; radians when the header says inDegrees=no).
// Frames numbered from 0; sample_rate from the times. InputError naming the file (and line) for: a
// .mot another program wrote (its knee sign and names are not known here: convert it with
// legtrack-convert, or compare it with legtrack-evaluate), a missing time, pelvis or joint column
// (all listed), an implausible angle, times that do not increase strictly, a file without rows.
Motion ReadMotionMot(const std::filesystem::path& path);

// The OpenSim ground frame is Y up: opensim_from_world maps world (x, y, z) to OpenSim
// (X, Y, Z) = (x, z, -y), so world +x (the default walking direction) is OpenSim's +X, up is +Y and
// world -y (the subject's right with the default heading) is +Z. Our pelvis frame (x anterior, y
// left, z up) maps the same way onto OpenSim's pelvis frame (X anterior, Y up, Z right).
Eigen::Matrix3d OpenSimFromWorld();

// OpenSim's pelvis coordinates (gait2354, gait2392, Rajagopal: a CustomJoint whose rotations are
// about Z (pelvis_tilt), then X (pelvis_list), then Y (pelvis_rotation), body-fixed, so
// R_ground_from_pelvis = Rz(tilt) Rx(list) Ry(rotation)). Radians and metres.
struct OpenSimPelvis {
  double tilt = 0.0, list = 0.0, rotation = 0.0;
  double tx = 0.0, ty = 0.0, tz = 0.0;
};
// world_from_pelvis (ours) -> OpenSim pelvis coordinates; list in [-pi/2, pi/2].
OpenSimPelvis OpenSimPelvisFromWorld(const Rigid3d& world_from_pelvis);
// The inverse: OpenSim pelvis coordinates -> world_from_pelvis (ours).
Rigid3d WorldFromPelvisFromOpenSim(const OpenSimPelvis& pelvis);

// Writes the motion as an OpenSim .mot, atomically. `name` is the Storage name on the first line.
// `extra_names` / `extra_values` (optional): further columns after the joints, e.g. an IK's lumbar
// coordinates (OpenSim's names and values; radians, written in degrees), one row of values per pose.
void WriteMotionMot(const std::filesystem::path& path, const Motion& motion, const std::string& name = "legtrack",
                    const std::vector<std::string>& extra_names = {},
                    const std::vector<std::vector<double>>& extra_values = {});

// One pose as YAML (the first frame's pose for the tracker, written by a fit):
//
//   pose:                  # radians and metres; keys as the angles CSV's columns, every one required
//     pelvis_tx: 0.0  pelvis_ty: 0.0  pelvis_tz: 0.93  pelvis_rx: 0  pelvis_ry: 0  pelvis_rz: 0
//     hip_flexion_r: 0.1 ... subtalar_angle_l: 0
//   frame: 0               # optional: the session frame the pose belongs to
//   time: 0.0              # optional: its time, seconds
//
// Reading: InputError naming file:line:column for a missing or unknown key, a value that is not a
// number, or an implausible angle (core/joint_plausibility.h: a file in degrees).
struct PoseFile {
  LegPose pose;
  int frame = -1;          // -1: not given
  double time = 0.0;
  bool has_time = false;
};
PoseFile ReadPoseYaml(const std::filesystem::path& path);
// Writes the pose YAML atomically (frame and time when frame >= 0 / has_time).
void WritePoseYaml(const std::filesystem::path& path, const PoseFile& pose);
// The pose as the YAML map under pose.yaml's `pose` key (root parameters, then the joints), into a
// caller's emitter (other stages' summaries write poses the same way).
void EmitPoseMap(YAML::Emitter& out, const LegPose& pose);

}  // namespace legtrack
