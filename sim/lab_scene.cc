#include "sim/lab_scene.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "render/mesh.h"
#include "sim/random.h"

namespace legtrack {
namespace {

constexpr double kRoomHalf = 4.0;     // walls at x, y = +-4 m
constexpr double kRoomHeight = 3.0;   // ceiling, m
constexpr double kTile = 0.5;         // floor tile, m
constexpr double kGrout = 0.004;      // half width of a grout line, m
constexpr double kPanel = 1.2;        // wall panel width, m

// SplitMix64 finaliser: a hash of lattice coordinates for textures.
std::uint64_t Mix(std::uint64_t z) {
  z += 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}
double Hash01(std::int64_t i, std::int64_t j, std::uint64_t seed) {
  const std::uint64_t h = Mix(seed ^ Mix(static_cast<std::uint64_t>(i) * 0x632be59bd9b4e019ULL ^
                                         Mix(static_cast<std::uint64_t>(j))));
  return static_cast<double>(h >> 11) * (1.0 / 9007199254740992.0);
}
// Bilinear value noise in [0, 1) on a unit lattice.
double ValueNoise(double x, double y, std::uint64_t seed) {
  const double fx = std::floor(x), fy = std::floor(y);
  const auto ix = static_cast<std::int64_t>(fx), iy = static_cast<std::int64_t>(fy);
  double u = x - fx, v = y - fy;
  u = u * u * (3 - 2 * u);
  v = v * v * (3 - 2 * v);
  const double a = Hash01(ix, iy, seed), b = Hash01(ix + 1, iy, seed);
  const double c = Hash01(ix, iy + 1, seed), d = Hash01(ix + 1, iy + 1, seed);
  return (1 - v) * ((1 - u) * a + u * b) + v * ((1 - u) * c + u * d);
}

struct WallRect {
  double s0, s1, z0, z1;
  Eigen::Vector3d rgb;
};

struct Lab {
  std::uint64_t seed;
  std::vector<WallRect> rects[4];  // walls +x, -x, +y, -y

  explicit Lab(std::uint64_t s) : seed(s) {
    for (int w = 0; w < 4; ++w) {
      SeededRandom random(DeriveSeed(seed, "lab_wall", kEveryFrame, static_cast<std::uint64_t>(w)));
      for (int k = 0; k < 3; ++k) {
        WallRect r;
        const double width = random.Uniform(0.6, 1.6);
        r.s0 = random.Uniform(-3.6, 3.6 - width);
        r.s1 = r.s0 + width;
        r.z0 = random.Uniform(0.0, 0.9);
        r.z1 = std::min(kRoomHeight - 0.2, r.z0 + random.Uniform(0.6, 2.0));
        // One in three dark (doors, cupboards: as dark as the suit), the others coloured posters.
        if (k == 0) {
          const double g = random.Uniform(30, 70);
          r.rgb = Eigen::Vector3d(g, g * random.Uniform(0.9, 1.1), g * random.Uniform(0.9, 1.2));
        } else {
          r.rgb = Eigen::Vector3d(random.Uniform(60, 230), random.Uniform(60, 230), random.Uniform(60, 230));
        }
        rects[w].push_back(r);
      }
    }
  }

  Eigen::Vector3d Floor(double x, double y) const {
    const double tx = std::floor(x / kTile), ty = std::floor(y / kTile);
    const double tone = 140.0 + 30.0 * (Hash01(static_cast<std::int64_t>(tx), static_cast<std::int64_t>(ty), seed) - 0.5);
    const double mottle = 14.0 * (ValueNoise(x / 0.03, y / 0.03, seed + 1) - 0.5) +
                          10.0 * (ValueNoise(x / 0.2, y / 0.2, seed + 2) - 0.5);
    const double fx = x - tx * kTile, fy = y - ty * kTile;
    const double edge = std::min(std::min(fx, kTile - fx), std::min(fy, kTile - fy));
    double g = edge < kGrout ? 75.0 : tone + mottle;
    // Light pool under the ceiling lights, darker towards the walls.
    g *= 0.8 + 0.3 * std::exp(-(x * x + y * y) / (2.0 * 2.5 * 2.5));
    return Eigen::Vector3d(g * 1.03, g, g * 0.95);
  }

