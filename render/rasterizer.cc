#include "render/rasterizer.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <sstream>
#include <type_traits>

#include "core/enum_names.h"
#include "core/error.h"
#include "core/parallel.h"

namespace legtrack {
namespace {

constexpr int64_t kOne = int64_t{1} << kSubpixelBits;  // one pixel in fixed-point units
constexpr float kInfinity = std::numeric_limits<float>::infinity();

// Vertex classification of the per-call pre-pass.
enum VertexStatus : uint8_t { kVertexOk = 0, kVertexNear = 1, kVertexGuardBand = 2 };

// ceil(a / 2^kSubpixelBits) and floor(...) for signed a (C++20: >> on negatives is arithmetic).
inline int64_t CeilToPixel(int64_t a) { return (a + kOne - 1) >> kSubpixelBits; }
inline int64_t FloorToPixel(int64_t a) { return a >> kSubpixelBits; }

// Screen-space interpolation planes of one triangle: lambda_1, lambda_2 as linear functions of the
// offset (dx, dy) from vertex 0, and the vertices' inverse depths. Shared by Render's inner loop and
// PerspectiveBarycentric so that both give the same numbers.
struct Planes {
  double x0 = 0, y0 = 0;
  double e1x = 0, e1y = 0, e2x = 0, e2y = 0;  // p1 - p0, p2 - p0
  double a1 = 0, b1 = 0, a2 = 0, b2 = 0;      // lambda_k = a_k dx + b_k dy
  double iz0 = 0, iz1 = 0, iz2 = 0;

  // iz_k = 1 / z_k, the vertices' inverse depths.
  bool Set(const Eigen::Vector2d& p0, const Eigen::Vector2d& p1, const Eigen::Vector2d& p2, double iz_0,
           double iz_1, double iz_2) {
    e1x = p1.x() - p0.x(), e1y = p1.y() - p0.y();
    e2x = p2.x() - p0.x(), e2y = p2.y() - p0.y();
    const double d = e1x * e2y - e2x * e1y;
    if (!(d != 0.0) || !std::isfinite(d)) return false;
    const double inv_d = 1.0 / d;
    x0 = p0.x();
    y0 = p0.y();
    a1 = e2y * inv_d;
    b1 = -e2x * inv_d;
    a2 = -e1y * inv_d;
    b2 = e1x * inv_d;
    iz0 = iz_0;
    iz1 = iz_1;
    iz2 = iz_2;
    return true;
  }

  // Screen-space (lambda_1, lambda_2) of the point of the triangle nearest to offset (dx, dy): a
  // covered centre can lie up to 1/512 px outside the unsnapped triangle, and extrapolating there
  // would move depth a long way on triangles seen edge-on (the silhouette's). Rare: edges only.
  void NearestInside(double dx, double dy, double* l1, double* l2) const {
    double best = std::numeric_limits<double>::infinity();
    // Edges as (start, direction) in offsets from p0, with lambda_1, lambda_2 at start and end.
    const double sx[3] = {0.0, e1x, e2x}, sy[3] = {0.0, e1y, e2y};
    const double ex[3] = {e1x, e2x, 0.0}, ey[3] = {e1y, e2y, 0.0};
    const double l1s[3] = {0, 1, 0}, l2s[3] = {0, 0, 1}, l1e[3] = {1, 0, 0}, l2e[3] = {0, 1, 0};
    for (int k = 0; k < 3; ++k) {
      const double ux = ex[k] - sx[k], uy = ey[k] - sy[k];
      const double len2 = ux * ux + uy * uy;
      const double t = len2 > 0.0 ? std::clamp(((dx - sx[k]) * ux + (dy - sy[k]) * uy) / len2, 0.0, 1.0) : 0.0;
      const double qx = sx[k] + t * ux - dx, qy = sy[k] + t * uy - dy;
      const double dist2 = qx * qx + qy * qy;
      if (dist2 < best) {
        best = dist2;
        *l1 = (1.0 - t) * l1s[k] + t * l1e[k];
        *l2 = (1.0 - t) * l2s[k] + t * l2e[k];
      }
    }
  }

  // Perspective-correct weights q_k = lambda_k / z_k at image point (x, y), taken at the nearest
  // point of the triangle when (x, y) lies outside it; returns sum q_k = 1 / z.
  double Evaluate(double x, double y, double* q0, double* q1, double* q2) const {
    const double dx = x - x0, dy = y - y0;
    double l1 = a1 * dx + b1 * dy;
    double l2 = a2 * dx + b2 * dy;
    if (l1 < 0.0 || l2 < 0.0 || l1 + l2 > 1.0) NearestInside(dx, dy, &l1, &l2);
    *q0 = (1.0 - l1 - l2) * iz0;
    *q1 = l1 * iz1;
    *q2 = l2 * iz2;
    return *q0 + *q1 + *q2;
  }
};

// One directed edge a -> b of a positively oriented triangle (interior on E > 0) in fixed point.
struct Edge {
  int64_t step_x = 0, step_y = 0;  // change of E per pixel in x and in y
  int64_t value = 0;               // E at the first pixel of the bounding box, minus the fill bias

