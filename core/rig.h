// A calibrated camera rig: the cameras, what the world frame is, and (optionally) how well the
// calibration fitted each camera. The file form is rig.yaml (core/rig_io.h); this header is
// YAML-free plain data.
//
// Conventions (DESIGN.md): cameras are referred to by name, never by index; the names are unique
// and are folder names in image sessions. Each camera's cam_from_world maps world points into its
// frame (X_cam = R X_world + t, metres).
#pragma once

#include <string>
#include <vector>

#include "core/camera.h"
#include "core/error.h"

namespace legtrack {

// What the world frame of a rig is.
enum class WorldFrameKind {
  // "floor": z up, the floor is the plane z = 0, origin on the floor (DESIGN.md default; set by the
  // calibration from a target lying on the floor, or by a simulator).
  kFloor,
  // "target": the frame of the calibration target in the first frame the first camera sees it
  // (z is then not necessarily up).
  kTarget,
  // "camera": the frame of the first camera in the file.
  kCamera,
};
const char* WorldFrameKindToString(WorldFrameKind kind);
// InputError (listing the allowed names) for an unknown name; `where` prefixes the message.
WorldFrameKind StringToWorldFrameKind(const std::string& name, const std::string& where = "");

struct WorldFrame {
  WorldFrameKind kind = WorldFrameKind::kFloor;
  // Free text for people: which target defined the floor, where the origin is, ... May be empty.
  std::string description;

  bool operator==(const WorldFrame&) const = default;
};

// How well one camera fitted the calibration (written by the calibration stage).
struct CameraFitSummary {
  std::string camera;      // camera name (one of the rig's)
  double rms_px = 0.0;     // RMS reprojection error, pixels, >= 0
  int observations = 0;    // number of 2-D observations (corners) that entered the fit, >= 0

  bool operator==(const CameraFitSummary&) const = default;
};

struct Rig {
  std::vector<Camera> cameras;            // in file order; names unique
  WorldFrame world;
  std::vector<CameraFitSummary> summary;  // optional: empty when the rig was not calibrated here

  // The camera called `name`, or nullptr.
  const Camera* Find(const std::string& name) const;
  // Index of the camera called `name` in `cameras`, or -1.
  int IndexOf(const std::string& name) const;
  std::vector<std::string> CameraNames() const;

  // Empty when the rig is usable, else the first problem: no cameras, a camera that fails
  // Camera::Validate, a duplicate camera name, a summary entry for an unknown camera (or two for
  // one camera), a negative or non-finite rms_px, a negative observation count.
  std::string Validate() const;
};

}  // namespace legtrack