  Eigen::Vector3d Wall(int wall, double s, double z) const {
    double g;
    const double panel = std::floor(s / kPanel);
    const auto pi = static_cast<std::int64_t>(panel);
    const double fs = s - panel * kPanel;
    g = 175.0 + 10.0 * ((pi & 1) ? 1.0 : -1.0) + 12.0 * (Hash01(pi, wall, seed + 3) - 0.5) +
        8.0 * (ValueNoise(s / 0.1, z / 0.1, seed + 4 + wall) - 0.5);
    Eigen::Vector3d rgb(g, g * 0.99, g * 0.96);
    if (fs < 0.005 || fs > kPanel - 0.005) rgb *= 0.7;                        // panel seams
    if (z > 0.98 && z < 1.04) rgb = Eigen::Vector3d(95, 90, 85);               // rail
    for (const WallRect& r : rects[wall]) {
      if (s >= r.s0 && s < r.s1 && z >= r.z0 && z < r.z1) {
        rgb = r.rgb;
        // A frame and a texture inside, so rectangles are not flat patches.
        if (s - r.s0 < 0.03 || r.s1 - s < 0.03 || z - r.z0 < 0.03 || r.z1 - z < 0.03) rgb *= 0.6;
        rgb *= 0.9 + 0.2 * ValueNoise(s / 0.05, z / 0.05, seed + 20 + wall);
      }
    }
    if (z < 0.12) rgb = Eigen::Vector3d(50, 48, 46);                          // skirting board
    return rgb * (0.8 + 0.25 * z / kRoomHeight);
  }

  Eigen::Vector3d Ceiling(double x, double y) const {
    const double fx = x - 2.0 * std::floor(x / 2.0), fy = y - 2.0 * std::floor(y / 2.0);
    const bool light = fx > 0.7 && fx < 1.3 && fy > 0.4 && fy < 1.6;
    return light ? Eigen::Vector3d(250, 250, 245) : Eigen::Vector3d(205, 205, 200);
  }

