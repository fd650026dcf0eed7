// Exact images of textured planes through the distorted camera of core/camera.h: the sibling of the
// triangle rasteriser (render/rasterizer.h) for scenes made of flat printed targets (the AprilTag
// calibration cube, tag boards), an infinite floor and a background. Ray casting, not rasterising:
// every sub-sample's ray comes from the camera's exact undistortion, so straight 3-D edges appear with
// the lens model's true curvature and calibration can be tested against ground truth.
//
// Conventions (DESIGN.md):
// - Frames and units: quad corners in the world frame, metres; cam_from_world maps world to camera
//   (X_cam = R X_world + t). The floor is the world plane z = 0 (DESIGN.md's floor frame, z up).
// - Pixels: OpenCV's convention, pixel (x, y) has its centre at the image point (x, y) and covers
//   [x - 0.5, x + 0.5] x [y - 0.5, y + 0.5].
// - Textures: the same convention in texture space. Texel (i, j) (column i, row j, row 0 first in
//   memory) has its centre at texture coordinates (i, j) and covers [i - 0.5, i + 0.5] x
//   [j - 0.5, j + 0.5]. A quad's corners 0, 1, 2, 3 map, in this order, to the texture's OUTER corners
//   (-0.5, -0.5), (w - 0.5, -0.5), (w - 0.5, h - 0.5), (-0.5, h - 0.5): corner 0 is the outer corner of
//   the first texel in memory, corner 1 the end of that row, corner 3 the start of the last row. For a
//   parallelogram the map is affine; for a general convex planar quad it is the plane homography that
//   takes the texture rectangle to the quad (so texels are where a printed rectangle seen under that
//   projective map would put them). Texture values are intensities, 0 black .. 255 white.
//
// Image formation, per output pixel: N x N stratified sub-samples (samples_per_axis), each ray from
// the camera's exact undistortion (a CameraRayTable, core/camera_rays.h); each sub-sample integrates
// the piecewise-constant print exactly over its footprint (area-weighted, so texel edges and quad
// outlines are anti-aliased), the quads and the floor are composited front to back (coplanar: the
// later quad in front, every quad in front of the floor) over the background; then optional blur,
// lighting, gamma, noise and rounding to 8 bits (TexturedRenderOptions).
// Method: docs/METHODS.md#render-textured-planes-rendertextured_sceneh
//
// Threads: rows in parallel (num_threads); the output does not depend on the thread count (every row,
// and every pixel's noise, is computed the same way by whichever thread takes it).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/camera_rays.h"
#include "core/rigid.h"
#include "core/image.h"

namespace legtrack {

// Footprints touching more texels than this (in their bounding box) are not integrated exactly (see
// the image formation's step 2, docs/METHODS.md). 16 texels (4 x 4) is far beyond the footprint of a sub-sample on any tag
// in a calibration view (there a texel spans several pixels); beyond it the texture is minified by
// more than 4 N per pixel, where the image is aliased whatever the filter, and exact clipping
// against every texel would only cost time (the floor near the horizon).
inline constexpr int kMaxFootprintTexels = 16;

// A planar textured quadrilateral: 4 corners in the world frame (metres), in order around the quad
// (convex, planar; see ValidateTexturedScene), and its texture (texture convention in the file
// comment). Either side of the quad is visible; seen from the back the texture appears mirrored.
struct TexturedQuad {
  std::array<Eigen::Vector3d, 4> corners_in_world;
  ImageU8 texture;
};

// The infinite floor plane z = 0 of the world, tiled with a texture: world point (X, Y, 0) has
// texture coordinates (X / texel_size - 0.5, Y / texel_size - 0.5) modulo the texture size, i.e.
// texel (0, 0) covers [0, texel_size] x [0, texel_size]. Visible from both sides.
struct FloorOptions {
  bool enabled = true;
  // The tile; empty: a 2 x 2 checkerboard of checker_dark and checker_light (MakeCheckerTexture).
  ImageU8 texture;
  double texel_size = 0.5;  // metres per texel, > 0 (default: 0.5 m checker squares)
  uint8_t checker_dark = 70;
  uint8_t checker_light = 130;

  // When enabled: throws InputError "FloorOptions.<field> = <value>: <rule>" for a texel_size that is
  // not finite and > 0, or a texture whose size does not match its data.
  void Validate() const;
};

// Rays that hit nothing: a vertical gradient over the world elevation of the ray (the sine of its
// angle above the floor plane, world z). sin(el) in [0, 1] blends horizon -> zenith, sin(el) in
// [-1, 0] blends horizon -> nadir. Set all three equal for a constant background. Intensities [0, 1].
struct BackgroundOptions {
  double zenith = 0.80;
  double horizon = 0.60;
  double nadir = 0.40;

