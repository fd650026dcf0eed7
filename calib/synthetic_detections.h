// Synthetic tag detections without images: a target's corners projected through a known rig (with
// its lens distortion) at known target poses, with Gaussian corner noise. Ground truth for the
// calibration's tests and benchmark (the rendered-image path is render/ and sim/).
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <string>
#include <vector>

#include "calib/detections.h"
#include "calib/target.h"
#include "core/rig.h"
#include "core/rigid.h"

namespace legtrack {

struct SyntheticDetectionOptions {
  // Standard deviation of the Gaussian noise added to each corner coordinate, pixels (>= 0). 0.1 px
  // is a sharp, well-lit tag of ~100 px with sub-pixel corners (the detector tests measure ~0.05-0.1).
  double noise_sigma_px = 0.1;
  // A tag is kept only when its face points towards the camera: the cosine between the tag's outward
  // normal and the direction to the camera exceeds this (0.2: up to ~78 degrees off the normal; the
  // detector loses tags that oblique).
  double min_facing_cosine = 0.2;
  // A tag is kept only when all four (noise-free) corners lie this far inside the image, pixels.
  double border_margin_px = 2.0;
  // Seed of the noise: the same seed gives the same detections.
  std::uint64_t random_seed = 1;
};

// Detections of `target` seen by every camera of `rig` at each pose (`frames[i]` names the instant of
// `world_from_target[i]`). A camera lists only the frames in which it sees at least one tag. The
// tag's outward normal comes from its corner order (bottom-left, bottom-right, top-right, top-left
// of the upright tag seen from outside). Cameras sorted by name, as ReadDetections gives them.
Detections MakeSyntheticDetections(const Target& target, const Rig& rig, const std::vector<std::string>& frames,
                                   const std::vector<Rigid3d>& world_from_target,
                                   const SyntheticDetectionOptions& options = {});

struct RandomPosesOptions {
  int num_poses = 50;  // >= 1
  // Box of the target's origin, world frame, metres (floor z = 0).
  Eigen::Vector3d min_position = Eigen::Vector3d(-0.6, -0.6, 0.45);
  Eigen::Vector3d max_position = Eigen::Vector3d(0.6, 0.6, 1.4);
  // Make the first pose the target lying on the floor (upright, origin floor_height above z = 0,
  // random yaw and position within the box's x, y), as a calibration with a floor frame needs.
  bool first_on_floor = true;
  double floor_height = 0.25;  // height of the origin when on the floor (the cube's half edge)
  std::uint64_t random_seed = 7;
};
// Random positions in the box and uniformly random orientations (random unit quaternions).
std::vector<Rigid3d> RandomTargetPoses(const RandomPosesOptions& options = {});

}  // namespace legtrack
