// The project's one z-buffered triangle rasteriser: every picture of a mesh (tracker silhouettes,
// simulated camera images, pictures for people) goes through Rasterizer::Render.
//
// Camera-agnostic: the caller projects each vertex with its own camera (core/camera.h) and passes
// per-vertex pixel positions and camera-frame depths; edges are straight between the projected
// vertices.
// - Pixels (DESIGN.md, OpenCV): pixel (x, y) has its centre at (x, y) and is covered when its centre
//   is inside the triangle; centres on an edge follow the top-left fill rule, so a mesh tiling a
//   region covers every pixel in it once.
// - Depth: the camera-frame z (not the distance along the ray) of the surface point seen through the
//   pixel centre, perspective-correct.
// - Near plane: a triangle with any vertex at depth <= near, a non-finite vertex or one beyond the
//   guard band of +-kGuardBandPixels is skipped, not clipped (counted in RasterStats); callers clip in
//   3-D before projecting geometry that crosses the near plane.
// - Orientation: a triangle whose outward normal faces the camera has a negative signed area in
//   pixel coordinates (y down, positive focal lengths); culling (off by default) uses that sign.
// - Threads: one Rasterizer is not thread-safe, separate instances are independent; num_threads > 1
//   splits one call into horizontal bands (identical results).
// - Occluding contour: ContourPixel (covered pixels on the boundary, ~0.5 px) or ContourPoint
//   (RasterOptions::subpixel_contour: exact crossings between pixel centres, with surface points).
// - Memory: the buffers are owned and reused; after the first call at a given size and options no
//   call allocates (but for the sub-pixel contour's edge table when the triangle list changes, and
//   the threads of num_threads > 1), and only the previous call's rectangle is cleared.
// Method: docs/METHODS.md#render-the-rasteriser-renderrasterizerh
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
// The method (candidate edges, crossings with the pixel-centre pairs, why not a depth-clipped
// polyline, the straight-edge approximation under distortion and its measured error):
// docs/METHODS.md#render-the-rasteriser-renderrasterizerh.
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
