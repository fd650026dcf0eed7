// The default synthetic camera rig: N cameras on a horizontal ring around the capture
// volume, all looking at the volume centre, with realistic machine-vision intrinsics, mild lens
// distortion and small seeded perturbations, like a real lab's rig after mounting. And a check that
// names cameras which see nothing of the subject.
//
// World frame (DESIGN.md): z up, the floor is z = 0, metres. The rig's world.kind is kFloor.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/rig.h"

namespace legtrack {

struct RingRigOptions {
  // Number of cameras, in [1, 64] (the paper used 4).
  int num_cameras = 4;
  // Horizontal distance of every camera from the ring centre, metres, > 0. 3.5 m leaves a walking
  // volume of about 1.5 m across at the centre (see vertical_fov).
  double radius = 3.5;
  // Height of the cameras' centres above the floor, metres, > 0. 1.3 m: about hip height of a
  // standing adult plus 0.4 m, the usual mounting on tripods for lower-body capture (1.2-1.5 m),
  // looking slightly down on the legs.
  double height = 1.3;
  // Ring centre on the floor, (x, y) in metres.
  Eigen::Vector2d ring_centre = Eigen::Vector2d::Zero();
  // The point every camera looks at (before the perturbations), metres: the centre of the capture
  // volume at 0.9 m, about hip height of a 1.7 m person, so the legs fill the lower half of the image
  // and the trunk the upper.
  Eigen::Vector3d target = Eigen::Vector3d(0.0, 0.0, 0.9);
  // Azimuth of the first camera about +z, measured from +x, radians; the others follow
  // counter-clockwise every 2 pi / num_cameras. Default pi/4: with 4 cameras they stand on the
  // diagonals, so none has a pure side view of a walk along x (one leg hides the other) or a pure
  // frontal one (knee flexion is hard to see).
  double first_azimuth = 0.7853981633974483;
  // Image size in pixels, each side in [16, 8192]. The usual sizes are 640x480 (default) and 1280x1024.
  int image_width = 640;
  int image_height = 480;
  // Vertical field of view, radians, in (0, 2.6) (0.6981 = 40 degrees). fy = fx = (image_height / 2)
  // / tan(vertical_fov / 2): 659 px at 640x480 (horizontal field of view 52 degrees), 1407 px at
  // 1280x1024 (49 degrees): at 640x480 a 5 mm lens on a 1/3" sensor, a common machine-vision
  // combination (1280x1024 keeps the same vertical field of view). From 3.5 m the image spans 2.6 m vertically at the target, so a 1.7 m
  // person standing at the centre fills 2/3 of the image height and the legs (floor to ~0.95 m) about
  // 36%; the feet stay in every image while the subject is within ~0.75 m of the centre.
  double vertical_fov = 0.6981317007977318;
  // Lens distortion of every camera (OpenCV k1 k2 p1 p2 k3). Default: mild barrel distortion of a
  // 5 mm machine-vision lens, k1 = -0.10, k2 = 0.05, p1 = 2e-4, p2 = -1e-4, k3 = 0: pixels at the
  // image corners move ~3% (~12 px at 640x480) inwards; tangential terms from a slightly tilted lens.
  // Validate rejects a distortion that folds back within the image.
  Distortion distortion = {-0.10, 0.05, 2e-4, -1e-4, 0.0};

  // Seeded perturbations, each a normal draw truncated at perturbation_limit standard deviations
  // (so every camera stays within a known bound of the nominal layout). All zero: the exact ring.
  // Camera position, metres, per world axis.
  double position_sigma = 0.02;
  // Orientation, radians, per camera axis (pan, tilt and roll) after looking at the target: 0.5
  // degrees, so the target lands a few pixels off the image centre, as with hand-aimed cameras.
  double angle_sigma = 0.008726646259971648;
  // Focal length, relative (fx and fy together: square pixels).
  double focal_sigma = 0.005;
  // Principal point, as a fraction of the image width (0.006: ~4 px at 640 wide, ~8 px at 1280), per
  // coordinate, around the image centre ((w - 1) / 2, (h - 1) / 2).
  double principal_point_sigma = 0.006;
  // Distortion coefficients, relative to each coefficient (no lens is exactly like its twin).
  double distortion_sigma = 0.05;
  // Truncation of the perturbations, in standard deviations, > 0.
  double perturbation_limit = 3.0;
  // Seed of the perturbations: the same seed gives an identical rig (bit for bit); each camera draws
  // from its own stream (sim/random.h), so adding a camera does not move the others.
  std::uint64_t random_seed = 1;

  // Camera names; empty: "cam1" .. "camN". Otherwise num_cameras unique folder names.
  std::vector<std::string> camera_names;

  // Throws InputError (prefixed by `where`) with Problem()'s message on bad options.
  void Validate(const std::string& where = "RingRigOptions") const;
  // Empty when usable, else "ring rig option '<name>' = <value>: <rule>" for the first bad field
  // (the scenario reader places this text at the field's line in its file).
  std::string Problem() const;
};

// The ring rig of `options`. InputError with Problem()'s message on bad options.
Rig GenerateRingRig(const RingRigOptions& options = {});

// Whether any part of `box` (world frame, metres) is in the camera's image: a point of the box
// projects inside the image, in front of the camera, or the camera is inside the box. Tested on a
// 17 x 17 grid of points per box face and on the rays of a 9 x 9 grid of pixels (so a box that
// covers the whole image counts too); a box whose image is smaller than the grid's spacing and
// falls between its rays can be missed. Points outside the image's field of view (beyond the
// undistorted radius of the image corners) are never counted, so distortion far outside the image
// cannot fold a point back in.
bool CameraSeesBox(const Camera& camera, const Eigen::AlignedBox3d& box);

// Names of the rig's cameras that see nothing of `box` (e.g. the subject's bounding box), in rig
// order, for the warning that names a camera seeing nothing of the subject. Empty when every camera
// sees some of it.
std::vector<std::string> CamerasNotSeeing(const Rig& rig, const Eigen::AlignedBox3d& box);

}  // namespace legtrack