  Eigen::Vector3d Trace(const Ray3d& ray) const {
    const Eigen::Vector3d& o = ray.origin;
    const Eigen::Vector3d& d = ray.direction;
    double best = std::numeric_limits<double>::infinity();
    int hit = -1;
    auto consider = [&](double t, int what) {
      if (t > 1e-6 && t < best) {
        const Eigen::Vector3d p = o + t * d;
        const double eps = 1e-6;
        if (std::abs(p.x()) <= kRoomHalf + eps && std::abs(p.y()) <= kRoomHalf + eps && p.z() >= -eps &&
            p.z() <= kRoomHeight + eps) {
          best = t;
          hit = what;
        }
      }
    };
    if (d.z() != 0) {
      consider(-o.z() / d.z(), 0);
      consider((kRoomHeight - o.z()) / d.z(), 1);
    }
    if (d.x() != 0) {
      consider((kRoomHalf - o.x()) / d.x(), 2);
      consider((-kRoomHalf - o.x()) / d.x(), 3);
    }
    if (d.y() != 0) {
      consider((kRoomHalf - o.y()) / d.y(), 4);
      consider((-kRoomHalf - o.y()) / d.y(), 5);
    }
    if (hit < 0) return Eigen::Vector3d(120, 120, 120);
    const Eigen::Vector3d p = o + best * d;
    switch (hit) {
      case 0: return Floor(p.x(), p.y());
      case 1: return Ceiling(p.x(), p.y());
      case 2: return Wall(0, p.y(), p.z());
      case 3: return Wall(1, -p.y(), p.z());
      case 4: return Wall(2, -p.x(), p.z());
      default: return Wall(3, p.x(), p.z());
    }
  }
};

}  // namespace

ImageF RenderLabBackground(const Camera& camera, int supersample, std::uint64_t seed) {
  LEGTRACK_CHECK(supersample >= 1) << supersample;
  const Lab lab(seed);
  ImageF image(camera.width, camera.height, 3, 0.0f);
  const int s = supersample;
  for (int y = 0; y < camera.height; ++y) {
    for (int x = 0; x < camera.width; ++x) {
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      for (int j = 0; j < s; ++j) {
        for (int i = 0; i < s; ++i) {
          const Eigen::Vector2d pixel(x + (i + 0.5) / s - 0.5, y + (j + 0.5) / s - 0.5);
          Ray3d ray;
          if (camera.PixelToRay(pixel, &ray) == UndistortStatus::kConverged) {
            sum += lab.Trace(ray);
          } else {
            sum += Eigen::Vector3d(120, 120, 120);  // outside the lens model's valid field: neutral
          }
        }
      }
      Eigen::Map<Eigen::Vector3f>(image.Pixel(x, y)) = (sum / (s * s)).cast<float>();
    }
  }
  return image;
}

ViewRenderer::ViewRenderer(const SubjectBody& body, int supersample) : body_(body), supersample_(supersample) {
  LEGTRACK_CHECK(supersample >= 1 && supersample % 2 == 1) << "supersample must be odd, got " << supersample;
  RasterOptions options;
  options.triangle_ids = true;
  options.segment_ids = true;
  options.mask = true;
  options.shading = true;
  options.near = 0.05;
  options.cull = CullMode::kBack;
  options.shading_options.ambient = 0.55;
  options.shading_options.diffuse = 0.45;
  options.shading_options.background = Bgr8::FromRgb(0, 0, 0);
  for (const auto& rgb : body.segment_albedo()) {
    options.shading_options.segment_colours.push_back(
        Bgr8::FromRgb(static_cast<uint8_t>(rgb[0]), static_cast<uint8_t>(rgb[1]), static_cast<uint8_t>(rgb[2])));
  }
  rasterizer_.SetOptions(options);
}

void ViewRenderer::Render(const Camera& camera, const std::vector<Eigen::Vector3d>& vertices, const ImageF& background,
                          double gain, RenderedView* view) {
  const int s = supersample_;
  const int w = camera.width, h = camera.height;
  LEGTRACK_CHECK(background.width == w && background.height == h && background.channels == 3) << "background size";
  const size_t n = vertices.size();
  pixels_.resize(n);
  depths_.resize(n);
  normals_cam_.resize(n);
  ComputeVertexNormals(vertices, body_.triangles(), &normals_world_);
  const Eigen::Matrix3d& R = camera.cam_from_world.rotation;
  for (size_t v = 0; v < n; ++v) {
    const Eigen::Vector3d p_cam = camera.cam_from_world * vertices[v];
    Eigen::Vector2d pixel;
    if (camera.ProjectPointInCam(p_cam, &pixel)) {
      pixels_[v] = (pixel + Eigen::Vector2d::Constant(0.5)) * s - Eigen::Vector2d::Constant(0.5);
      depths_[v] = p_cam.z();
    } else {
      pixels_[v].setZero();
      depths_[v] = -1.0;  // behind the camera: the rasteriser skips its triangles
    }
    normals_cam_[v] = R * normals_world_[v];
  }
  RasterMesh mesh;
  mesh.pixels = pixels_;
  mesh.depths = depths_;
  mesh.triangles = body_.triangles();
  mesh.normals_in_cam = normals_cam_;
  const RasterStats& stats = rasterizer_.Render(mesh, w * s, h * s);
  const ImageU8& fine_mask = rasterizer_.mask();
  const ImageU8& shaded = rasterizer_.shaded();
  const ImageI32& fine_triangles = rasterizer_.triangle_ids();
  const ImageI32& fine_segments = rasterizer_.segment_ids();

  auto to8 = [](double v) { return static_cast<uint8_t>(std::clamp(std::lround(v), 0L, 255L)); };
  view->image.Resize(w, h, 3);
  view->background.Resize(w, h, 3);
  view->coverage.Resize(w, h, 1, 0);
  view->leg_mask.Resize(w, h, 1, 0);
  view->body_mask.Resize(w, h, 1, 0);
  view->triangle_ids.Resize(w, h, 1, -1);
  view->segment_ids.Resize(w, h, 1, -1);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const Eigen::Map<const Eigen::Vector3f> b(background.Pixel(x, y));
      const Bgr8 lit = Bgr8::FromRgb(to8(gain * b.x()), to8(gain * b.y()), to8(gain * b.z()));
      view->background.SetBgr(x, y, lit);
      view->image.SetBgr(x, y, lit);
    }
  }
  if (stats.dirty_x0 >= stats.dirty_x1 || stats.dirty_y0 >= stats.dirty_y1) return;
  // Pixels whose samples may be covered.
  const int x0 = std::max(0, stats.dirty_x0 / s), x1 = std::min(w, (stats.dirty_x1 + s - 1) / s);
  const int y0 = std::max(0, stats.dirty_y0 / s), y1 = std::min(h, (stats.dirty_y1 + s - 1) / s);
  const int half = s / 2;
  for (int y = y0; y < y1; ++y) {
    for (int x = x0; x < x1; ++x) {
      int covered = 0;
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      for (int j = 0; j < s; ++j) {
        const int fy = y * s + j;
        for (int i = 0; i < s; ++i) {
          const int fx = x * s + i;
          if (fine_mask.At(fx, fy) != 0) {
            const Bgr8 c = shaded.Bgr(fx, fy);
            sum += Eigen::Vector3d(c.r, c.g, c.b);
            ++covered;
          }
        }
      }
      if (covered == 0) continue;
      const Eigen::Map<const Eigen::Vector3f> b(background.Pixel(x, y));
      sum += static_cast<double>(s * s - covered) * b.cast<double>();
      sum *= gain / (s * s);
      view->image.SetBgr(x, y, Bgr8::FromRgb(to8(sum.x()), to8(sum.y()), to8(sum.z())));
      view->coverage.At(x, y) = to8(255.0 * covered / (s * s));
      const int triangle = fine_triangles.At(x * s + half, y * s + half);
      if (triangle >= 0) {
        const int segment = fine_segments.At(x * s + half, y * s + half);
        view->triangle_ids.At(x, y) = triangle;
        view->segment_ids.At(x, y) = segment;
        view->body_mask.At(x, y) = 255;
        if (body_.IsLegSegment(segment)) view->leg_mask.At(x, y) = 255;
      }
    }
  }
}

}  // namespace legtrack