  void Set(int64_t ax, int64_t ay, int64_t bx, int64_t by, int64_t px, int64_t py) {
    const int64_t dx = bx - ax, dy = by - ay;
    // E(p) = dx (p_y - a_y) - dy (p_x - a_x) > 0 inside. A top edge (dy == 0, dx > 0: interior below
    // it, y down) or a left edge (dy < 0: interior to its right) owns the centres lying on it; other
    // edges do not, which is E - 1 >= 0 in integers.
    const bool top_left = dy < 0 || (dy == 0 && dx > 0);
    step_x = -dy * kOne;
    step_y = dx * kOne;
    value = dx * (py - ay) - dy * (px - ax) - (top_left ? 0 : 1);
  }
};

// Sets every channel of the pixels x0 <= x < x1, y0 <= y < y1 to `value`.
template <typename T>
void ClearRect(int x0, int y0, int x1, int y1, Image<T>& image, std::type_identity_t<T> value) {
  for (int y = y0; y < y1; ++y) std::fill(image.Pixel(x0, y), image.Pixel(x1, y), value);
}

void ClearRectBgr(int x0, int y0, int x1, int y1, ImageU8& image, const Bgr8& colour) {
  for (int y = y0; y < y1; ++y) {
    for (int x = x0; x < x1; ++x) image.SetBgr(x, y, colour);
  }
}

}  // namespace

const std::vector<Bgr8> kDefaultSegmentColours = {
    Bgr8::FromRgb(214, 140, 92),  Bgr8::FromRgb(92, 150, 214),  Bgr8::FromRgb(120, 190, 110),
    Bgr8::FromRgb(210, 190, 90),  Bgr8::FromRgb(170, 110, 200), Bgr8::FromRgb(90, 190, 190),
    Bgr8::FromRgb(220, 110, 130), Bgr8::FromRgb(160, 160, 160),
};

namespace {

constexpr EnumName<CullMode> kCullModeNames[] = {
    {CullMode::kNone, "none"},
    {CullMode::kBack, "back"},
    {CullMode::kFront, "front"},
};

}  // namespace

const char* CullModeToString(CullMode mode) { return EnumToName(kCullModeNames, mode); }

CullMode StringToCullMode(const std::string& name, const std::string& where) {
  return EnumFromName(kCullModeNames, name, where, "cull mode");
}

void RasterOptions::Validate() const {
  auto fail = [](const char* field, const auto& value, const char* rule) {
    std::ostringstream where;
    where << "RasterOptions." << field << " = " << value;
    ThrowInputError(where.str(), rule);
  };
  if (!(near > 0.0) || !std::isfinite(near)) fail("near", near, "must be a finite depth > 0");
  if (num_threads < 1) fail("num_threads", num_threads, "must be >= 1");
  const ShadingOptions& s = shading_options;
  if (!(s.ambient >= 0.0 && s.ambient <= 1.0)) fail("shading_options.ambient", s.ambient, "must be in [0, 1]");
  if (!(s.diffuse >= 0.0 && s.diffuse <= 1.0)) fail("shading_options.diffuse", s.diffuse, "must be in [0, 1]");
  if (!s.light_direction_in_cam.allFinite() || s.light_direction_in_cam.norm() == 0.0) {
    fail("shading_options.light_direction_in_cam", s.light_direction_in_cam.transpose(), "must be finite and non-zero");
  }
}

bool PerspectiveBarycentric(const Eigen::Vector2d& pa, const Eigen::Vector2d& pb, const Eigen::Vector2d& pc,
                            double za, double zb, double zc, const Eigen::Vector2d& pixel,
                            Eigen::Vector3d* barycentric) {
  Planes planes;
  if (!planes.Set(pa, pb, pc, 1.0 / za, 1.0 / zb, 1.0 / zc)) return false;
  double q0, q1, q2;
  const double inv_z = planes.Evaluate(pixel.x(), pixel.y(), &q0, &q1, &q2);
  *barycentric = Eigen::Vector3d(q0, q1, q2) / inv_z;
  return true;
}

Rasterizer::Rasterizer(const RasterOptions& options) { SetOptions(options); }

void Rasterizer::SetOptions(const RasterOptions& options) {
  options.Validate();
  options_ = options;
  needs_ids_ = options.triangle_ids || options.contour || options.subpixel_contour || options.shading;
  needs_bary_ = options.barycentrics || options.shading;
  needs_segments_ = options.segment_ids;
  needs_zbuffer_ = options.depth || needs_ids_ || needs_bary_ || needs_segments_;
  // The contour and the covered-pixel test read ids when they exist; the mask is its own buffer.
  needs_mask_ = options.mask;
  full_clear_ = true;
}

void Rasterizer::PrepareBuffers(int width, int height) {
  const Bgr8 background = options_.shading_options.background;
  if (full_clear_ || width != width_ || height != height_) {
    // Full (re)initialisation. Resize keeps the capacities, so returning to a size used before does
    // not allocate; buffers no option needs are emptied (their accessors document that).
    auto reset = [&](bool needed, auto& image, int channels, const auto& value) {
      image.Resize(needed ? width : 0, needed ? height : 0, channels, value);
    };
    reset(needs_zbuffer_, inverse_depth_, 1, 0.0f);
    reset(options_.depth, depth_, 1, kInfinity);
    reset(needs_ids_, triangle_ids_, 1, int32_t{-1});
    reset(needs_bary_, barycentrics_, 3, 0.0f);
    reset(needs_segments_, segment_ids_, 1, int32_t{-1});
    reset(needs_mask_, mask_, 1, uint8_t{0});
    reset(options_.coverage_count, coverage_count_, 1, uint8_t{0});
    reset(options_.shading, shaded_, 3, uint8_t{0});
    if (options_.shading) shaded_.FillBgr(background);
    shaded_has_image_ = false;
    width_ = width;
    height_ = height;
    full_clear_ = false;
    return;
  }
  // Only the rectangle the previous call touched can differ from the background.
  const int x0 = stats_.dirty_x0, y0 = stats_.dirty_y0, x1 = stats_.dirty_x1, y1 = stats_.dirty_y1;
  if (x0 >= x1 || y0 >= y1) return;
  if (needs_zbuffer_) ClearRect(x0, y0, x1, y1, inverse_depth_, 0.0f);
  if (options_.depth) ClearRect(x0, y0, x1, y1, depth_, kInfinity);
  if (needs_ids_) ClearRect(x0, y0, x1, y1, triangle_ids_, int32_t{-1});
  if (needs_bary_) ClearRect(x0, y0, x1, y1, barycentrics_, 0.0f);
  if (needs_segments_) ClearRect(x0, y0, x1, y1, segment_ids_, int32_t{-1});
  if (needs_mask_) ClearRect(x0, y0, x1, y1, mask_, uint8_t{0});
  if (options_.coverage_count) ClearRect(x0, y0, x1, y1, coverage_count_, uint8_t{0});
  if (options_.shading && !shaded_has_image_) ClearRectBgr(x0, y0, x1, y1, shaded_, background);
}

const RasterStats& Rasterizer::Render(const RasterMesh& mesh, int width, int height,
                                      const ImageU8* background) {
  // --- Input contract (cheap next to rasterisation: one pass over indices).
  const size_t num_vertices = mesh.pixels.size();
  if (width < 0 || height < 0) {
    ThrowInputError("Rasterizer::Render", "image size " + std::to_string(width) + "x" + std::to_string(height) +
                                              " is negative");
  }
  if (mesh.depths.size() != num_vertices) {
    ThrowInputError("RasterMesh", "depths has " + std::to_string(mesh.depths.size()) + " entries for " +
                                      std::to_string(num_vertices) + " vertices");
  }
  if ((options_.contour || options_.subpixel_contour) && mesh.positions.size() != num_vertices) {
    ThrowInputError("RasterMesh", "positions has " + std::to_string(mesh.positions.size()) + " entries for " +
                                      std::to_string(num_vertices) + " vertices",
                    "The contour reports 3-D points: give one position per vertex.");
  }
  if (!mesh.normals_in_cam.empty() && mesh.normals_in_cam.size() != num_vertices) {
    ThrowInputError("RasterMesh", "normals_in_cam has " + std::to_string(mesh.normals_in_cam.size()) +
                                      " entries for " + std::to_string(num_vertices) + " vertices");
  }
  if (mesh.triangles.size() > static_cast<size_t>(std::numeric_limits<int32_t>::max())) {
    ThrowInputError("RasterMesh", "too many triangles for int32 ids");
  }
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    const MeshTriangle& tri = mesh.triangles[t];
    for (int k = 0; k < 3; ++k) {
      if (tri[k] < 0 || static_cast<size_t>(tri[k]) >= num_vertices) {
        ThrowInputError("RasterMesh triangle " + std::to_string(t),
                        "vertex index " + std::to_string(tri[k]) + " is outside [0, " +
                            std::to_string(num_vertices) + ")");
      }
    }
    if (tri.segment < 0) {
      ThrowInputError("RasterMesh triangle " + std::to_string(t),
                      "segment id " + std::to_string(tri.segment) + " is negative");
    }
  }
  if (background != nullptr &&
      (background->width != width || background->height != height || background->channels != 3)) {
    ThrowInputError("Rasterizer::Render background",
                    "image is " + std::to_string(background->width) + "x" + std::to_string(background->height) +
                        "x" + std::to_string(background->channels) + ", the render " + std::to_string(width) +
                        "x" + std::to_string(height) + "x3 (BGR)");
  }

