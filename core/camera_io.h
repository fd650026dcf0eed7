// YAML reading and writing of one camera entry of rig.yaml (DESIGN.md "File contracts"):
//
//   - name: left
//     image_size: [1280, 960]          # [w, h], pixels
//     K: [fx, fy, cx, cy]              # pixels, pixel centres at integer coordinates (OpenCV)
//     dist: [k1, k2, p1, p2, k3]       # OpenCV's order
//     R: [r00, r01, r02, r10, ..., r22] # cam_from_world rotation, row-major
//     t: [tx, ty, tz]                  # cam_from_world translation, metres
//
// The whole rig file (the list, `world:`, `summary:`) belongs to the calibration stage; these two
// functions are its per-camera building blocks. Kept out of core/camera.h so that the camera model
// does not pull in yaml-cpp.
#pragma once

#include <yaml-cpp/yaml.h>

#include "core/camera.h"
#include "core/yaml_io.h"

namespace legtrack {

// Reads one camera mapping. InputError (file:line:column and key) on a missing, mistyped or unknown
// key, a wrong list length, an empty name or one with '/' (names are folder names in sessions), an
// image size not in 1 .. 100000, focal lengths not finite within 0.01 .. 1000 x the image's larger
// side, a principal point not finite or more than an image size outside the image, non-finite
// distortion or t, or an R that is not orthonormal with det +1 within 1e-6.
// R is used as written (not re-orthonormalised), so files this program writes reread exactly.
Camera ReadCamera(const YamlMap& entry);

// Emits one camera as a block mapping with the keys above (numbers at full precision, lists in flow
// style), at the emitter's current position (e.g. inside the caller's `cameras:` sequence).
void EmitCamera(YAML::Emitter& out, const Camera& camera);

}  // namespace legtrack
