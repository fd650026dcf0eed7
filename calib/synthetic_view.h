// Synthetic pictures of a target through an ideal pinhole camera (no distortion), for tests and
// benchmarks whose true corners are known analytically. The renderer that handles lens distortion
// and the rest of a scene lives in render/; this one exists so detection can be tested in calib/
// alone.
#pragma once

#include <Eigen/Core>

#include "calib/image.h"
#include "calib/target.h"
#include "core/rigid.h"

namespace legtrack {

struct PinholeView {
  int width = 1280;
  int height = 1024;
  // Intrinsics, pixels, OpenCV convention (x = fx * X / Z + cx).
  double fx = 1400, fy = 1400, cx = 639.5, cy = 511.5;
  // Pose of the target in the camera: X_cam = cam_from_target * X_target.
  Rigid3d cam_from_target;
};

struct SyntheticViewOptions {
  // Samples per pixel along each axis (the pixel value is the mean over a regular grid of
  // supersampling^2 points, i.e. area-weighted anti-aliasing up to 1/supersampling^2). >= 1.
  int supersampling = 8;
  uint8_t black = 20;        // grey value of printed black
  uint8_t white = 230;       // grey value of printed white
  uint8_t background = 110;  // grey value where no face is seen
};

// Renders every face of `target` (faces must be filled, as the generators do) that faces the camera.
// Faces are assumed not to occlude each other (true for a convex cube and for a board).
ImageU8 RenderTargetView(const Target& target, const PinholeView& view, const SyntheticViewOptions& options = {});

// Pixel (OpenCV convention) of a target-frame point.
Eigen::Vector2d ProjectToView(const PinholeView& view, const Eigen::Vector3d& point_in_target);

}  // namespace legtrack
