// The project's one z-buffered triangle rasteriser: every picture of a mesh (tracker silhouettes,
// simulated camera images, pictures for people) goes through Rasterizer::Render.
//
// Camera-agnostic: the caller projects each vertex with its own camera (core/camera.h's distorted
// pinhole for the tracker and the simulator) and passes per-vertex pixel positions and camera-frame
// depths. Triangles are drawn with straight edges between the projected vertices; under lens
// distortion an edge's true image is slightly curved, which is below a pixel for the project's mesh
// resolutions (edges of a few pixels) and mild distortion.
//
// Pixel convention (DESIGN.md, OpenCV): pixel (x, y) has its centre at the image-plane point (x, y).
// A pixel is covered by a triangle when its centre is inside the triangle. Centres exactly on an edge
// follow the top-left fill rule (covered when the edge is a top edge, i.e. horizontal with the
// triangle below it in the y-down image, or a left edge), so that the pixels along an edge shared by
// two triangles are drawn exactly once: a mesh tiling a region covers every pixel in it once.
// Coverage is decided exactly in integer arithmetic on vertices snapped to 1/256 pixel
// (kSubpixelBits); depth and barycentrics are interpolated from the unsnapped vertices in double.
//
// Depth: perspective-correct, i.e. 1/z is interpolated linearly in the image, which is exact for a
// pinhole projection (planar triangles project to planar 1/z); the stored depth is the camera-frame z
// (not the distance along the ray) of the surface point seen through the pixel centre.
//
// Near plane: a triangle with any vertex at depth <= near (or a non-finite vertex, or a vertex beyond
// the guard band of +-kGuardBandPixels) is skipped, not clipped: the rasteriser never sees 3-D
// geometry and cannot project a clipped vertex through the caller's camera. Callers that need
// geometry crossing the near plane clip in 3-D before projecting. Skipped triangles are counted in
// RasterStats.
//
// Orientation: with positive focal lengths, a triangle whose vertices (a, b, c) wind so that
// (b - a) x (c - a) points towards the camera (an outward normal of a closed, outward-oriented mesh
// facing the camera) has a negative signed area in pixel coordinates (y down). Culling (off by default)
// uses that sign.
//
// Threads: one Rasterizer is not thread-safe; separate instances are independent (one per camera on
// its own thread is the simplest way to render several views at once). Within one call, num_threads
// > 1 splits the image into horizontal bands rendered in parallel (identical results).
//
// Occluding contour: two forms. ContourPixel lists the covered pixels on the silhouette boundary
// (pixel accuracy: up to ~0.5 px from the true outline); ContourPoint (RasterOptions::
// subpixel_contour) gives the exact boundary crossings between pixel centres with their surface
// points, for matching to image edges (mean 0.016 px from an independent OpenCV projection and fill
// of the mesh, tests/render/contour_test.cc).
//
// Memory: the buffers are owned by the Rasterizer and reused across calls; after the first call at a
// given size and options no call allocates (the contour vectors keep their capacity; the sub-pixel
// contour's edge table is rebuilt, allocating, when the triangle list changes; num_threads > 1
// starts threads per call, which allocates their stacks), and only the rectangle touched by the
// previous call is cleared back to the background.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <vector>

#include "core/image.h"
#include "core/tri_mesh.h"