  PrepareBuffers(width, height);

  // --- Vertex pre-pass: snap to fixed point once per vertex (not once per triangle and band).
  fixed_xy_.resize(2 * num_vertices);
  vertex_ok_.resize(num_vertices);
  inverse_depths_.resize(num_vertices);
  for (size_t v = 0; v < num_vertices; ++v) {
    const double x = mesh.pixels[v].x(), y = mesh.pixels[v].y(), z = mesh.depths[v];
    if (!(z > options_.near) || !std::isfinite(z)) {
      vertex_ok_[v] = kVertexNear;
    } else if (!(std::abs(x) <= kGuardBandPixels && std::abs(y) <= kGuardBandPixels)) {
      vertex_ok_[v] = kVertexGuardBand;  // also NaN
    } else {
      vertex_ok_[v] = kVertexOk;
      inverse_depths_[v] = 1.0 / z;
      fixed_xy_[2 * v] = std::llround(x * static_cast<double>(kOne));
      fixed_xy_[2 * v + 1] = std::llround(y * static_cast<double>(kOne));
    }
  }

  if (options_.subpixel_contour) triangle_drawn_.assign(mesh.triangles.size(), 0);

  // --- Rasterise, in bands of rows.
  const int num_bands = std::max(1, std::min(options_.num_threads, height));
  RasterStats& stats = stats_;
  stats = RasterStats();
  stats.num_triangles = static_cast<int>(mesh.triangles.size());
  int dx0 = width, dy0 = height, dx1 = 0, dy1 = 0;
  if (width > 0 && height > 0) {
    if (num_bands == 1) {
      Band band;
      RasterizeBand(mesh, 0, height, true, &band);
      stats = band.stats;
      dx0 = band.dirty_x0, dy0 = band.dirty_y0, dx1 = band.dirty_x1, dy1 = band.dirty_y1;
    } else {
      std::vector<Band>& bands = bands_;
      bands.resize(num_bands);
      for (int b = 0; b < num_bands; ++b) {
        bands[b].y0 = static_cast<int>(static_cast<int64_t>(height) * b / num_bands);
        bands[b].y1 = static_cast<int>(static_cast<int64_t>(height) * (b + 1) / num_bands);
        bands[b].stats = RasterStats();
        bands[b].drawn.assign(mesh.triangles.size(), 0);  // keeps its capacity
      }
      ParallelFor(
          0, num_bands,
          [&](int64_t b) { RasterizeBand(mesh, bands[b].y0, bands[b].y1, b == 0, &bands[b]); },
          {.num_threads = num_bands});
      stats = bands[0].stats;  // the per-triangle skip counts come from band 0 only
      stats.num_fragments = 0;
      stats.num_covered_pixels = 0;
      stats.num_drawn = 0;
      for (const Band& band : bands) {
        stats.num_fragments += band.stats.num_fragments;
        stats.num_covered_pixels += band.stats.num_covered_pixels;
        dx0 = std::min(dx0, band.dirty_x0);
        dy0 = std::min(dy0, band.dirty_y0);
        dx1 = std::max(dx1, band.dirty_x1);
        dy1 = std::max(dy1, band.dirty_y1);
      }
      for (size_t t = 0; t < mesh.triangles.size(); ++t) {
        bool drawn = false;
        for (const Band& band : bands) drawn = drawn || band.drawn[t] != 0;
        stats.num_drawn += drawn ? 1 : 0;
      }
    }
  }
  stats.num_triangles = static_cast<int>(mesh.triangles.size());
  if (dx0 < dx1 && dy0 < dy1) {
    stats.dirty_x0 = dx0, stats.dirty_y0 = dy0, stats.dirty_x1 = dx1, stats.dirty_y1 = dy1;
  } else {
    stats.dirty_x0 = stats.dirty_y0 = stats.dirty_x1 = stats.dirty_y1 = 0;
  }

