// Camera rigs calibrated by other tools, read into our Rig (core/rig.h) so that every stage can use
// them as rig.yaml (`legtrack-calibrate import`).
//
// Formats and their conventions (each is tested in tests/calib/rig_import_test.cc):
// - pose2sim_toml: the Anipose / Pose2Sim TOML. One table per camera ([cam_01], ...; a table without
//   `matrix` such as [metadata] is skipped) with `name` (default: the table's name), `size = [w, h]`
//   (pixels), `matrix` (3x3 K, OpenCV: pixel centres at integers, used unchanged, no half-pixel shift),
//   `distortions` ([k1 k2 p1 p2] as Pose2Sim writes, or [k1 k2 p1 p2 k3] as Anipose does: OpenCV's
//   order), `rotation` (Rodrigues vector) and `translation` (world to camera: X_cam = R X_world + t,
//   in the file's length unit, metres for Pose2Sim), and `fisheye` (optional; true is an error: we
//   have no fisheye model).
// - qualisys_qca: Qualisys QTM's XML calibration export (.qca.txt). Per <camera> (its `serial` is the
//   name; cameras with active="0" are left out): <transform> x y z, the camera centre in the world in
//   mm, and r11..r33, a rotation Q (r_ij: row i, column j) that maps world directions into a camera
//   frame whose y and z point opposite OpenCV's (the camera looks along its -z, y up the image); so
//   R = diag(1, -1, -1) Q and t = -R centre / 1000, as Pose2Sim's own conversion (Calib_qualisys.toml)
//   has it. <intrinsic> focalLengthU/V and centerPointU/V are in sensor
//   sub-pixels: divided by 64, then the principal point made relative to <fov_video> left/top. Sub-pixel
//   coordinates put pixel centres at integers as OpenCV does (sensorMaxU = 64 (width - 1)): no
//   half-pixel shift. The image size is fov_video's right - left + 1 by bottom - top + 1. Distortion:
//   OpenCV's (k1, k2, p1, p2, k3) = (radialDistortion1, radialDistortion2, tangentalDistortion1,
//   tangentalDistortion2, radialDistortion3), the values of the file as they are by default (see
//   RigImportOptions::qca_distortion_as_pose2sim).
//   The world frame is QTM's lab frame: z up, origin and floor where the lab's L-frame was.
//
// Videos of another size than the calibration (RigImportOptions::resize_cameras, `--resize-camera
// NAME=WxH:letterbox`): the calibrated w x h image was scaled uniformly by s = min(W / w, H / h) to
// round(s w) x round(s h) pixels and padded with equal borders (left / top: half the difference,
// rounded down) to W x H, as a letterboxing encoder does. With pixel centres at integers the pixel
// u becomes s (u + 0.5) - 0.5 + pad_left (v likewise with pad_top): fx and fy times s, cx and cy
// mapped as pixels, the distortion unchanged (it acts on normalised coordinates). Each resize is
// logged and written into world.description; no other size change is made: the tracker still
// refuses images whose size differs from the rig's.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "core/rig.h"

namespace legtrack {

class OptionVisitor;

enum class RigFileFormat {
  kAuto,          // by the file name (.toml; .qca / .qca.txt / .xml), else by the first characters
  kPose2SimToml,  // "pose2sim_toml": Anipose / Pose2Sim TOML
  kQualisysQca,   // "qualisys_qca": Qualisys QTM XML (.qca.txt)
};
const char* RigFileFormatToString(RigFileFormat format);
// InputError at `where`, listing the names, for an unknown name.
RigFileFormat StringToRigFileFormat(const std::string& name, const std::string& where = "format");

struct RigImportOptions {
  // The file's format; auto: from the file name, else from its content ('<' first: Qualisys XML).
  RigFileFormat format = RigFileFormat::kAuto;
  // Qualisys only. false (default): the distortion coefficients exactly as the .qca file has them.
  // true: divided by 64, as Pose2Sim's conversion does. The undivided values are the default because an
  // independent checkerboard calibration of the same cameras (Pose2Sim's Calib_scene.toml) gives k1
  // about -0.05 and k2 about 0.15, as the undivided .qca values are, against -0.0007 and 0.002 divided.
  bool qca_distortion_as_pose2sim = false;
  // TOML only: metres per unit of the file's translations. 1 for Pose2Sim (metres); Anipose writes the
  // unit of its board's square size (0.001 for a board given in mm). > 0.
  double toml_length_unit_m = 1.0;
  // What the imported world frame is: floor (z up, floor at z = 0, the lab frames of Qualisys and
  // Pose2Sim), target or camera (Anipose without a triangulated axis: the first camera's frame).
  WorldFrameKind world_frame = WorldFrameKind::kFloor;
  // Largest |R^T R - I| entry (and |det R - 1|) of a rotation read from the file; within it the matrix
  // is replaced by the nearest rotation, beyond it the camera is an error. In (0, 0.1].
  double rotation_tolerance = 1e-5;
  // Cameras whose images were letterboxed to another size (see the file comment), each
  // "NAME=WIDTHxHEIGHT:letterbox" with NAME a camera of the file, at most once. Default: none.
  std::vector<std::string> resize_cameras;

  void Validate() const;
};
void VisitFields(RigImportOptions& options, OptionVisitor& visit);

// Reads another tool's rig file. The rig's world.description says which file and format it came from
// and what the frame is. InputError naming the file (and line, for TOML and XML syntax errors), the
// camera and the field: a missing or mistyped key, a fisheye camera, a size, focal length or
// translation that is not a positive / finite number, a rotation that is not one, no cameras, a
// camera name used twice, or a rig that fails Rig::Validate.
Rig ImportRig(const std::filesystem::path& path, const RigImportOptions& options = {});
// The same from text; `name` stands for the file (messages and the world description); kAuto decides
// by `name` and the text.
Rig ParseImportedRig(const std::string& text, const std::string& name, const RigImportOptions& options = {});

// The format kAuto resolves to for a file `name` with content `text`.
RigFileFormat DetectRigFileFormat(const std::string& name, const std::string& text);

}  // namespace legtrack