namespace legtrack {

inline constexpr int kSubpixelBits = 8;  // coverage uses vertices snapped to 1/256 px
// Vertices must lie within +-kGuardBandPixels of the image origin (keeps the integer edge functions
// inside int64).
inline constexpr double kGuardBandPixels = 1 << 19;

// One triangle mesh as seen by one camera. Views only: nothing is copied, the spans must stay valid
// during Render. Vertex attributes have one entry per vertex, triangle attributes one per triangle.
struct RasterMesh {
  std::span<const Eigen::Vector2d> pixels;      // per vertex: projected position, pixels (see above)
  std::span<const double> depths;               // per vertex: camera-frame z, same units as `near`
  // Vertex indices (a, b, c) and segment id (>= 0) per triangle: a core/tri_mesh.h mesh's triangles
  // (the model's, a posed mesh's) as they are.
  std::span<const MeshTriangle> triangles;
  // Per vertex, in any frame (world, camera, segment): contour points are reported as the
  // barycentric combination of these. Required when RasterOptions::contour is on, else unused.
  std::span<const Eigen::Vector3d> positions;
  // Per vertex unit normals in the camera frame, for shading (Lambert, interpolated per pixel).
  // Empty: every covered pixel is shaded as if its normal faced the light (flat colour).
  std::span<const Eigen::Vector3d> normals_in_cam;
};

enum class CullMode {
  kNone,   // draw both sides (default; meshes need not be consistently oriented)
  kBack,   // skip triangles whose signed pixel area is > 0 (back faces of an outward mesh)
  kFront,  // skip triangles whose signed pixel area is < 0
};
const char* CullModeToString(CullMode mode);
// Throws InputError naming `where` for an unknown name ("none", "back", "front").
CullMode StringToCullMode(const std::string& name, const std::string& where = "cull");

struct ShadingOptions {
  // Direction from the surface towards the light, camera frame (x right, y down, z forward); need
  // not be unit. Default: from above the camera and slightly to its left.
  Eigen::Vector3d light_direction_in_cam{-0.3, -0.5, -1.0};
  double ambient = 0.3;   // [0, 1]: intensity of surfaces facing away from the light
  double diffuse = 0.7;   // [0, 1]: added intensity times max(0, n . l); ambient + diffuse <= ~1
  // Shade both sides: normals pointing away from the camera are flipped first (for open meshes or
  // inconsistent winding). With false the back side gets ambient light only.
  bool two_sided = true;
  // Albedo per segment id (id modulo size); empty uses kDefaultSegmentColours.
  std::vector<Bgr8> segment_colours;
  Bgr8 background = Bgr8::FromRgb(96, 96, 96);  // colour of uncovered pixels unless a background image is given
};
// Eight distinct, moderately saturated colours.
extern const std::vector<Bgr8> kDefaultSegmentColours;

struct RasterOptions {
  // Buffers to fill. Each costs one write per visible fragment (barycentrics three) and a clear of
  // the touched rectangle per call; the tracker needs only triangle_ids + contour (+ mask).
  // ImageF, camera-frame z; +infinity where uncovered. The z-test itself runs on an internal 1/z
  // buffer whenever any z-resolved output is on, so this costs one division per visible fragment.
  bool depth = false;
  bool triangle_ids = true;   // ImageI32, index into RasterMesh::triangles; -1 where uncovered
  bool barycentrics = false;  // ImageF of 3 channels, perspective-correct, see barycentrics()
  bool segment_ids = false;   // ImageI32, segment of the visible triangle; -1 where uncovered
  bool mask = true;           // ImageU8, 255 covered, 0 uncovered (the silhouette)
  bool coverage_count = false;  // ImageU8, fragments per pixel before the depth test (saturates at
                                // 255); for tests and overdraw diagnostics
  bool contour = false;       // the occluding contour list, see ContourPixel (needs mesh positions)
  // The sub-pixel occluding contour, see ContourPoint (needs mesh positions; implies the id buffer).
  // Costs an edge table per triangle list (built when the list differs from the last call's, which
  // a memcmp checks: O(T + V), ~0.1 ms for 5,000 triangles) and per call a pass over the edges and
  // one over the dirty rectangle: about +14% on the tracker's 640x480 silhouette + ids, less than
  // `contour` (+27%; bench/render_bench.cc, instruction counts).
  bool subpixel_contour = false;
  bool shading = false;       // ImageU8 of 3 channels (BGR), Lambert + ambient per ShadingOptions
  // Whether pixels outside the image count as outside the silhouette for the contour. false
  // (default): a silhouette cut by the image border has no contour along the border (those pixels are
  // not on an occluding contour of the surface, and the tracker must not match them).
  bool image_border_is_outside = false;

  // Triangles with a vertex at depth <= near are skipped (see the file comment). Same units as the
  // depths (metres for the project's cameras). > 0.
  double near = 1e-3;
  CullMode cull = CullMode::kNone;
  // Threads within one call: horizontal bands, each band set up every triangle again (cheap
  // rejection outside the band), on the project's pool (core/parallel.h). Worth it for large
  // images or many fragments; for the tracker's views, one Rasterizer per camera on its own thread
  // scales better. 1 = the calling thread only. >= 1.
  int num_threads = 1;
  ShadingOptions shading_options;