  contour_.clear();
  subpixel_contour_.clear();
  if (options_.contour) ExtractContour(mesh);
  if (options_.subpixel_contour) ExtractSubpixelContour(mesh);
  if (options_.shading) Shade(mesh, background);
  return stats_;
}

void Rasterizer::RasterizeBand(const RasterMesh& mesh, int band_y0, int band_y1, bool count_stats,
                               Band* band) {
  RasterStats& stats = band->stats;
  const int width = width_;
  int dirty_x0 = width, dirty_y0 = band_y1, dirty_x1 = 0, dirty_y1 = band_y0;
  const bool multi_band = !band->drawn.empty();
  const int num_triangles = static_cast<int>(mesh.triangles.size());
  // Flags and raw pointers in locals: the uint8 stores below may alias anything, which would make
  // the compiler reload members on every fragment.
  const bool write_depth = options_.depth, write_ids = needs_ids_, write_segments = needs_segments_;
  const bool write_mask = needs_mask_, write_bary = needs_bary_, zbuffer = needs_zbuffer_;
  const bool count_coverage = options_.coverage_count;
  float* const inverse_depth = inverse_depth_.data.data();
  float* const depth = depth_.data.data();
  int32_t* const ids = triangle_ids_.data.data();
  int32_t* const segments = segment_ids_.data.data();
  uint8_t* const mask = mask_.data.data();
  uint8_t* const coverage = coverage_count_.data.data();
  float* const bary = barycentrics_.data.data();  // 3 per pixel
  const CullMode cull = options_.cull;
  // Per triangle 1 / 2 when drawn with positive / negative signed area (sub-pixel contour only; band
  // 0 sees every triangle before the bounding-box rejection).
  uint8_t* const drawn_flags = count_stats && options_.subpixel_contour ? triangle_drawn_.data() : nullptr;

  for (int t = 0; t < num_triangles; ++t) {
    const MeshTriangle& tri = mesh.triangles[t];
    int v[3] = {tri[0], tri[1], tri[2]};
    const uint8_t status = vertex_ok_[v[0]] | vertex_ok_[v[1]] | vertex_ok_[v[2]];
    if (status != kVertexOk) {
      if (count_stats) {
        if (status & kVertexNear) {
          ++stats.num_skipped_near;
        } else {
          ++stats.num_skipped_guard_band;
        }
      }
      continue;
    }
    int64_t X[3], Y[3];
    for (int k = 0; k < 3; ++k) {
      X[k] = fixed_xy_[2 * v[k]];
      Y[k] = fixed_xy_[2 * v[k] + 1];
    }
    const int64_t area2 = (X[1] - X[0]) * (Y[2] - Y[0]) - (Y[1] - Y[0]) * (X[2] - X[0]);
    if (area2 == 0) {
      if (count_stats) ++stats.num_degenerate;
      continue;
    }
    if ((cull == CullMode::kBack && area2 > 0) || (cull == CullMode::kFront && area2 < 0)) {
      if (count_stats) ++stats.num_culled;
      continue;
    }
    if (drawn_flags != nullptr) drawn_flags[t] = area2 > 0 ? 1 : 2;
    // Orient positively (interior on E > 0); order[k] = the original corner of oriented vertex k.
    int order[3] = {0, 1, 2};
    if (area2 < 0) {
      std::swap(X[1], X[2]);
      std::swap(Y[1], Y[2]);
      std::swap(v[1], v[2]);
      order[1] = 2;
      order[2] = 1;
    }
    // Bounding box of the pixel centres, clipped to the image and the band.
    const int64_t min_x = std::max<int64_t>(0, CeilToPixel(std::min({X[0], X[1], X[2]})));
    const int64_t max_x = std::min<int64_t>(width - 1, FloorToPixel(std::max({X[0], X[1], X[2]})));
    const int64_t min_y = std::max<int64_t>(band_y0, CeilToPixel(std::min({Y[0], Y[1], Y[2]})));
    const int64_t max_y = std::min<int64_t>(band_y1 - 1, FloorToPixel(std::max({Y[0], Y[1], Y[2]})));
    if (min_x > max_x || min_y > max_y) continue;

    // Edge k is opposite oriented vertex k, so its function is proportional to lambda_k.
    const int64_t px = min_x * kOne, py = min_y * kOne;
    Edge e0, e1, e2;
    e0.Set(X[1], Y[1], X[2], Y[2], px, py);
    e1.Set(X[2], Y[2], X[0], Y[0], px, py);
    e2.Set(X[0], Y[0], X[1], Y[1], px, py);

    Planes planes;
    if (zbuffer) {
      // Interpolate from the unsnapped vertices (accurate depth); fall back to the snapped ones for
      // slivers whose exact area is zero or of the other sign.
      const Eigen::Vector2d& p0 = mesh.pixels[v[0]];
      const Eigen::Vector2d& p1 = mesh.pixels[v[1]];
      const Eigen::Vector2d& p2 = mesh.pixels[v[2]];
      const double d = (p1.x() - p0.x()) * (p2.y() - p0.y()) - (p2.x() - p0.x()) * (p1.y() - p0.y());
      const double iz0 = inverse_depths_[v[0]], iz1 = inverse_depths_[v[1]], iz2 = inverse_depths_[v[2]];
      if (!(d > 0.0) || !planes.Set(p0, p1, p2, iz0, iz1, iz2)) {
        const double s = 1.0 / static_cast<double>(kOne);
        planes.Set(Eigen::Vector2d(X[0] * s, Y[0] * s), Eigen::Vector2d(X[1] * s, Y[1] * s),
                   Eigen::Vector2d(X[2] * s, Y[2] * s), iz0, iz1, iz2);
      }
    }
    const int32_t segment = tri.segment;

    int64_t fragments = 0;
    int covered_new = 0;
    int64_t w0_row = e0.value, w1_row = e1.value, w2_row = e2.value;
    for (int y = static_cast<int>(min_y); y <= max_y; ++y) {
      int64_t w0 = w0_row, w1 = w1_row, w2 = w2_row;
      const size_t row = static_cast<size_t>(y) * width;
      bool entered = false;
      for (int x = static_cast<int>(min_x); x <= max_x; ++x) {
        if ((w0 | w1 | w2) >= 0) {  // all three sign bits clear: inside (with the fill rule)
          entered = true;
          const size_t i = row + x;
          ++fragments;
          if (count_coverage && coverage[i] != 255) ++coverage[i];
          if (zbuffer) {
            double q0, q1, q2;
            const double inv_z = planes.Evaluate(x, y, &q0, &q1, &q2);
            // The z-test on 1/z (nearer is larger) saves a division per fragment.
            const float inv_zf = static_cast<float>(inv_z);
            if (inv_zf > inverse_depth[i]) {  // strict: on exact ties the first triangle drawn stays
              covered_new += inverse_depth[i] == 0.0f ? 1 : 0;
              inverse_depth[i] = inv_zf;
              if (write_depth) depth[i] = static_cast<float>(1.0 / inv_z);
              if (write_ids) ids[i] = t;
              if (write_segments) segments[i] = segment;
              if (write_mask) mask[i] = 255;
              if (write_bary) {
                const double s = 1.0 / inv_z;
                float* const b = bary + 3 * i;
                b[order[0]] = static_cast<float>(q0 * s);
                b[order[1]] = static_cast<float>(q1 * s);
                b[order[2]] = static_cast<float>(q2 * s);
              }
            }
          } else if (write_mask) {
            covered_new += mask[i] == 0 ? 1 : 0;
            mask[i] = 255;
          }
        } else if (entered) {
          break;  // a triangle's row span is contiguous: the rest of the row is outside
        }
        w0 += e0.step_x;
        w1 += e1.step_x;
        w2 += e2.step_x;
      }
      w0_row += e0.step_y;
      w1_row += e1.step_y;
      w2_row += e2.step_y;
    }
    if (fragments > 0) {
      stats.num_fragments += fragments;
      stats.num_covered_pixels += covered_new;
      if (multi_band) {
        band->drawn[t] = 1;
      } else {
        ++stats.num_drawn;
      }
      dirty_x0 = std::min(dirty_x0, static_cast<int>(min_x));
      dirty_y0 = std::min(dirty_y0, static_cast<int>(min_y));
      dirty_x1 = std::max(dirty_x1, static_cast<int>(max_x) + 1);
      dirty_y1 = std::max(dirty_y1, static_cast<int>(max_y) + 1);
    }
  }
  band->dirty_x0 = dirty_x0, band->dirty_y0 = dirty_y0, band->dirty_x1 = dirty_x1, band->dirty_y1 = dirty_y1;
}

