#include "render/textured_scene.h"

#include <Eigen/Dense>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>

#include "core/error.h"
#include "core/parallel.h"

namespace legtrack {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Runs body(thread_index, row) for every row in [0, rows), rows handed out dynamically. The result
// of a row must depend on the row only (never on the thread), which keeps images thread-count
// independent.
template <typename Body>
void ParallelRows(int rows, int num_threads, Body&& body) {
  const int threads = std::max(1, std::min(num_threads, rows));
  ParallelFor(0, rows, [&](int64_t r) { body(WorkerIndex(), static_cast<int>(r)); }, {.num_threads = threads});
}

// Homography H with H (src_k, 1) ~ (dst_k, 1) for 4 point pairs (DLT with Hartley normalisation).
// Returns false for a degenerate configuration (3 collinear points).
bool HomographyFrom4(const std::array<Eigen::Vector2d, 4>& src, const std::array<Eigen::Vector2d, 4>& dst,
                     Eigen::Matrix3d* H) {
  auto normaliser = [](const std::array<Eigen::Vector2d, 4>& p) {
    Eigen::Vector2d c = Eigen::Vector2d::Zero();
    for (const auto& q : p) c += q;
    c /= 4.0;
    double spread = 0.0;
    for (const auto& q : p) spread += (q - c).norm();
    const double s = spread > 0.0 ? 4.0 * std::sqrt(2.0) / spread : 1.0;
    Eigen::Matrix3d T;
    T << s, 0, -s * c.x(), 0, s, -s * c.y(), 0, 0, 1;
    return T;
  };
  const Eigen::Matrix3d Ts = normaliser(src), Td = normaliser(dst);
  Eigen::Matrix<double, 8, 8> A;
  Eigen::Matrix<double, 8, 1> b;
  for (int k = 0; k < 4; ++k) {
    const Eigen::Vector3d s = Ts * src[k].homogeneous(), d = Td * dst[k].homogeneous();
    const double x = s.x(), y = s.y(), u = d.x(), v = d.y();
    A.row(2 * k) << x, y, 1, 0, 0, 0, -u * x, -u * y;
    A.row(2 * k + 1) << 0, 0, 0, x, y, 1, -v * x, -v * y;
    b(2 * k) = u;
    b(2 * k + 1) = v;
  }
  const Eigen::FullPivLU<Eigen::Matrix<double, 8, 8>> lu(A);
  if (!lu.isInvertible()) return false;
  const Eigen::Matrix<double, 8, 1> h = lu.solve(b);
  Eigen::Matrix3d Hn;
  Hn << h(0), h(1), h(2), h(3), h(4), h(5), h(6), h(7), 1.0;
  *H = Td.inverse() * Hn * Ts;
  return H->allFinite();
}

Eigen::Vector2d ApplyHomography(const Eigen::Matrix3d& H, const Eigen::Vector2d& p) {
  return (H * p.homogeneous()).hnormalized();
}

// An orthonormal basis of a planar quad's plane: origin (centroid), axes e1, e2 and normal n.
struct PlaneBasis {
  Eigen::Vector3d origin, e1, e2, n;
  Eigen::Vector2d ToPlane(const Eigen::Vector3d& p) const { return {(p - origin).dot(e1), (p - origin).dot(e2)}; }
  Eigen::Vector3d FromPlane(const Eigen::Vector2d& q) const { return origin + q.x() * e1 + q.y() * e2; }
};

// Basis from the diagonals' cross product (well defined for any non-degenerate quad). False when
// the quad is degenerate (zero area relative to its size) or not finite.
bool QuadBasis(const std::array<Eigen::Vector3d, 4>& c, PlaneBasis* basis) {
  const Eigen::Vector3d d0 = c[2] - c[0], d1 = c[3] - c[1];
  const Eigen::Vector3d n = d0.cross(d1);
  const double scale = std::max(d0.squaredNorm(), d1.squaredNorm());
  if (!n.allFinite() || !(n.norm() > 1e-12 * scale)) return false;
  basis->n = n.normalized();
  basis->origin = 0.25 * (c[0] + c[1] + c[2] + c[3]);
  Eigen::Vector3d e1 = d0 - d0.dot(basis->n) * basis->n;
  basis->e1 = e1.normalized();
  basis->e2 = basis->n.cross(basis->e1);
  return true;
}

// Sutherland-Hodgman clip of a convex polygon (n <= 8 vertices) by coordinate `axis` >= bound
// (keep_greater) or <= bound. Writes at most n + 1 vertices.
int ClipAxis(const double* ix, const double* iy, int n, int axis, double bound, bool keep_greater, double* ox,
             double* oy) {
  int m = 0;
  for (int k = 0; k < n; ++k) {
    const int l = k + 1 == n ? 0 : k + 1;
    const double ck = axis == 0 ? ix[k] : iy[k], cl = axis == 0 ? ix[l] : iy[l];
    const double dk = keep_greater ? ck - bound : bound - ck;
    const double dl = keep_greater ? cl - bound : bound - cl;
    if (dk >= 0.0) {
      ox[m] = ix[k];
      oy[m] = iy[k];
      ++m;
    }
    if ((dk >= 0.0) != (dl >= 0.0)) {
      const double t = dk / (dk - dl);
      ox[m] = ix[k] + t * (ix[l] - ix[k]);
      oy[m] = iy[k] + t * (iy[l] - iy[k]);
      ++m;
    }
  }
  return m;
}

// Area of the convex quadrilateral (px, py) inside the box [x0, x1] x [y0, y1].
double ClippedArea(const double* px, const double* py, double x0, double x1, double y0, double y1) {
  double ax[12], ay[12], bx[12], by[12];
  int n = ClipAxis(px, py, 4, 0, x0, true, ax, ay);
  if (n < 3) return 0.0;
  n = ClipAxis(ax, ay, n, 0, x1, false, bx, by);
  if (n < 3) return 0.0;
  n = ClipAxis(bx, by, n, 1, y0, true, ax, ay);
  if (n < 3) return 0.0;
  n = ClipAxis(ax, ay, n, 1, y1, false, bx, by);
  if (n < 3) return 0.0;
  double twice = 0.0;
  for (int k = 0; k < n; ++k) {
    const int l = k + 1 == n ? 0 : k + 1;
    twice += bx[k] * by[l] - bx[l] * by[k];
  }
  return 0.5 * std::abs(twice);
}

inline int Wrap(int64_t i, int size) {
  const int64_t r = i % size;
  return static_cast<int>(r < 0 ? r + size : r);
}

struct Counters {
  int64_t fast_pixels = 0;
  int64_t exact = 0;
  int64_t fallback = 0;
  int64_t invalid = 0;
};

// A plane of the scene prepared for one camera pose.
struct PreparedPlane {
  // Texture coordinates shifted by +0.5 (texel i covers [i, i + 1)) from the camera ray (x, y, 1).
  Eigen::Matrix3d tex_from_ray;
  Eigen::Vector3d normal_in_cam;  // plane: normal . X_cam = offset
  double offset = 0.0;
  int order = 0;  // quad index; -1 for the floor (behind every coplanar quad)
  const ImageU8* texture = nullptr;
  bool tiled = false;
  double mean = 0.0;  // mean texel value / 255 (tiled fallback)
  int x0 = 0, x1 = -1, y0 = 0, y1 = -1;  // inclusive pixel bounding box
};

// The exact box filter of a piecewise-constant texture over the parallelogram centre +- ha +- hb
// (shifted texture coordinates). Returns the coverage alpha in [0, 1] and the mean value (/255) over
// the covered part.
void IntegrateFootprint(const PreparedPlane& plane, double cx, double cy, double hax, double hay, double hbx,
                        double hby, Counters* counters, double* alpha, double* value) {
  const ImageU8& tex = *plane.texture;
  const int w = tex.width, h = tex.height;
  const double ex = std::abs(hax) + std::abs(hbx), ey = std::abs(hay) + std::abs(hby);
  *alpha = 0.0;
  *value = 0.0;
  if (!plane.tiled && (cx + ex <= 0.0 || cy + ey <= 0.0 || cx - ex >= w || cy - ey >= h)) return;
  const double fx0 = std::floor(cx - ex), fx1 = std::floor(cx + ex);
  const double fy0 = std::floor(cy - ey), fy1 = std::floor(cy + ey);
  const double span = (fx1 - fx0 + 1.0) * (fy1 - fy0 + 1.0);
  const double area = 4.0 * std::abs(hax * hby - hay * hbx);
  if (!(span <= kMaxFootprintTexels) || !(area > 1e-12 * (ex * ey + 1e-300)) || std::abs(cx) > 1e9 ||
      std::abs(cy) > 1e9) {
    ++counters->fallback;
    if (plane.tiled) {
      *alpha = 1.0;
      *value = plane.mean;
      return;
    }
    const double fcx = std::floor(cx), fcy = std::floor(cy);
    if (fcx < 0.0 || fcy < 0.0 || fcx >= w || fcy >= h) return;
    *alpha = 1.0;
    *value = tex.data[static_cast<size_t>(fcy) * w + static_cast<size_t>(fcx)] * (1.0 / 255.0);
    return;
  }
  const int64_t i0 = static_cast<int64_t>(fx0), i1 = static_cast<int64_t>(fx1);
  const int64_t j0 = static_cast<int64_t>(fy0), j1 = static_cast<int64_t>(fy1);
  auto texel = [&](int64_t i, int64_t j) {
    if (plane.tiled) return tex.data[static_cast<size_t>(Wrap(j, h)) * w + Wrap(i, w)];
    return tex.data[static_cast<size_t>(j) * w + static_cast<size_t>(i)];
  };
  // Fast path: the footprint's bounding box lies in the texture and sees a single value (the inside
  // of a texel, or of a uniform region of the print).
  const bool inside = plane.tiled || (i0 >= 0 && j0 >= 0 && i1 < w && j1 < h);
  if (inside) {
    const uint8_t first = texel(i0, j0);
    bool uniform = true;
    for (int64_t j = j0; j <= j1 && uniform; ++j) {
      for (int64_t i = i0; i <= i1; ++i) {
        if (texel(i, j) != first) {
          uniform = false;
          break;
        }
      }
    }
    if (uniform) {
      *alpha = 1.0;
      *value = first * (1.0 / 255.0);
      return;
    }
  }
  // Exact path: clip the parallelogram against each texel it touches.
  ++counters->exact;
  const double px[4] = {cx - hax - hbx, cx + hax - hbx, cx + hax + hbx, cx - hax + hbx};
  const double py[4] = {cy - hay - hby, cy + hay - hby, cy + hay + hby, cy - hay + hby};
  double covered = 0.0, weighted = 0.0;
  for (int64_t j = j0; j <= j1; ++j) {
    if (!plane.tiled && (j < 0 || j >= h)) continue;
    for (int64_t i = i0; i <= i1; ++i) {
      if (!plane.tiled && (i < 0 || i >= w)) continue;
      const double a = ClippedArea(px, py, static_cast<double>(i), static_cast<double>(i + 1),
                                   static_cast<double>(j), static_cast<double>(j + 1));
      if (a > 0.0) {
        covered += a;
        weighted += a * texel(i, j);
      }
    }
  }
  if (covered <= 0.0) return;
  *alpha = std::min(1.0, covered / area);
  *value = weighted / covered * (1.0 / 255.0);
}

double TextureMean(const ImageU8& texture) {
  double sum = 0.0;
  for (uint8_t v : texture.data) sum += v;
  return texture.data.empty() ? 0.0 : sum / (255.0 * texture.data.size());
}

// Prepares the plane through the camera-frame points (a, b, 1) -> origin + a e1 + b e2 with the
// texture map tex_from_plane (shifted texture coordinates from plane coordinates (a, b)).
bool PreparePlaneMaps(const Eigen::Vector3d& origin_in_cam, const Eigen::Vector3d& e1_in_cam,
                      const Eigen::Vector3d& e2_in_cam, const Eigen::Matrix3d& tex_from_plane,
                      PreparedPlane* plane) {
  Eigen::Matrix3d cam_from_plane;  // (a, b, 1) -> X_cam, and X_cam ~ (x, y, 1)
  cam_from_plane.col(0) = e1_in_cam;
  cam_from_plane.col(1) = e2_in_cam;
  cam_from_plane.col(2) = origin_in_cam;
  plane->normal_in_cam = e1_in_cam.cross(e2_in_cam).normalized();
  plane->offset = plane->normal_in_cam.dot(origin_in_cam);
  // The camera centre in the plane: the plane is seen edge-on and covers no pixel area.
  if (!(std::abs(plane->offset) > 1e-12 * std::max(1.0, origin_in_cam.norm()))) return false;
  plane->tex_from_ray = tex_from_plane * cam_from_plane.inverse();
  return plane->tex_from_ray.allFinite();
}

struct RenderContext {
  const CameraRayTable* rays = nullptr;
  Eigen::Matrix3d world_from_cam_rotation;
  std::vector<PreparedPlane> planes;
  std::vector<std::vector<int>> rows;  // per image row, the planes whose bounding box covers it
  BackgroundOptions background;
  TexturedRenderOptions options;
};

// Image bounding box of a quad (inclusive pixel indices, margin 2 px), or the whole image when a
// part of its outline is behind the near plane or outside the table's field of view (where the
// projection cannot bound it). Returns false when the quad is certainly invisible.
bool QuadBoundingBox(const Camera& camera, double max_radius, double near,
                     const std::array<Eigen::Vector3d, 4>& corners_in_cam, PreparedPlane* plane) {
  plane->x0 = 0;
  plane->y0 = 0;
  plane->x1 = camera.width - 1;
  plane->y1 = camera.height - 1;
  bool all_behind = true;
  for (const Eigen::Vector3d& c : corners_in_cam) all_behind = all_behind && !(c.z() > near);
  if (all_behind) return false;  // convex: every point is behind the near plane
  constexpr int kSamplesPerEdge = 64;
  double umin = std::numeric_limits<double>::infinity(), vmin = umin, umax = -umin, vmax = -umin;
  for (int e = 0; e < 4; ++e) {
    const Eigen::Vector3d& a = corners_in_cam[e];
    const Eigen::Vector3d& b = corners_in_cam[(e + 1) % 4];
    for (int k = 0; k < kSamplesPerEdge; ++k) {
      const Eigen::Vector3d p = a + (b - a) * (static_cast<double>(k) / kSamplesPerEdge);
      if (!(p.z() > near)) return true;
      const Eigen::Vector2d normalized = p.head<2>() / p.z();
      if (normalized.norm() > max_radius) return true;
      Eigen::Vector2d pixel;
      camera.ProjectPointInCam(p, &pixel);
      umin = std::min(umin, pixel.x());
      umax = std::max(umax, pixel.x());
      vmin = std::min(vmin, pixel.y());
      vmax = std::max(vmax, pixel.y());
    }
  }
  // 2 px: the footprint of a sub-sample reaches < 1 px beyond its pixel centre, and the outline
  // bulges by far less than a pixel between boundary samples.
  constexpr double kMargin = 2.0;
  plane->x0 = static_cast<int>(std::max(0.0, std::floor(umin - kMargin)));
  plane->y0 = static_cast<int>(std::max(0.0, std::floor(vmin - kMargin)));
  plane->x1 = static_cast<int>(std::min<double>(camera.width - 1, std::ceil(umax + kMargin)));
  plane->y1 = static_cast<int>(std::min<double>(camera.height - 1, std::ceil(vmax + kMargin)));
  return plane->x0 <= plane->x1 && plane->y0 <= plane->y1;
}

void Prepare(const CameraRayTable& rays, const Rigid3d& cam_from_world, const TexturedScene& scene,
             const TexturedRenderOptions& options, const ImageU8* floor_texture, RenderContext* ctx,
             TexturedRenderStats* stats) {
  ctx->rays = &rays;
  ctx->world_from_cam_rotation = cam_from_world.rotation.transpose();
  ctx->background = scene.background;
  ctx->options = options;
  const Camera& camera = rays.camera();
  // A little beyond the field of view so that outline samples just outside the image still count.
  const double max_radius = 1.05 * rays.max_normalized_radius() + 1e-9;
  for (size_t q = 0; q < scene.quads.size(); ++q) {
    const TexturedQuad& quad = scene.quads[q];
    std::array<Eigen::Vector3d, 4> c;
    for (int k = 0; k < 4; ++k) c[k] = cam_from_world * quad.corners_in_world[k];
    PreparedPlane plane;
    plane.order = static_cast<int>(q);
    plane.texture = &quad.texture;
    plane.mean = TextureMean(quad.texture);
    if (!QuadBoundingBox(camera, max_radius, options.near, c, &plane)) continue;
    PlaneBasis basis;
    if (!QuadBasis(c, &basis)) continue;  // validated before; rounding only
    std::array<Eigen::Vector2d, 4> in_plane, in_texture;
    const double w = quad.texture.width, h = quad.texture.height;
    in_texture = {Eigen::Vector2d(0, 0), Eigen::Vector2d(w, 0), Eigen::Vector2d(w, h), Eigen::Vector2d(0, h)};
    for (int k = 0; k < 4; ++k) in_plane[k] = basis.ToPlane(c[k]);
    Eigen::Matrix3d tex_from_plane;
    if (!HomographyFrom4(in_plane, in_texture, &tex_from_plane)) continue;
    if (!PreparePlaneMaps(basis.origin, basis.e1, basis.e2, tex_from_plane, &plane)) continue;
    ctx->planes.push_back(plane);
    ++stats->num_quads_visible;
  }
  if (scene.floor.enabled) {
    // World floor point (X, Y, 0) -> X_cam = X r1 + Y r2 + t; texture (X / s, Y / s) (shifted).
    PreparedPlane plane;
    plane.order = -1;
    plane.texture = floor_texture;
    plane.tiled = true;
    plane.mean = TextureMean(*floor_texture);
    plane.x1 = camera.width - 1;
    plane.y1 = camera.height - 1;
    const double inv = 1.0 / scene.floor.texel_size;
    const Eigen::Matrix3d tex_from_plane = Eigen::Vector3d(inv, inv, 1.0).asDiagonal();
    if (PreparePlaneMaps(cam_from_world.translation, cam_from_world.rotation.col(0),
                         cam_from_world.rotation.col(1), tex_from_plane, &plane)) {
      ctx->planes.push_back(plane);
    }
  }
  ctx->rows.assign(camera.height, {});
  for (size_t p = 0; p < ctx->planes.size(); ++p) {
    for (int y = ctx->planes[p].y0; y <= ctx->planes[p].y1; ++y) ctx->rows[y].push_back(static_cast<int>(p));
  }
}

struct Layer {
  double depth;
  int order;
  double alpha;
  double value;
};

// Per-thread scratch of RenderRow (reused, so rows allocate nothing after the first).
struct RowScratch {
  std::vector<int> pixel_planes, active;
  std::vector<Layer> layers;
  struct Uniform {
    int plane;
    double value;
    double inverse_depth[4];
  };
  std::vector<Uniform> uniform;
};

enum class PixelCover { kNone, kUniform, kMixed };

// How `plane` covers a whole pixel, from the 4 corners (rx, ry) of its footprint in ray space
// (slightly enlarged, see RenderRow): kNone when no sub-sample of the pixel can see it (behind the
// near plane, or the footprint misses the texture), kUniform when every sub-sample sees it in front
// with alpha 1 and one texel value (*value), else kMixed. Conservative: 1/z is linear in the ray
// (x, y, 1), so its range over the convex footprint is spanned by the corners, and the homography
// maps the footprint (all in front) to the convex hull of the corners' texture points.
PixelCover ClassifyPixel(const PreparedPlane& plane, const double* rx, const double* ry, double near, double* value,
                         double* inverse_depth) {
  const Eigen::Vector3d& n = plane.normal_in_cam;
  const double inv_near = 1.0 / near;
  int behind = 0, too_near = 0;
  for (int k = 0; k < 4; ++k) {
    inverse_depth[k] = (n.x() * rx[k] + n.y() * ry[k] + n.z()) / plane.offset;
    behind += !(inverse_depth[k] > 0.0);
    too_near += !(inverse_depth[k] < inv_near);
  }
  if (behind == 4 || too_near == 4) return PixelCover::kNone;
  if (behind > 0 || too_near > 0) return PixelCover::kMixed;
  const Eigen::Matrix3d& H = plane.tex_from_ray;
  double umin = std::numeric_limits<double>::infinity(), vmin = umin, umax = -umin, vmax = -umin;
  for (int k = 0; k < 4; ++k) {
    const double hw = H(2, 0) * rx[k] + H(2, 1) * ry[k] + H(2, 2);
    const double u = (H(0, 0) * rx[k] + H(0, 1) * ry[k] + H(0, 2)) / hw;
    const double v = (H(1, 0) * rx[k] + H(1, 1) * ry[k] + H(1, 2)) / hw;
    if (!std::isfinite(u) || !std::isfinite(v)) return PixelCover::kMixed;
    umin = std::min(umin, u);
    umax = std::max(umax, u);
    vmin = std::min(vmin, v);
    vmax = std::max(vmax, v);
  }
  const ImageU8& tex = *plane.texture;
  const int w = tex.width, h = tex.height;
  if (!plane.tiled && (umax <= 0.0 || vmax <= 0.0 || umin >= w || vmin >= h)) return PixelCover::kNone;
  if (std::abs(umin) > 1e9 || std::abs(umax) > 1e9 || std::abs(vmin) > 1e9 || std::abs(vmax) > 1e9) {
    return PixelCover::kMixed;
  }
  const int64_t i0 = static_cast<int64_t>(std::floor(umin)), i1 = static_cast<int64_t>(std::floor(umax));
  const int64_t j0 = static_cast<int64_t>(std::floor(vmin)), j1 = static_cast<int64_t>(std::floor(vmax));
  // Spans the sub-samples could integrate exactly or not: leave them to the sub-samples.
  if ((i1 - i0 + 1) * (j1 - j0 + 1) > 4) return PixelCover::kMixed;
  if (!plane.tiled && (i0 < 0 || j0 < 0 || i1 >= w || j1 >= h)) return PixelCover::kMixed;
  auto texel = [&](int64_t i, int64_t j) {
    if (plane.tiled) return tex.data[static_cast<size_t>(Wrap(j, h)) * w + Wrap(i, w)];
    return tex.data[static_cast<size_t>(j) * w + static_cast<size_t>(i)];
  };
  const uint8_t first = texel(i0, j0);
  for (int64_t j = j0; j <= j1; ++j) {
    for (int64_t i = i0; i <= i1; ++i) {
      if (texel(i, j) != first) return PixelCover::kMixed;
    }
  }
  *value = first * (1.0 / 255.0);
  return PixelCover::kUniform;
}

// Renders one row of radiance.
void RenderRow(const RenderContext& ctx, int y, RowScratch* scratch, float* out, Counters* counters) {
  const CameraRayTable& rays = *ctx.rays;
  const int width = rays.width();
  const int n = rays.samples_per_axis();
  const int samples = n * n;
  const double half = 0.5 / n;  // half the side of a sub-cell, pixels
  const double near = ctx.options.near;
  const double coplanar = ctx.options.coplanar_tolerance;
  const std::vector<int>& row_planes = ctx.rows[y];
  auto in_front = [coplanar](const Layer& a, const Layer& b) {
    if (std::abs(a.depth - b.depth) <= coplanar * std::max(a.depth, b.depth)) return a.order > b.order;
    return a.depth < b.depth;
  };
  for (int x = 0; x < width; ++x) {
    const size_t pixel = static_cast<size_t>(y) * width + x;
    const double* centre = rays.CentreOf(pixel);
    if (std::isnan(centre[0])) {
      counters->invalid += samples;
      out[x] = 0.0f;
      continue;
    }
    std::vector<int>* pixel_planes = &scratch->pixel_planes;
    std::vector<Layer>* layers = &scratch->layers;
    pixel_planes->clear();
    for (int p : row_planes) {
      if (x >= ctx.planes[p].x0 && x <= ctx.planes[p].x1) pixel_planes->push_back(p);
    }
    const float* J = rays.JacobianOf(pixel);
    const double j00 = J[0], j01 = J[1], j10 = J[2], j11 = J[3];
    const float* offsets = rays.OffsetsOf(pixel);
    bool done = false;
    if (ctx.options.pixel_fast_path && !pixel_planes->empty()) {
      bool all_valid = true;
      for (int s = 0; s < samples && all_valid; ++s) all_valid = !std::isnan(offsets[2 * s]);
      if (all_valid) {
        // The pixel's footprint in ray space, 1% larger than the pixel so that it contains every
        // sub-cell's footprint despite the lens map's curvature within the pixel (~1e-4 px).
        constexpr double kHalf = 0.5 * 1.01;
        double cx4[4], cy4[4];
        for (int k = 0; k < 4; ++k) {
          const double du = (k == 1 || k == 2) ? kHalf : -kHalf, dv = k >= 2 ? kHalf : -kHalf;
          cx4[k] = centre[0] + j00 * du + j01 * dv;
          cy4[k] = centre[1] + j10 * du + j11 * dv;
        }
        scratch->active.clear();
        scratch->uniform.clear();
        bool mixed = false;
        for (int p : *pixel_planes) {
          RowScratch::Uniform u;
          u.plane = p;
          const PixelCover cover = ClassifyPixel(ctx.planes[p], cx4, cy4, near, &u.value, u.inverse_depth);
          if (cover == PixelCover::kNone) continue;
          scratch->active.push_back(p);
          if (cover == PixelCover::kMixed) mixed = true;
          if (cover == PixelCover::kUniform) scratch->uniform.push_back(u);
        }
        if (!mixed && !scratch->uniform.empty()) {
          // Every remaining plane covers the whole pixel with one value: the one in front at all four
          // corners is in front everywhere (1/z differences are linear over the footprint).
          for (const RowScratch::Uniform& f : scratch->uniform) {
            bool front = true;
            for (const RowScratch::Uniform& g : scratch->uniform) {
              if (&f == &g) continue;
              for (int k = 0; k < 4 && front; ++k) {
                const Layer a{1.0 / f.inverse_depth[k], ctx.planes[f.plane].order, 1.0, 0.0};
                const Layer b{1.0 / g.inverse_depth[k], ctx.planes[g.plane].order, 1.0, 0.0};
                front = in_front(a, b);
              }
              if (!front) break;
            }
            if (front) {
              done = true;
              out[x] = static_cast<float>(f.value);
              ++counters->fast_pixels;
              break;
            }
          }
        }
        std::swap(*pixel_planes, scratch->active);  // planes no sub-sample can see are dropped
      }
    }
    if (done) continue;
    double sum = 0.0;
    int valid = 0;
    for (int s = 0; s < samples; ++s) {
      if (std::isnan(offsets[2 * s])) {
        ++counters->invalid;
        continue;
      }
      const double rx = centre[0] + offsets[2 * s], ry = centre[1] + offsets[2 * s + 1];
      layers->clear();
      for (int p : *pixel_planes) {
        const PreparedPlane& plane = ctx.planes[p];
        const Eigen::Vector3d& nrm = plane.normal_in_cam;
        const double denominator = nrm.x() * rx + nrm.y() * ry + nrm.z();
        const double depth = plane.offset / denominator;
        if (!(depth > near)) continue;
        const Eigen::Matrix3d& H = plane.tex_from_ray;
        const double hw = H(2, 0) * rx + H(2, 1) * ry + H(2, 2);
        const double inv_w = 1.0 / hw;
        const double tu = (H(0, 0) * rx + H(0, 1) * ry + H(0, 2)) * inv_w;
        const double tv = (H(1, 0) * rx + H(1, 1) * ry + H(1, 2)) * inv_w;
        // d(tex)/d(ray) of the homography, then d(tex)/d(pixel) with the table's d(ray)/d(pixel).
        const double a00 = (H(0, 0) - tu * H(2, 0)) * inv_w, a01 = (H(0, 1) - tu * H(2, 1)) * inv_w;
        const double a10 = (H(1, 0) - tv * H(2, 0)) * inv_w, a11 = (H(1, 1) - tv * H(2, 1)) * inv_w;
        const double t00 = a00 * j00 + a01 * j10, t01 = a00 * j01 + a01 * j11;
        const double t10 = a10 * j00 + a11 * j10, t11 = a10 * j01 + a11 * j11;
        double alpha, value;
        IntegrateFootprint(plane, tu, tv, t00 * half, t10 * half, t01 * half, t11 * half, counters, &alpha,
                           &value);
        if (alpha <= 0.0) continue;
        Layer layer{depth, plane.order, alpha, value};
        // Insertion into the front-to-back order (a handful of layers at most).
        layers->push_back(layer);
        for (size_t k = layers->size() - 1; k > 0 && in_front((*layers)[k], (*layers)[k - 1]); --k) {
          std::swap((*layers)[k], (*layers)[k - 1]);
        }
      }
      double colour = 0.0, transmittance = 1.0;
      for (const Layer& layer : *layers) {
        colour += transmittance * layer.alpha * layer.value;
        transmittance *= 1.0 - layer.alpha;
        if (transmittance <= 1e-12) break;
      }
      if (transmittance > 1e-12) {
        const Eigen::Vector3d direction = ctx.world_from_cam_rotation * Eigen::Vector3d(rx, ry, 1.0).normalized();
        colour += transmittance * ctx.background.Intensity(direction);
      }
      sum += colour;
      ++valid;
    }
    out[x] = valid > 0 ? static_cast<float>(sum / valid) : 0.0f;
  }
}

// Separable Gaussian blur with clamped borders, rows in parallel.
void GaussianBlur(double sigma, int num_threads, ImageF* image) {
  const int radius = static_cast<int>(std::ceil(3.0 * sigma));
  if (radius <= 0) return;
  std::vector<double> kernel(2 * radius + 1);
  double total = 0.0;
  for (int k = -radius; k <= radius; ++k) total += kernel[k + radius] = std::exp(-0.5 * k * k / (sigma * sigma));
  for (double& k : kernel) k /= total;
  const int w = image->width, h = image->height;
  ImageF tmp(w, h);
  ParallelRows(h, num_threads, [&](int, int y) {
    const float* in = image->Row(y);
    float* out = tmp.Row(y);
    for (int x = 0; x < w; ++x) {
      double acc = 0.0;
      for (int k = -radius; k <= radius; ++k) acc += kernel[k + radius] * in[std::clamp(x + k, 0, w - 1)];
      out[x] = static_cast<float>(acc);
    }
  });
  ParallelRows(h, num_threads, [&](int, int y) {
    float* out = image->Row(y);
    for (int x = 0; x < w; ++x) {
      double acc = 0.0;
      for (int k = -radius; k <= radius; ++k) acc += kernel[k + radius] * tmp.At(x, std::clamp(y + k, 0, h - 1));
      out[x] = static_cast<float>(acc);
    }
  });
}

uint64_t SplitMix64(uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

// Standard normal deviate for (key, index): Box-Muller on two counter-based uniforms in (0, 1).
double GaussianAt(uint64_t key, uint64_t index) {
  const double u1 = (static_cast<double>(SplitMix64(key ^ (2 * index)) >> 11) + 0.5) * 0x1.0p-53;
  const double u2 = (static_cast<double>(SplitMix64(key ^ (2 * index + 1)) >> 11) + 0.5) * 0x1.0p-53;
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

// InputError "<struct>.<field> = <value>: <rule>".
template <typename Value>
[[noreturn]] void FailField(const char* field, const Value& value, const std::string& rule) {
  std::ostringstream where;
  where << field << " = " << value;
  ThrowInputError(where.str(), rule);
}

std::string Describe(const Eigen::Vector3d& p) {
  std::ostringstream s;
  s << "(" << p.x() << ", " << p.y() << ", " << p.z() << ")";
  return s.str();
}

}  // namespace

// ---------------------------------------------------------------------------------------------------

double BackgroundOptions::Intensity(const Eigen::Vector3d& direction_in_world) const {
  const double s = std::clamp(direction_in_world.z(), -1.0, 1.0);
  return s >= 0.0 ? horizon + (zenith - horizon) * s : horizon + (nadir - horizon) * (-s);
}

void TexturedRenderOptions::Validate() const {
  if (samples_per_axis < 1 || samples_per_axis > 16) {
    FailField("TexturedRenderOptions.samples_per_axis", samples_per_axis, "must be in [1, 16]");
  }
  if (!(near > 0.0) || !std::isfinite(near)) FailField("TexturedRenderOptions.near", near, "must be finite and > 0");
  if (!(coplanar_tolerance >= 0.0 && coplanar_tolerance <= 1e-3)) {
    FailField("TexturedRenderOptions.coplanar_tolerance", coplanar_tolerance, "must be in [0, 1e-3]");
  }
  if (!(planarity_tolerance >= 0.0 && planarity_tolerance <= 0.1)) {
    FailField("TexturedRenderOptions.planarity_tolerance", planarity_tolerance, "must be in [0, 0.1]");
  }
  if (!(blur_sigma >= 0.0 && blur_sigma <= 10.0)) {
    FailField("TexturedRenderOptions.blur_sigma", blur_sigma, "must be in [0, 10] pixels");
  }
  if (!(gain >= 0.0) || !std::isfinite(gain)) FailField("TexturedRenderOptions.gain", gain, "must be finite and >= 0");
  if (!std::isfinite(offset)) FailField("TexturedRenderOptions.offset", offset, "must be finite");
  if (!(gamma > 0.0 && gamma <= 10.0)) FailField("TexturedRenderOptions.gamma", gamma, "must be in (0, 10]");
  if (!(noise_sigma >= 0.0) || !std::isfinite(noise_sigma)) {
    FailField("TexturedRenderOptions.noise_sigma", noise_sigma, "must be finite and >= 0 (gray levels)");
  }
  if (num_threads < 1) FailField("TexturedRenderOptions.num_threads", num_threads, "must be >= 1");
}

void FloorOptions::Validate() const {
  if (!enabled) return;
  if (!(texel_size > 0.0) || !std::isfinite(texel_size)) {
    FailField("FloorOptions.texel_size", texel_size, "must be finite and > 0 (metres)");
  }
  if (!texture.empty() && texture.data.size() != static_cast<size_t>(texture.width) * texture.height) {
    FailField("FloorOptions.texture", std::to_string(texture.width) + " x " + std::to_string(texture.height),
              "its size does not match its data (" + std::to_string(texture.data.size()) + " texels)");
  }
}

void BackgroundOptions::Validate() const {
  for (const auto& [field, v] : {std::pair{"BackgroundOptions.zenith", zenith}, std::pair{"BackgroundOptions.horizon", horizon},
                                 std::pair{"BackgroundOptions.nadir", nadir}}) {
    if (!(v >= 0.0 && v <= 1.0)) FailField(field, v, "an intensity must be in [0, 1]");
  }
}

void ValidateTexturedScene(const TexturedScene& scene, const TexturedRenderOptions& options) {
  for (size_t q = 0; q < scene.quads.size(); ++q) {
    const TexturedQuad& quad = scene.quads[q];
    const std::string where = "textured scene, quad " + std::to_string(q);
    for (int k = 0; k < 4; ++k) {
      if (!quad.corners_in_world[k].allFinite()) {
        ThrowInputError(where, "corner " + std::to_string(k) + " is not finite " + Describe(quad.corners_in_world[k]));
      }
    }
    if (quad.texture.empty() || quad.texture.width <= 0 || quad.texture.height <= 0 ||
        quad.texture.data.size() != static_cast<size_t>(quad.texture.width) * quad.texture.height) {
      ThrowInputError(where, "empty texture (" + std::to_string(quad.texture.width) + " x " +
                                 std::to_string(quad.texture.height) + ")",
                      "give every quad a texture of at least 1 x 1 texels");
    }
    PlaneBasis basis;
    if (!QuadBasis(quad.corners_in_world, &basis)) {
      ThrowInputError(where, "degenerate corners (zero area, or listed in a self-intersecting order): " + Describe(quad.corners_in_world[0]) + " " +
                                 Describe(quad.corners_in_world[1]) + " " + Describe(quad.corners_in_world[2]) +
                                 " " + Describe(quad.corners_in_world[3]));
    }
    const double diagonal = std::max((quad.corners_in_world[2] - quad.corners_in_world[0]).norm(),
                                     (quad.corners_in_world[3] - quad.corners_in_world[1]).norm());
    for (int k = 0; k < 4; ++k) {
      const double distance = std::abs((quad.corners_in_world[k] - basis.origin).dot(basis.n));
      if (distance > options.planarity_tolerance * diagonal) {
        std::ostringstream s;
        s << "corners are not planar: corner " << k << " lies " << distance << " m from the quad's plane (more than "
          << options.planarity_tolerance << " x the diagonal " << diagonal << " m)";
        ThrowInputError(where, s.str(), "the 4 corners of a quad must lie in one plane");
      }
    }
    // Convex and simple: the four turns in the plane have one sign.
    int positive = 0, negative = 0;
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector2d a = basis.ToPlane(quad.corners_in_world[k]);
      const Eigen::Vector2d b = basis.ToPlane(quad.corners_in_world[(k + 1) % 4]);
      const Eigen::Vector2d c = basis.ToPlane(quad.corners_in_world[(k + 2) % 4]);
      const Eigen::Vector2d u = b - a, v = c - b;
      const double turn = u.x() * v.y() - u.y() * v.x();
      if (turn > 1e-12 * diagonal * diagonal) ++positive;
      if (turn < -1e-12 * diagonal * diagonal) ++negative;
    }
    if (positive != 4 && negative != 4) {
      ThrowInputError(where, "the corners do not form a convex quadrilateral in order (non-convex, self-intersecting "
                             "or with collinear corners)",
                      "list the corners in order around the quad");
    }
  }
  scene.floor.Validate();
  scene.background.Validate();
}

ImageF RenderTexturedSceneRadiance(const CameraRayTable& rays, const Rigid3d& cam_from_world,
                                   const TexturedScene& scene, const TexturedRenderOptions& options,
                                   TexturedRenderStats* stats) {
  options.Validate();
  if (options.samples_per_axis != rays.samples_per_axis()) {
    ThrowInputError("TexturedRenderOptions.samples_per_axis = " + std::to_string(options.samples_per_axis),
                    "differs from the ray table's " + std::to_string(rays.samples_per_axis()),
                    "build the CameraRayTable with the same samples_per_axis");
  }
  ValidateTexturedScene(scene, options);
  TexturedRenderStats local;
  TexturedRenderStats& st = stats != nullptr ? *stats : local;
  st = TexturedRenderStats();
  const ImageU8 checker = MakeCheckerTexture(scene.floor.checker_dark, scene.floor.checker_light);
  const ImageU8* floor_texture = scene.floor.texture.empty() ? &checker : &scene.floor.texture;
  RenderContext ctx;
  Prepare(rays, cam_from_world, scene, options, floor_texture, &ctx, &st);

  const int w = rays.width(), h = rays.height();
  ImageF radiance(w, h);
  const int threads = std::max(1, std::min(options.num_threads, h));
  std::vector<RowScratch> scratch(threads);
  std::vector<Counters> counters(threads);
  ParallelRows(h, threads, [&](int t, int y) { RenderRow(ctx, y, &scratch[t], radiance.Row(y), &counters[t]); });
  for (const Counters& c : counters) {
    st.num_uniform_pixels += c.fast_pixels;
    st.num_exact_footprints += c.exact;
    st.num_fallback_footprints += c.fallback;
    st.num_invalid_samples += c.invalid;
  }
  st.num_samples = static_cast<int64_t>(w) * h * rays.samples_per_pixel();
  if (options.blur_sigma > 0.0) GaussianBlur(options.blur_sigma, threads, &radiance);
  return radiance;
}

ImageU8 RenderTexturedScene(const CameraRayTable& rays, const Rigid3d& cam_from_world, const TexturedScene& scene,
                            const TexturedRenderOptions& options, TexturedRenderStats* stats) {
  const ImageF radiance = RenderTexturedSceneRadiance(rays, cam_from_world, scene, options, stats);
  const int w = radiance.width, h = radiance.height;
  ImageU8 image(w, h);
  const uint64_t key = SplitMix64(options.random_seed);
  const double inv_gamma = 1.0 / options.gamma;
  ParallelRows(h, options.num_threads, [&](int, int y) {
    const float* in = radiance.Row(y);
    uint8_t* out = image.Row(y);
    for (int x = 0; x < w; ++x) {
      double v = std::clamp(options.gain * in[x] + options.offset, 0.0, 1.0);
      if (options.gamma != 1.0) v = std::pow(v, inv_gamma);
      v *= 255.0;
      if (options.noise_sigma > 0.0) {
        v += options.noise_sigma * GaussianAt(key, static_cast<uint64_t>(y) * w + x);
      }
      out[x] = static_cast<uint8_t>(std::clamp(std::lround(v), 0L, 255L));
    }
  });
  return image;
}

ImageU8 RenderTexturedScene(const Camera& camera, const TexturedScene& scene, const TexturedRenderOptions& options,
                            TexturedRenderStats* stats) {
  options.Validate();
  ValidateTexturedScene(scene, options);  // before the (costly) table
  const CameraRayTable rays(camera, options.samples_per_axis, options.num_threads);
  return RenderTexturedScene(rays, camera.cam_from_world, scene, options, stats);
}

ImageU8 MakeCheckerTexture(uint8_t dark, uint8_t light) {
  ImageU8 t(2, 2, 1, light);
  t.At(0, 0) = dark;
  t.At(1, 1) = dark;
  return t;
}

// ---------------------------------------------------------------------------------------------------
// Tag targets.

std::vector<TexturedFace> AxisAlignedCubeFaces(const Eigen::Vector3d& min_corner, double edge_length, uint8_t gray) {
  if (!(edge_length > 0.0) || !std::isfinite(edge_length) || !min_corner.allFinite()) {
    ThrowInputError("cube faces", "edge_length = " + std::to_string(edge_length) + ": must be finite and > 0");
  }
  auto v = [&](int i, int j, int k) { return Eigen::Vector3d(min_corner + edge_length * Eigen::Vector3d(i, j, k)); };
  // Counter-clockwise seen from outside: (c1 - c0) x (c2 - c0) is the outward normal.
  return {
      {{v(0, 0, 0), v(0, 1, 0), v(1, 1, 0), v(1, 0, 0)}, gray},  // -z
      {{v(0, 0, 1), v(1, 0, 1), v(1, 1, 1), v(0, 1, 1)}, gray},  // +z
      {{v(0, 0, 0), v(1, 0, 0), v(1, 0, 1), v(0, 0, 1)}, gray},  // -y
      {{v(0, 1, 0), v(0, 1, 1), v(1, 1, 1), v(1, 1, 0)}, gray},  // +y
      {{v(0, 0, 0), v(0, 0, 1), v(0, 1, 1), v(0, 1, 0)}, gray},  // -x
      {{v(1, 0, 0), v(1, 1, 0), v(1, 1, 1), v(1, 0, 1)}, gray},  // +x
  };
}

std::vector<TexturedQuad> MakeTagTargetQuads(std::span<const TexturedFace> faces, std::span<const TexturedTag> tags,
                                             std::span<const TagBitImage> images, const Rigid3d& world_from_target) {
  if (tags.size() != images.size()) {
    ThrowInputError("tag target", std::to_string(tags.size()) + " tags but " + std::to_string(images.size()) +
                                      " bit images", "give one bit image per tag, in the same order");
  }
  std::vector<TexturedQuad> quads;
  quads.reserve(faces.size() + tags.size());
  for (const TexturedFace& face : faces) {
    TexturedQuad quad;
    for (int k = 0; k < 4; ++k) quad.corners_in_world[k] = world_from_target * face.corners_in_target[k];
    quad.texture = ImageU8(1, 1, 1, face.gray);
    quads.push_back(std::move(quad));
  }
  for (size_t t = 0; t < tags.size(); ++t) {
    const TexturedTag& tag = tags[t];
    const TagBitImage& bits = images[t];
    const std::string where = "tag target, tag " + std::to_string(t) + " (id " + std::to_string(tag.id) + ")";
    const int total = bits.texels.width;
    if (bits.texels.empty() || bits.texels.width != bits.texels.height ||
        bits.texels.data.size() != static_cast<size_t>(total) * total) {
      ThrowInputError(where, "the bit image is empty or not square (" + std::to_string(bits.texels.width) + " x " +
                                 std::to_string(bits.texels.height) + ")");
    }
    const int border = bits.width_at_border == 0 ? total : bits.width_at_border;
    if (border < 1 || border > total || (total - border) % 2 != 0) {
      ThrowInputError(where, "width_at_border = " + std::to_string(bits.width_at_border) +
                                 " does not fit a bit image of width " + std::to_string(total),
                      "it must be in [1, total width] with the same parity, so that the border square is centred");
    }
    PlaneBasis basis;
    if (!QuadBasis(tag.corners_in_target, &basis)) ThrowInputError(where, "degenerate corners (zero area)");
    // Texture (unshifted) points of det->p[0..3]: tag coordinates (-1, 1), (1, 1), (1, -1), (-1, -1)
    // with y along the rows, on the outer edge of the centred border square.
    const double lo = (total - border) / 2 - 0.5, hi = lo + border;
    const std::array<Eigen::Vector2d, 4> corner_texture = {Eigen::Vector2d(lo, hi), Eigen::Vector2d(hi, hi),
                                                           Eigen::Vector2d(hi, lo), Eigen::Vector2d(lo, lo)};
    std::array<Eigen::Vector2d, 4> corner_plane;
    for (int k = 0; k < 4; ++k) corner_plane[k] = basis.ToPlane(tag.corners_in_target[k]);
    Eigen::Matrix3d plane_from_texture;
    if (!HomographyFrom4(corner_texture, corner_plane, &plane_from_texture)) {
      ThrowInputError(where, "degenerate corners (three of them collinear)");
    }
    TexturedQuad quad;
    const double outer = total - 0.5;
    const std::array<Eigen::Vector2d, 4> outer_texture = {Eigen::Vector2d(-0.5, -0.5), Eigen::Vector2d(outer, -0.5),
                                                          Eigen::Vector2d(outer, outer), Eigen::Vector2d(-0.5, outer)};
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector3d in_target = basis.FromPlane(ApplyHomography(plane_from_texture, outer_texture[k]));
      quad.corners_in_world[k] = world_from_target * in_target;
    }
    quad.texture = bits.texels;
    quads.push_back(std::move(quad));
  }
  return quads;
}

}  // namespace legtrack