  // Intensity for a unit world direction.
  double Intensity(const Eigen::Vector3d& direction_in_world) const;
  // Throws InputError "BackgroundOptions.<field> = <value>: <rule>" for an intensity outside [0, 1].
  void Validate() const;
};

struct TexturedScene {
  std::vector<TexturedQuad> quads;  // later quads are in front of earlier coplanar ones (decals)
  FloorOptions floor;
  BackgroundOptions background;
};

struct TexturedRenderOptions {
  // N: the N x N stratified sub-samples per pixel (image formation, step 1). Range [1, 16]. The exact
  // footprint filtering makes straight edges exact already at N = 1; N handles what a per-sub-sample
  // parallelogram cannot: occlusion boundaries between non-coplanar surfaces, the horizon, strongly
  // minified texture. Cost and ray-table memory grow as N^2.
  int samples_per_axis = kDefaultSamplesPerAxis;
  // Hits with camera depth z <= near (metres) are ignored. > 0.
  double near = 1e-3;
  // Two hits along one ray are coplanar when |z_a - z_b| <= coplanar_tolerance * max(z_a, z_b)
  // (image formation, step 3). Range [0, 1e-3]; 1e-9 is far above rounding (1e-15) and far below a
  // printed sheet's thickness at lab distances.
  double coplanar_tolerance = 1e-9;
  // A quad is rejected as non-planar when a corner lies farther than planarity_tolerance times its
  // longest diagonal from the quad's plane (normal: the cross product of the diagonals; through the
  // corners' centroid). Range [0, 0.1].
  double planarity_tolerance = 1e-9;
  // Gaussian point-spread function of the optics, standard deviation in pixels, applied to the
  // radiance; 0 = none (pure pixel-area sampling). Range [0, 10]. A real lens blurs by ~0.5-1 px.
  double blur_sigma = 0.0;
  // Lighting on the radiance L in [0, 1]: I = gain * L + offset, clamped to [0, 1]. gain >= 0.
  double gain = 1.0;
  double offset = 0.0;
  // Gamma encoding: output = I^(1 / gamma). 1 = linear. Range (0, 10].
  double gamma = 1.0;
  // Standard deviation of additive Gaussian sensor noise in output gray levels (0..255 units),
  // added after gamma and before rounding. 0 = none. >= 0.
  double noise_sigma = 0.0;
  // Seed of the noise: the same seed gives the same image; each pixel's noise is drawn from a
  // counter-based generator keyed by (random_seed, pixel index), so it does not depend on threads.
  uint64_t random_seed = 0;
  // Uniform-pixel shortcut: a pixel whose whole footprint sees, in front of everything else there,
  // one plane with a single texel value (the inside of a face, of a tag's black border, of a floor
  // square) gets that value without casting its N^2 sub-samples. The shortcut is conservative (the
  // footprint is bounded by its corners with a 1% margin, see textured_scene.cc), so the image is
  // the same as without it; false casts every sub-sample (for tests and timing).
  bool pixel_fast_path = true;
  // Threads for the rows of one image (and of a ray table built by the render call). 1 = the
  // calling thread only; threads are started per call (~20-50 us each). >= 1.
  int num_threads = 1;