void Rasterizer::ExtractContour(const RasterMesh& mesh) {
  const RasterStats& s = stats_;
  if (s.dirty_x0 >= s.dirty_x1) return;
  const int width = triangle_ids_.width, height = triangle_ids_.height;
  const bool border_outside = options_.image_border_is_outside;
  // Outside-the-image neighbours count as inside unless image_border_is_outside.
  auto outside = [&](int x, int y) {
    if (x < 0 || y < 0 || x >= width || y >= height) return border_outside;
    return triangle_ids_.data[static_cast<size_t>(y) * width + x] < 0;
  };
  for (int y = s.dirty_y0; y < s.dirty_y1; ++y) {
    const int32_t* ids = triangle_ids_.Row(y);
    for (int x = s.dirty_x0; x < s.dirty_x1; ++x) {
      const int32_t t = ids[x];
      if (t < 0) continue;
      const uint8_t bits = (outside(x - 1, y) ? 1 : 0) | (outside(x + 1, y) ? 2 : 0) |
                           (outside(x, y - 1) ? 4 : 0) | (outside(x, y + 1) ? 8 : 0);
      if (bits == 0) continue;
      ContourPixel c;
      c.x = x;
      c.y = y;
      c.triangle = t;
      const MeshTriangle& tri = mesh.triangles[t];
      c.segment = tri.segment;
      c.outside_neighbours = bits;
      if (needs_bary_) {
        c.barycentric = Eigen::Map<const Eigen::Vector3f>(barycentrics_.Pixel(x, y)).cast<double>();
      } else if (!PerspectiveBarycentric(mesh.pixels[tri[0]], mesh.pixels[tri[1]], mesh.pixels[tri[2]],
                                         mesh.depths[tri[0]], mesh.depths[tri[1]], mesh.depths[tri[2]],
                                         Eigen::Vector2d(x, y), &c.barycentric)) {
        c.barycentric = Eigen::Vector3d::Constant(1.0 / 3.0);  // unsnapped area 0: a sliver
      }
      c.point = c.barycentric[0] * mesh.positions[tri[0]] + c.barycentric[1] * mesh.positions[tri[1]] +
                c.barycentric[2] * mesh.positions[tri[2]];
      contour_.push_back(c);
    }
  }
}