  // Throws InputError naming the first bad field: "RasterOptions.<field> = <value>: <rule>".
  void Validate() const;
};

// A pixel of the occluding contour: covered, with at least one 4-neighbour uncovered. Its surface
// point is the one seen through the pixel centre, up to ~0.5 px inside the outline; ContourPoint is
// the sub-pixel form.
struct ContourPixel {
  int x = 0, y = 0;           // pixel indices = pixel-centre coordinates
  int32_t triangle = -1;      // visible triangle at the pixel centre
  int32_t segment = 0;        // its segment id
  // Perspective-correct barycentrics of the pixel centre on `triangle`, in the triangle's vertex
  // order (a, b, c); >= 0, sum 1.
  Eigen::Vector3d barycentric = Eigen::Vector3d::Zero();
  // sum_i barycentric[i] * positions[vertex i]: the surface point seen through the pixel centre, in
  // the frame of RasterMesh::positions.
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  // Which 4-neighbours are outside: bit 0 left (x-1), 1 right (x+1), 2 up (y-1), 3 down (y+1).
  uint8_t outside_neighbours = 0;
};

// A point of the sub-pixel occluding contour: where the silhouette boundary crosses the segment
// between the centres of a covered pixel and its uncovered 4-neighbour (both inside the image).
//
// Method. The silhouette is the union of the drawn triangles' projections (straight edges between
// the projected vertices, as the coverage test uses), so its boundary lies on mesh edges that are
// not interior to that union: edges with one drawn triangle (mesh borders, or a neighbour skipped at
// the near plane, degenerate or culled), or with two drawn triangles on the same side of the edge in
// the image (occluding edges, where the surface folds away from the camera), or with more than two.
// Each such candidate edge is intersected with the rows and columns of pixel centres; at every pair
// of neighbouring centres that the id buffer says is covered / uncovered, among the candidates
// whose drawn triangles lie on the covered side, the crossing nearest to the uncovered centre is
// the boundary point (between it and the uncovered centre nothing is covered, so it is on the
// outline and visible). Crossings up to the snapping tolerance beyond the pair's segment count
// (clamped onto it). Self-occlusion contours inside the silhouette (one leg in front of the other)
// and hidden occluding edges give no points; holes in the silhouette do.
// Every point is exact for the straight-edge triangles to double precision (up to the 1/512 px of
// vertex snapping that decides which centres are covered), one point per boundary pixel pair (about
// one per pixel of contour length), and agrees with the mask by construction.
//
// Why not a polyline of the occluding edges clipped to visibility by the depth buffer: an occluding
// edge has exactly the depth of the surface it bounds, so the depth test is a tie along the whole
// silhouette, and clipping at a pixel-resolution buffer puts the ends back at pixel accuracy where
// one part occludes another; hidden occluding edges also outnumber the visible ones on a posed
// body. Testing against the id buffer at the pixel-centre pairs needs no depth and no tie-breaking.
//
// Straight-edge approximation: under lens distortion the image of a 3-D edge is slightly curved;
// the contour (like the mask) uses the chord between the projected vertices. The chord's sagitta is
// about L^2 / 8 times the curvature of the distorted line. tests/render/contour_test.cc measures it
// as the distance from `pixel` to the true projection of `point` through the camera (640x480, about
// 30 px of distortion at the corners): at most 0.003 px on a 5,120-triangle sphere (edges ~5 px),
// 0.006 px on the generated leg model, 0.04 px on a 320-triangle sphere (edges ~20 px), but 0.6-1.6
// px for random triangles with edges up to ~100 px: the approximation needs the short edges of a
// tessellated surface. Against OpenCV's fill of the mesh with curved edges the mean distance is
// unchanged (0.016 px).
//
// Image border: pairs need both centres inside the image, so a silhouette cut by the border has no
// points along it (whatever RasterOptions::image_border_is_outside says).
//
// Cost: see RasterOptions::subpixel_contour. For the tracker's 640x480 view of a 5,000-triangle
// mesh about 800-1,400 points.
struct ContourPoint {
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();   // boundary point, image coordinates (px)
  // Unit normal of the projected edge in the image, pointing out of the silhouette (to the
  // uncovered side).
  Eigen::Vector2d normal = Eigen::Vector2d::Zero();
  int x = 0, y = 0;           // the covered pixel of the pair
  // Which 4-neighbour of (x, y) is the uncovered one: 0 left (x-1), 1 right (x+1), 2 up (y-1),
  // 3 down (y+1) (the bit numbers of ContourPixel::outside_neighbours).
  uint8_t outside_neighbour = 0;
  // The mesh edge the point lies on (vertex indices; RasterMesh::pixels[vertex_a] is its start) and
  // the point's 3-D parameter on it: point = (1 - t) X_a + t X_b for the vertex positions X. t is the
  // perspective-correct parameter of the image point on the chord (exact for a pinhole).
  int32_t vertex_a = -1, vertex_b = -1;
  double edge_parameter = 0.0;
  // A drawn triangle of that edge: the one visible at (x, y) if it is one of them, else a front-facing
  // one (negative signed area, see the orientation note above), else the first. The point is on
  // all of them; barycentric is in this triangle's vertex order (one coordinate 0).
  int32_t triangle = -1;
  int32_t segment = 0;        // its segment id
  Eigen::Vector3d barycentric = Eigen::Vector3d::Zero();
  // sum_i barycentric[i] * positions[vertex i] (frame of RasterMesh::positions).
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
};

struct RasterStats {
  int num_triangles = 0;          // triangles given
  int num_drawn = 0;              // triangles that covered at least one pixel centre
  int num_skipped_near = 0;       // a vertex at depth <= near or not finite
  int num_skipped_guard_band = 0; // a vertex beyond kGuardBandPixels
  int num_degenerate = 0;         // zero area after snapping
  int num_culled = 0;             // removed by CullMode
  int64_t num_fragments = 0;      // covered pixel centres before the depth test
  int num_covered_pixels = 0;     // pixels covered after the call (mask area)
  // Sub-pixel contour only: candidate edges (see ContourPoint) of this call, boundary pixel pairs
  // (covered / uncovered 4-neighbours inside the image), and the pairs no candidate edge crossed
  // (left without a point; expected 0 (0 in every test scene), conceivable only where snapping
  // moved a vertex across the tolerance).
  int num_contour_edges = 0;
  int num_boundary_pairs = 0;
  int num_unresolved_pairs = 0;
  // Rectangle of pixels that may differ from the background, [x0, x1) x [y0, y1); empty if x0 >= x1.
  int dirty_x0 = 0, dirty_y0 = 0, dirty_x1 = 0, dirty_y1 = 0;
};

class Rasterizer {
 public:
  // Throws InputError (options.Validate()) for bad options.
  explicit Rasterizer(const RasterOptions& options = {});

