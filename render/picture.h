// Shaded pictures of meshes for people (the model tool's walking-cycle strips, README figures): a
// simple look-at pinhole view without distortion, the project's rasteriser, supersampling, and tiling
// of several pictures into one.
//
// The view's projection is a tiny internal pinhole (x_cam = R (X_world - eye); u = f x/z + cx with
// cx = (width - 1) / 2, the pixel-centre convention of DESIGN.md); it carries no calibration and is
// not core/camera.h. Pictures through a calibrated camera are the simulator's job.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "core/rigid.h"
#include "core/image.h"
#include "render/mesh.h"
#include "render/rasterizer.h"

namespace legtrack {

struct LookAtView {
  Eigen::Vector3d eye{3.0, -3.0, 1.5};    // camera centre, world, metres
  Eigen::Vector3d target{0.0, 0.0, 0.9};  // point at the image centre, world, metres
  Eigen::Vector3d up{0.0, 0.0, 1.0};      // world direction that appears up (DESIGN.md world: z up)
  double vertical_fov = 0.7;              // full vertical field of view, radians, in (0, pi)
  int width = 640;                        // picture size, pixels
  int height = 480;

  // cam_from_world of the view: camera z towards the target, y down along -up. Throws InputError when
  // eye == target or up is parallel to the viewing direction.
  Rigid3d CamFromWorld() const;
  // Focal length in pixels: (height / 2) / tan(vertical_fov / 2).
  double FocalLength() const;
};

// A view looking along `direction_in_world` (from the eye towards the meshes) at the centre of the
// meshes' bounding box, backed off so that the bounding sphere fills `fill` (0, 1] of the smaller
// image side. Front view of a subject walking along +x: direction (-1, 0, 0)... any direction works.
LookAtView FramingView(const std::vector<TriMesh>& meshes, const Eigen::Vector3d& direction_in_world, int width,
                       int height, double fill = 0.9, const Eigen::Vector3d& up = Eigen::Vector3d::UnitZ(),
                       double vertical_fov = 0.7);

struct PictureOptions {
  ShadingOptions shading;  // light in the camera frame, segment colours, background colour
  // Render at supersample x the size and average supersample^2 samples per pixel (anti-aliased edges).
  // 1 = off; cost grows with its square. In [1, 8].
  int supersample = 2;
  // Smooth shading from area-weighted vertex normals (true) or flat shading per triangle (false).
  bool smooth_normals = true;
  double near = 0.01;  // metres; triangles closer to the eye are skipped (see render/rasterizer.h)

  // Throws InputError "PictureOptions.<field> = <value>: <rule>" for supersample or near out of range
  // (the shading: RasterOptions::Validate). RenderPicture calls it.
  void Validate() const;
};

// Shaded picture of `meshes` (vertices in world, metres) seen from `view`; every mesh keeps its
// segment ids, which pick colours from options.shading.segment_colours. Allocates per call: for
// pictures, not for per-frame loops (those use a Rasterizer directly). 3 channels (BGR).
ImageU8 RenderPicture(const std::vector<TriMesh>& meshes, const LookAtView& view,
                      const PictureOptions& options = {});

// Tiles pictures row by row, `columns` per row, with `gap` pixels of `gap_colour` between and around
// them. Pictures of different sizes are placed in cells of the largest width and height, top-left
// aligned. Every picture has 3 channels (BGR), as the result. columns >= 1; an empty list gives an
// empty image.
ImageU8 TileImages(const std::vector<ImageU8>& pictures, int columns, int gap = 4,
                   Bgr8 gap_colour = Bgr8::FromRgb(255, 255, 255));

}  // namespace legtrack