void Rasterizer::UpdateEdgeTable(const RasterMesh& mesh) {
  const std::span<const MeshTriangle> triangles = mesh.triangles;
  if (edge_table_triangles_.size() == triangles.size() &&
      (triangles.empty() || std::memcmp(edge_table_triangles_.data(), triangles.data(),
                                        triangles.size() * sizeof(MeshTriangle)) == 0)) {
    return;  // the same triangle list as last time
  }
  edge_table_triangles_.assign(triangles.begin(), triangles.end());
  // Half-edges bucketed by their smaller vertex (a counting sort, O(T + V)), then grouped by the
  // larger one within each bucket (a few entries: insertion sort).
  struct HalfEdge {
    int32_t other;     // the larger vertex index
    int32_t triangle;
    int32_t opposite;  // the triangle's third vertex
  };
  int32_t num_vertices = 0;
  for (const MeshTriangle& tri : triangles) num_vertices = std::max({num_vertices, tri[0] + 1, tri[1] + 1, tri[2] + 1});
  std::vector<int32_t> start(static_cast<size_t>(num_vertices) + 1, 0);
  for (const MeshTriangle& tri : triangles) {
    for (int k = 0; k < 3; ++k) {
      const int32_t a = tri[k], b = tri[(k + 1) % 3];
      if (a != b) ++start[std::min(a, b) + 1];  // a repeated vertex: degenerate, never drawn
    }
  }
  for (int32_t v = 0; v < num_vertices; ++v) start[v + 1] += start[v];
  std::vector<HalfEdge> half_edges(start[num_vertices]);
  std::vector<int32_t> fill(start.begin(), start.end() - 1);
  for (size_t t = 0; t < triangles.size(); ++t) {
    const MeshTriangle& tri = triangles[t];
    for (int k = 0; k < 3; ++k) {
      const int32_t a = tri[k], b = tri[(k + 1) % 3];
      if (a == b) continue;
      half_edges[fill[std::min(a, b)]++] = HalfEdge{std::max(a, b), static_cast<int32_t>(t), tri[(k + 2) % 3]};
    }
  }
  edges_.clear();
  for (int32_t v = 0; v < num_vertices; ++v) {
    HalfEdge* const first = half_edges.data() + start[v];
    HalfEdge* const last = half_edges.data() + start[v + 1];
    for (HalfEdge* i = first + 1; i < last; ++i) {  // insertion sort by (other, triangle)
      const HalfEdge h = *i;
      HalfEdge* j = i;
      for (; j > first && (j[-1].other > h.other || (j[-1].other == h.other && j[-1].triangle > h.triangle)); --j) {
        *j = j[-1];
      }
      *j = h;
    }
    for (HalfEdge* i = first; i < last;) {
      MeshEdge edge;
      edge.a = v;
      edge.b = i->other;
      HalfEdge* j = i;
      for (; j < last && j->other == i->other; ++j) {
        if (edge.count < 2) {
          edge.triangles[edge.count] = j->triangle;
          edge.opposite[edge.count] = j->opposite;
        }
        ++edge.count;
      }
      edges_.push_back(edge);
      i = j;
    }
  }
}