  // Changes the options; the next Render clears every buffer in full.
  void SetOptions(const RasterOptions& options);
  const RasterOptions& options() const { return options_; }

  // Rasterises `mesh` into a width x height image and returns the call's statistics (valid until the
  // next call). `background`, if given, must be width x height x 3 (BGR) and is copied into the shaded
  // image (only with options.shading) instead of ShadingOptions::background.
  // Throws InputError when the spans' sizes disagree, a vertex index is out of range, a segment id is
  // negative, or positions are missing while the contour is requested.
  const RasterStats& Render(const RasterMesh& mesh, int width, int height,
                            const ImageU8* background = nullptr);

  // Buffers of the last call, each width x height (see RasterOptions for contents). A buffer is
  // filled when its option is on or when another requested output needs it internally (ids for the
  // contour; ids and barycentrics for shading); otherwise it is empty (0 x 0).
  const ImageF& depth() const { return depth_; }
  const ImageI32& triangle_ids() const { return triangle_ids_; }
  // Per pixel the 3 channels (b_a, b_b, b_c) on the visible triangle's vertices (a, b, c): the surface
  // point is sum_i b_i X_i for the 3-D vertex positions X_i (any frame). Zero where uncovered.
  // Eigen::Map<const Eigen::Vector3f>(barycentrics().Pixel(x, y)) reads one as a vector.
  const ImageF& barycentrics() const { return barycentrics_; }
  const ImageI32& segment_ids() const { return segment_ids_; }
  const ImageU8& mask() const { return mask_; }
  const ImageU8& coverage_count() const { return coverage_count_; }
  const ImageU8& shaded() const { return shaded_; }  // 3 channels, BGR
  // Contour pixels in raster order (row by row, left to right).
  const std::vector<ContourPixel>& contour() const { return contour_; }
  // Sub-pixel contour points (options.subpixel_contour), ordered by covered pixel in raster order,
  // then by outside_neighbour.
  const std::vector<ContourPoint>& subpixel_contour() const { return subpixel_contour_; }
  const RasterStats& stats() const { return stats_; }

