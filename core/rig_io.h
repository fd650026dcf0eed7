// rig.yaml: the one reader and writer of camera rigs (DESIGN.md "File contracts"). The calibration
// stage writes it, the simulator writes the ground-truth rig, the tracker and every other stage read
// it. Layout:
//
//   cameras:                       # one entry per camera, in this order (core/camera_io.h)
//     - name: cam1                 # unique; a folder name in image sessions
//       image_size: [640, 480]     # [w, h], pixels
//       K: [fx, fy, cx, cy]        # pixels, pixel centres at integer coordinates (OpenCV)
//       dist: [k1, k2, p1, p2, k3] # OpenCV's order
//       R: [r00, r01, ..., r22]    # cam_from_world rotation, row-major
//       t: [tx, ty, tz]            # cam_from_world translation, metres
//   world:                         # what the world frame is
//     frame: floor                 # floor | target | camera (core/rig.h WorldFrameKind)
//     description: "..."           # optional free text
//   summary:                       # optional: calibration fit per camera
//     cam1: {rms_px: 0.21, observations: 1234}
//
// Summary entries are written (and so reread) in camera order. Numbers are written in their shortest
// round-trip form, so WriteRig then ReadRig gives back exactly
// the same doubles, and writing that again gives the same bytes. From Python: yaml.safe_load gives
// plain lists and dicts; with OpenCV, K and dist map to cv::Mat rows directly.
#pragma once

#include <filesystem>
#include <string>

#include "core/rig.h"

namespace legtrack {

// Reads rig.yaml. InputError naming file:line:column and key on: a syntax error, a duplicate key, a
// missing `cameras` or `world`, an empty camera list, any camera error of ReadCamera, a camera name
// used twice (both lines named), an unknown world frame, a summary entry for a camera not in the
// list, a negative rms_px or observation count, and any unknown key; a calibration target file
// (`tags:`/`family:`, no `cameras:`) is named as such.
Rig ReadRig(const std::filesystem::path& path);
// The same from text; `name` stands for the file name in messages.
Rig ParseRig(const std::string& text, const std::string& name);

// The YAML text of a rig (layout above). Aborts (LEGTRACK_CHECK) on a rig that fails Validate():
// writing an unusable rig is a programming error.
std::string RigToYaml(const Rig& rig);
// Writes RigToYaml(rig) to `path` atomically (core/atomic_file.h), creating parent folders.
void WriteRig(const std::filesystem::path& path, const Rig& rig);

}  // namespace legtrack