  // Throws InputError "TexturedRenderOptions.<field> = <value>: <rule>" for the first invalid field.
  // The render calls call it.
  void Validate() const;
};

struct TexturedRenderStats {
  int64_t num_samples = 0;          // sub-samples cast (width * height * N^2)
  int64_t num_invalid_samples = 0;  // sub-samples whose undistortion failed (no ray; left out)
  int64_t num_exact_footprints = 0; // footprints integrated by clipping (edges of the print)
  int64_t num_fallback_footprints = 0;  // footprints beyond kMaxFootprintTexels
  int num_quads_visible = 0;        // quads whose image bounding box meets the image
  int64_t num_uniform_pixels = 0;   // pixels taken by the uniform-pixel shortcut (pixel_fast_path)
};

// Throws InputError naming the quad index and the problem for: a corner that is not finite; an
// empty texture; corners that are not planar (options.planarity_tolerance); a degenerate or
// non-convex (or self-intersecting) quad. Also checks the floor and the background (their Validate).
void ValidateTexturedScene(const TexturedScene& scene, const TexturedRenderOptions& options = {});

// Renders `scene` seen by `camera` (its intrinsics and cam_from_world) into an 8-bit image of the
// camera's size (file comment for the image formation). Builds a CameraRayTable for this call
// only: when rendering several images with one camera's intrinsics, build the table once and use
// the overload below. Throws InputError for invalid options, camera or scene.
ImageU8 RenderTexturedScene(const Camera& camera, const TexturedScene& scene,
                            const TexturedRenderOptions& options = {}, TexturedRenderStats* stats = nullptr);
// As above with a cached ray table, for the camera pose cam_from_world. options.samples_per_axis must
// equal rays.samples_per_axis() (InputError otherwise).
ImageU8 RenderTexturedScene(const CameraRayTable& rays, const Rigid3d& cam_from_world,
                            const TexturedScene& scene, const TexturedRenderOptions& options = {},
                            TexturedRenderStats* stats = nullptr);
// The radiance before lighting, gamma, noise and quantisation (step 4; blur_sigma is applied): the
// exact area-weighted mean intensity per pixel in [0, 1]. For tests and for callers that add their
// own sensor model.
ImageF RenderTexturedSceneRadiance(const CameraRayTable& rays, const Rigid3d& cam_from_world,
                                   const TexturedScene& scene, const TexturedRenderOptions& options = {},
                                   TexturedRenderStats* stats = nullptr);

// A 2 x 2 checkerboard tile: texels (0, 0) and (1, 1) dark, the others light.
ImageU8 MakeCheckerTexture(uint8_t dark, uint8_t light);

// ---------------------------------------------------------------------------------------------------
// Tag targets (the calibration cube, boards): faces and tags as TexturedQuads.

// A tag on a target: its id and its 4 corners in the target frame (metres), in the order the AprilTag
// library returns det->p[0..3] (DESIGN.md target YAML). In the library's tag coordinates (x along the
// bit image's columns, y along its rows, both in [-1, 1] over the black border's outer edge) these are
// (-1, +1), (+1, +1), (+1, -1), (-1, -1): bottom-left, bottom-right, top-right, top-left of the
// printed bit image (row 0 at the top), counter-clockwise as seen in an image (y down).
struct TexturedTag {
  int id = 0;
  std::array<Eigen::Vector3d, 4> corners_in_target;
};

// The printed bits of one tag: a square image of total_width x total_width texels, 0 black and 255
// white, row 0 at the top as printed (as the AprilTag library's apriltag_to_image draws it). The
// corners of TexturedTag span the centred sub-square of width_at_border texels (the outer edge of the
// black border, the library's family->width_at_border); texels outside it (the white ring of
// tag36h11, the outer data bits of tagStandard41h12) extend the tag's quad beyond its corners.
struct TagBitImage {
  ImageU8 texels;
  int width_at_border = 0;  // 0: the whole image (the corners are the image's outer corners)
};

// A face of a target in the target frame (4 corners, convex, planar, any winding) painted `gray`.
struct TexturedFace {
  std::array<Eigen::Vector3d, 4> corners_in_target;
  uint8_t gray = 255;
};

// The 6 faces of the cube [min_corner, min_corner + edge_length]^3 (target frame, metres), each
// wound counter-clockwise when seen from outside. edge_length > 0.
std::vector<TexturedFace> AxisAlignedCubeFaces(const Eigen::Vector3d& min_corner, double edge_length,
                                             uint8_t gray = 255);

// The quads of a tag target posed at world_from_target: first one quad per face (a 1 x 1 texture of
// its gray), then one quad per tag (tags[k] printed with images[k]), so that each tag, coplanar with
// its face, is drawn on top of it (decals: TexturedScene's coplanar rule). A tag's quad is its corners
// extended to the whole bit image by the tag plane's homography (exact for a square tag, and for any
// tag whose corners are a projective image of the border square). Throws InputError (naming the tag
// index and id) when the sizes of tags and images differ, a bit image is empty or not square,
// width_at_border is outside [1, total_width] or has a parity different from total_width (the border
// square must be centred on texel edges), or a tag's corners are degenerate.
std::vector<TexturedQuad> MakeTagTargetQuads(std::span<const TexturedFace> faces, std::span<const TexturedTag> tags,
                                             std::span<const TagBitImage> images,
                                             const Rigid3d& world_from_target);

}  // namespace legtrack