 private:
  struct Band {
    int y0 = 0, y1 = 0;
    RasterStats stats;
    int dirty_x0 = 0, dirty_y0 = 0, dirty_x1 = 0, dirty_y1 = 0;
    std::vector<uint8_t> drawn;  // per triangle, multi-band calls only (a triangle spans bands)
  };
  void PrepareBuffers(int width, int height);
  void RasterizeBand(const RasterMesh& mesh, int y0, int y1, bool count_stats, Band* band);
  void ExtractContour(const RasterMesh& mesh);
  void UpdateEdgeTable(const RasterMesh& mesh);
  void ExtractSubpixelContour(const RasterMesh& mesh);
  void Shade(const RasterMesh& mesh, const ImageU8* background);

  RasterOptions options_;
  bool needs_zbuffer_ = false, needs_ids_ = false, needs_bary_ = false, needs_segments_ = false;
  bool needs_mask_ = false;
  bool full_clear_ = true;  // options changed since the last call
  int width_ = -1, height_ = -1;  // size of the last call
  bool shaded_has_image_ = false;  // shaded_ holds a background image outside the dirty rectangle
  std::vector<Band> bands_;  // num_threads > 1 only; reused

  // Snapped vertices of the current call (reused across calls; see the file comment on memory).
  std::vector<int64_t> fixed_xy_;    // 2 per vertex, units of 2^-kSubpixelBits px
  std::vector<uint8_t> vertex_ok_;   // depth > near, finite, inside the guard band
  std::vector<double> inverse_depths_;  // 1 / depth

  ImageF inverse_depth_;  // the z-buffer: 1 / z, 0 where uncovered
  ImageF depth_;
  ImageI32 triangle_ids_;
  ImageF barycentrics_;  // 3 channels
  ImageI32 segment_ids_;
  ImageU8 mask_;
  ImageU8 coverage_count_;
  ImageU8 shaded_;  // 3 channels
  std::vector<ContourPixel> contour_;
  std::vector<ContourPoint> subpixel_contour_;
  RasterStats stats_;

  // Edge table of the last triangle list (sub-pixel contour): a copy of the list to detect a change,
  // and per undirected edge its vertices, its first two triangles and their opposite vertices.
  struct MeshEdge {
    int32_t a = 0, b = 0;            // vertex indices, a < b
    int32_t triangles[2] = {-1, -1};
    int32_t opposite[2] = {-1, -1};  // the third vertex of each of those triangles
    int32_t count = 0;               // triangles sharing the edge
  };
  std::vector<MeshTriangle> edge_table_triangles_;
  std::vector<MeshEdge> edges_;
  // Per triangle: 0 not drawn (vertex, area or cull test failed), 1 / 2 drawn with positive /
  // negative signed area (front-facing).
  std::vector<uint8_t> triangle_drawn_;
  struct Crossing {
    uint64_t key = 0;       // (covered pixel index) * 4 + outside_neighbour
    double distance = 0.0;  // signed, from the uncovered centre towards the covered one, px
    double u = 0.0;         // 2-D parameter on the edge chord
    Eigen::Vector2d pixel = Eigen::Vector2d::Zero();
    int32_t edge = -1;
  };
  std::vector<Crossing> crossings_;
};

// Perspective-correct barycentrics (vertex order a, b, c) of the image point `pixel` on the triangle
// with projected vertices pa, pb, pc and depths za, zb, zc; clamped to the triangle (>= 0, sum 1).
// Returns false for a degenerate (zero-area) projection. This is the interpolation Render uses.
bool PerspectiveBarycentric(const Eigen::Vector2d& pa, const Eigen::Vector2d& pb, const Eigen::Vector2d& pc,
                            double za, double zb, double zc, const Eigen::Vector2d& pixel,
                            Eigen::Vector3d* barycentric);

}  // namespace legtrack
