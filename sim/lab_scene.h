// The pictures of a synthetic session: a procedural lab seen through a calibrated, distorted camera
// (core/camera.h), with the subject drawn into it by the project's rasteriser.
//
// The lab (world frame, z up, floor z = 0, metres): a room of 8 m x 8 m x 3 m centred on the world
// origin. The floor has 0.5 m tiles of slightly different gray (per-tile tone from a hash of the
// tile and the seed), 8 mm dark grout lines and a fine mottled texture (value noise at 3 cm); the
// walls have 1.2 m panels of alternating tone, a dark skirting board, a rail at 1 m and a few seeded
// rectangles per wall (doors, posters, cupboards), brighter towards the ceiling; the ceiling is light
// gray with light panels. Nothing in it is as dark as the suit everywhere, but the skirting, the
// grout and some rectangles are: the background is not separable by a threshold.
// The lab is ray-cast per sample (PixelToRay: the exact distorted camera) with supersample^2
// samples per pixel, once per camera: it does not move.
//
// The subject: its vertices are projected through the same camera (Camera::ProjectPointInCam) and
// rasterised at supersample x the resolution; a sample (i, j) of pixel (x, y) sits at
// (x + (i + 0.5) / s - 0.5, y + (j + 0.5) / s - 0.5), the rasteriser's pixel centres at the fine
// resolution. A pixel's colour is the mean of its samples (body shade or lab), so edges are
// anti-aliased. With an odd s the middle sample is the pixel centre itself: the id buffers and masks
// are those of the middle sample, i.e. of the pixel centre (DESIGN.md pixel convention, the
// rasteriser's coverage rule).
//
// Lighting: the lab is shaded at render time (fixed lights); the body by Lambert + ambient with the
// light above the camera (render/rasterizer.h ShadingOptions, ambient 0.55, diffuse 0.45: a dark suit with slight
// shading). A global gain (ScenarioOptions::scene) multiplies everything per frame.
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