void Rasterizer::ExtractSubpixelContour(const RasterMesh& mesh) {
  RasterStats& stats = stats_;
  if (stats.dirty_x0 >= stats.dirty_x1) return;
  UpdateEdgeTable(mesh);
  const int width = width_, height = height_;

  // triangle_drawn_ was filled by RasterizeBand (band 0 sees every triangle).

  // Crossings of the candidate edges with the rows and columns of pixel centres, at covered /
  // uncovered pairs. The coverage was decided on vertices snapped to 1/512 px, which moves an edge by
  // up to ~0.003 px across itself: kTolerance (across the edge) admits crossings that far outside
  // the pair's segment, i.e. kTolerance / |cos| along a row for an edge at an angle to it (capped).
  constexpr double kTolerance = 1.0 / 256.0, kMaxAlongTolerance = 0.5;
  const int32_t* const ids = triangle_ids_.data.data();
  auto covered = [ids, width](int x, int y) { return ids[static_cast<size_t>(y) * width + x] >= 0; };
  crossings_.clear();
  int num_candidates = 0;
  for (size_t e = 0; e < edges_.size(); ++e) {
    const MeshEdge& edge = edges_[e];
    const int listed = std::min(edge.count, 2);
    int drawn = 0;
    for (int k = 0; k < listed; ++k) drawn += triangle_drawn_[edge.triangles[k]] != 0 ? 1 : 0;
    if (drawn == 0) continue;
    const Eigen::Vector2d& pa = mesh.pixels[edge.a];
    const Eigen::Vector2d& pb = mesh.pixels[edge.b];
    const double dx = pb.x() - pa.x(), dy = pb.y() - pa.y();
    // Side of the edge line (sign of d x (p - a)) that the drawn triangles lie on; 0: unknown
    // (more than two triangles, or a sliver), any side accepted.
    double side = 0.0;
    {
      double s[2] = {0.0, 0.0};
      for (int k = 0; k < listed; ++k) {
        if (triangle_drawn_[edge.triangles[k]] == 0) continue;
        const Eigen::Vector2d& o = mesh.pixels[edge.opposite[k]];
        s[k] = dx * (o.y() - pa.y()) - dy * (o.x() - pa.x());
      }
      if (edge.count > 2) {
        side = 0.0;  // non-manifold: always a candidate, on either side
      } else if (s[0] * s[1] < 0.0) {
        continue;  // a triangle on either side: inside the union
      } else {
        side = s[0] != 0.0 ? s[0] : s[1];
      }
    }
    ++num_candidates;
    const double length = std::hypot(dx, dy);
    // axis 0: crossings with rows (pairs of horizontal neighbours); axis 1: with columns.
    for (int axis = 0; axis < 2; ++axis) {
      const double a_along = axis == 0 ? pa.y() : pa.x(), b_along = axis == 0 ? pb.y() : pb.x();
      const double a_across = axis == 0 ? pa.x() : pa.y();
      const double d_along = b_along - a_along, d_across = axis == 0 ? dx : dy;
      if (d_along == 0.0) continue;  // parallel to the rows (columns): the other axis sees it
      const double tolerance = std::min(kMaxAlongTolerance, kTolerance * length / std::abs(d_along));
      // The triangles' interior lies towards +across when side * (d x e_across) > 0, with
      // d x e_x = -dy and d x e_y = dx.
      const double towards_plus = side * (axis == 0 ? -dy : dx);
      const int lines = axis == 0 ? height : width, cells = axis == 0 ? width : height;
      const int first = std::max(0, static_cast<int>(std::ceil(std::min(a_along, b_along) - kTolerance)));
      const int last =
          std::min(lines - 1, static_cast<int>(std::floor(std::max(a_along, b_along) + kTolerance)));
      for (int line = first; line <= last; ++line) {
        const double u = std::clamp((line - a_along) / d_along, 0.0, 1.0);
        const double across = a_across + u * d_across;
        const int c_first = std::max(0, static_cast<int>(std::floor(across - tolerance)));
        const int c_last = std::min(cells - 2, static_cast<int>(std::floor(across + tolerance)));
        for (int c0 = c_first; c0 <= c_last; ++c0) {
          const bool cov0 = axis == 0 ? covered(c0, line) : covered(line, c0);
          const bool cov1 = axis == 0 ? covered(c0 + 1, line) : covered(line, c0 + 1);
          if (cov0 == cov1) continue;
          // The covered cell must be on the triangles' side (cov1: towards +across).
          if ((cov1 && towards_plus < 0.0) || (cov0 && towards_plus > 0.0)) continue;
          const int covered_cell = cov0 ? c0 : c0 + 1, uncovered_cell = cov0 ? c0 + 1 : c0;
          // outside_neighbour: right (1) / left (0) for rows, down (3) / up (2) for columns.
          const int direction = (axis == 0 ? 0 : 2) + (cov0 ? 1 : 0);
          const int cx = axis == 0 ? covered_cell : line, cy = axis == 0 ? line : covered_cell;
          Crossing crossing;
          crossing.key = (static_cast<uint64_t>(cy) * width + cx) * 4 + direction;
          // Signed distance from the uncovered centre towards the covered one (< 0: beyond it,
          // within the tolerance).
          crossing.distance = (across - uncovered_cell) * (covered_cell - uncovered_cell);
          crossing.u = u;
          const double clamped = std::clamp(across, static_cast<double>(c0), static_cast<double>(c0 + 1));
          crossing.pixel = axis == 0 ? Eigen::Vector2d(clamped, line) : Eigen::Vector2d(line, clamped);
          crossing.edge = static_cast<int32_t>(e);
          crossings_.push_back(crossing);
        }
      }
    }
  }
  std::sort(crossings_.begin(), crossings_.end(), [](const Crossing& a, const Crossing& b) {
    return a.key != b.key ? a.key < b.key : a.distance < b.distance;
  });

  // One point per pair: the crossing nearest to the uncovered centre.
  for (size_t i = 0; i < crossings_.size(); ++i) {
    if (i > 0 && crossings_[i].key == crossings_[i - 1].key) continue;
    const Crossing& crossing = crossings_[i];
    const MeshEdge& edge = edges_[crossing.edge];
    ContourPoint point;
    point.pixel = crossing.pixel;
    const size_t pixel_index = crossing.key / 4;
    point.x = static_cast<int>(pixel_index % width);
    point.y = static_cast<int>(pixel_index / width);
    point.outside_neighbour = static_cast<uint8_t>(crossing.key % 4);
    point.vertex_a = edge.a;
    point.vertex_b = edge.b;
    // Perspective-correct: 1/z is linear along the chord.
    const double u = crossing.u, iza = 1.0 / mesh.depths[edge.a], izb = 1.0 / mesh.depths[edge.b];
    const double t = u * izb / ((1.0 - u) * iza + u * izb);
    point.edge_parameter = t;
    point.point = (1.0 - t) * mesh.positions[edge.a] + t * mesh.positions[edge.b];
    // The triangle: visible at the covered pixel, else front-facing, else the first drawn.
    const int32_t visible = ids[pixel_index];
    int32_t chosen = -1;
    for (int k = 0; k < std::min(edge.count, 2); ++k) {
      const int32_t tri = edge.triangles[k];
      const uint8_t drawn = triangle_drawn_[tri];
      if (drawn == 0) continue;
      if (tri == visible) {
        chosen = tri;
        break;
      }
      if (chosen < 0 || (drawn == 2 && triangle_drawn_[chosen] != 2)) chosen = tri;
    }
    point.triangle = chosen;
    const MeshTriangle& tri = mesh.triangles[chosen];
    point.segment = tri.segment;
    for (int k = 0; k < 3; ++k) {
      point.barycentric[k] = tri[k] == edge.a ? 1.0 - t : (tri[k] == edge.b ? t : 0.0);
    }
    // Outward normal: perpendicular to the chord, towards the uncovered neighbour.
    const Eigen::Vector2d chord = mesh.pixels[edge.b] - mesh.pixels[edge.a];
    Eigen::Vector2d normal(chord.y(), -chord.x());
    static constexpr int kOutX[4] = {-1, 1, 0, 0}, kOutY[4] = {0, 0, -1, 1};
    if (normal.x() * kOutX[point.outside_neighbour] + normal.y() * kOutY[point.outside_neighbour] < 0.0) {
      normal = -normal;
    }
    point.normal = normal.normalized();
    subpixel_contour_.push_back(point);
  }

  // Boundary pairs of the id buffer, for the unresolved count: every pair has its covered pixel in
  // the dirty rectangle, so both of its pixels are in that rectangle grown by one.
  const int x0 = std::max(0, stats.dirty_x0 - 1), x1 = std::min(width - 1, stats.dirty_x1);
  const int y0 = std::max(0, stats.dirty_y0 - 1), y1 = std::min(height - 1, stats.dirty_y1);
  // Ids are >= 0 where covered, -1 elsewhere: a pair differs iff the xor of its ids is negative
  // (branch-free loops the compiler vectorises).
  int pairs = 0;
  for (int y = y0; y <= y1; ++y) {
    const int32_t* row = triangle_ids_.Row(y);
    uint32_t row_pairs = 0;
    for (int x = x0; x < x1; ++x) row_pairs += static_cast<uint32_t>(row[x] ^ row[x + 1]) >> 31;
    if (y < y1) {
      const int32_t* below = triangle_ids_.Row(y + 1);
      for (int x = x0; x <= x1; ++x) row_pairs += static_cast<uint32_t>(row[x] ^ below[x]) >> 31;
    }
    pairs += static_cast<int>(row_pairs);
  }
  stats.num_contour_edges = num_candidates;
  stats.num_boundary_pairs = pairs;
  stats.num_unresolved_pairs = pairs - static_cast<int>(subpixel_contour_.size());
}

