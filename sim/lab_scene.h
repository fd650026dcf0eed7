// The pictures of a synthetic session: a procedural lab seen through a calibrated, distorted camera
// (core/camera.h), with the subject drawn into it by the project's rasteriser.
//
// The id buffers and masks are those of the pixel centre (an odd supersample puts a sample there).
// The lab (room, floor tiles, walls), how the subject is sampled and anti-aliased, and the lighting:
// docs/METHODS.md#sim-the-lab-and-the-subjects-pictures-simlab_sceneh.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "core/camera.h"
#include "core/image.h"
#include "render/rasterizer.h"
#include "sim/body.h"

namespace legtrack {

// The lab as `camera` sees it: per pixel the mean of supersample^2 rays (supersample >= 1).
// `seed` varies the tile tones and the wall rectangles (the same seed gives the same lab from every
// camera: it is one room). Image of the camera's size, 3 float channels: the linear intensities
// (r, g, b) on the 0..255 scale, not yet rounded (Eigen::Map<const Eigen::Vector3f>(image.Pixel(x, y))).
ImageF RenderLabBackground(const Camera& camera, int supersample, std::uint64_t seed);

// One rendered view of the subject in the lab, before the disturbances.
struct RenderedView {
  ImageU8 image;         // BGR: lab + subject, lit with the frame's gain, rounded
  ImageU8 background;    // BGR: the lab alone, same gain (dropout draws the person away with it)
  ImageU8 coverage;      // samples covered by the subject per pixel, scaled to 0..255 (soft mask)
  ImageU8 leg_mask;      // 255 where the pixel centre sees a leg-model triangle, else 0
  ImageU8 body_mask;     // 255 where the pixel centre sees any subject triangle (legs, trunk, arms)
  ImageI32 triangle_ids; // SubjectBody triangle id at the pixel centre, -1 background
  ImageI32 segment_ids;  // SubjectBody segment id at the pixel centre, -1 background
};

// Renders views of one SubjectBody; one instance per thread (it owns a Rasterizer and buffers).
class ViewRenderer {
 public:
  // supersample odd in [1, 7].
  ViewRenderer(const SubjectBody& body, int supersample);

  // `vertices_in_world`: SubjectBody::Pose output; `background`: RenderLabBackground for this camera
  // (uncovered samples take its pixel's value); `gain`: global lighting factor (> 0).
  void Render(const Camera& camera, const std::vector<Eigen::Vector3d>& vertices_in_world, const ImageF& background,
              double gain, RenderedView* view);

 private:
  const SubjectBody& body_;
  int supersample_;
  Rasterizer rasterizer_;
  std::vector<Eigen::Vector2d> pixels_;
  std::vector<double> depths_;
  std::vector<Eigen::Vector3d> normals_world_, normals_cam_;
};

}  // namespace legtrack