void Rasterizer::Shade(const RasterMesh& mesh, const ImageU8* background) {
  const ShadingOptions& so = options_.shading_options;
  const std::vector<Bgr8>& palette = so.segment_colours.empty() ? kDefaultSegmentColours : so.segment_colours;
  const Eigen::Vector3d light = so.light_direction_in_cam.normalized();
  if (background != nullptr) {
    std::copy(background->data.begin(), background->data.end(), shaded_.data.begin());
    shaded_has_image_ = true;
  } else if (shaded_has_image_) {
    shaded_.FillBgr(so.background);  // the previous call's background image is everywhere
    shaded_has_image_ = false;
  }
  const RasterStats& s = stats_;
  const bool has_normals = !mesh.normals_in_cam.empty();
  for (int y = s.dirty_y0; y < s.dirty_y1; ++y) {
    const int32_t* ids = triangle_ids_.Row(y);
    uint8_t* out = shaded_.Row(y);  // B, G, R per pixel
    for (int x = s.dirty_x0; x < s.dirty_x1; ++x) {
      const int32_t t = ids[x];
      if (t < 0) continue;
      const int32_t segment = mesh.triangles[t].segment;
      const Bgr8 albedo = palette[static_cast<size_t>(segment) % palette.size()];
      double intensity = so.ambient + so.diffuse;
      if (has_normals) {
        const MeshTriangle& tri = mesh.triangles[t];
        const float* b = barycentrics_.Pixel(x, y);
        Eigen::Vector3d n = b[0] * mesh.normals_in_cam[tri[0]] + b[1] * mesh.normals_in_cam[tri[1]] +
                            b[2] * mesh.normals_in_cam[tri[2]];
        // The view direction is unknown to a camera-agnostic rasteriser; +z (along the optical axis)
        // is "away from the camera" up to the field angle.
        if (so.two_sided && n.z() > 0.0) n = -n;
        const double norm = n.norm();
        const double lambert = norm > 0.0 ? std::max(0.0, n.dot(light) / norm) : 0.0;
        intensity = so.ambient + so.diffuse * lambert;
      }
      auto channel = [intensity](uint8_t c) {
        return static_cast<uint8_t>(std::clamp(std::lround(c * intensity), 0L, 255L));
      };
      out[3 * x] = channel(albedo.b);
      out[3 * x + 1] = channel(albedo.g);
      out[3 * x + 2] = channel(albedo.r);
    }
  }
}

}  // namespace legtrack
