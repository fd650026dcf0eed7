#include "render/picture.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>

#include "core/error.h"

namespace legtrack {

Rigid3d LookAtView::CamFromWorld() const {
  const Eigen::Vector3d forward = target - eye;
  if (!(forward.norm() > 0.0)) ThrowInputError("LookAtView", "eye and target coincide");
  const Eigen::Vector3d z = forward.normalized();
  const Eigen::Vector3d x_raw = z.cross(up);  // camera x: right; y = z x x: down (against up)
  if (!(x_raw.norm() > 1e-9 * up.norm()) || up.norm() == 0.0) {
    ThrowInputError("LookAtView", "up is zero or parallel to the viewing direction", "Choose another up vector.");
  }
  const Eigen::Vector3d x = x_raw.normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d world_from_cam_rotation;
  world_from_cam_rotation << x, y, z;
  const Eigen::Matrix3d r = world_from_cam_rotation.transpose();
  return Rigid3d(r, -(r * eye));
}

double LookAtView::FocalLength() const { return 0.5 * height / std::tan(0.5 * vertical_fov); }

LookAtView FramingView(const std::vector<TriMesh>& meshes, const Eigen::Vector3d& direction_in_world, int width,
                       int height, double fill, const Eigen::Vector3d& up, double vertical_fov) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (const TriMesh& mesh : meshes) {
    for (const Eigen::Vector3d& v : mesh.vertices) {
      lo = lo.cwiseMin(v);
      hi = hi.cwiseMax(v);
    }
  }
  if (!(lo.array() <= hi.array()).all()) ThrowInputError("FramingView", "the meshes have no vertices");
  if (!(direction_in_world.norm() > 0.0)) ThrowInputError("FramingView", "direction is zero");
  if (!(fill > 0.0 && fill <= 1.0)) ThrowInputError("FramingView", "fill must be in (0, 1]");
  LookAtView view;
  view.width = width;
  view.height = height;
  view.up = up;
  view.vertical_fov = vertical_fov;
  view.target = 0.5 * (lo + hi);
  const double radius = std::max(0.5 * (hi - lo).norm(), 1e-6);
  // Half-angle of the smaller image side; the sphere's angular radius asin(r / d) must fill `fill` of it.
  const double half_vertical = 0.5 * vertical_fov;
  const double half_horizontal = std::atan(std::tan(half_vertical) * width / std::max(height, 1));
  const double half_angle = std::atan(fill * std::tan(std::min(half_vertical, half_horizontal)));
  const double distance = radius / std::sin(half_angle);
  view.eye = view.target - distance * direction_in_world.normalized();
  return view;
}

void PictureOptions::Validate() const {
  if (supersample < 1 || supersample > 8) {
    ThrowInputError("PictureOptions.supersample = " + std::to_string(supersample), "must be in [1, 8]");
  }
  if (!(near > 0.0) || !std::isfinite(near)) {
    std::ostringstream where;
    where << "PictureOptions.near = " << near;
    ThrowInputError(where.str(), "must be a finite depth > 0 (metres)");
  }
}

ImageU8 RenderPicture(const std::vector<TriMesh>& meshes, const LookAtView& view, const PictureOptions& options) {
  if (view.width <= 0 || view.height <= 0) ThrowInputError("LookAtView", "picture size must be positive");
  if (!(view.vertical_fov > 0.0 && view.vertical_fov < 3.14)) {
    ThrowInputError("LookAtView", "vertical_fov = " + std::to_string(view.vertical_fov) + " rad, expected (0, pi)");
  }
  options.Validate();
  const int ss = options.supersample;
  const int w = view.width * ss, h = view.height * ss;
  const Rigid3d cam_from_world = view.CamFromWorld();
  const double f = view.FocalLength() * ss;
  const double cx = 0.5 * (w - 1), cy = 0.5 * (h - 1);

  // Flatten all meshes into one (flat shading: unshared vertices so each triangle has its own normal).
  std::vector<Eigen::Vector2d> pixels;
  std::vector<double> depths;
  std::vector<MeshTriangle> triangles;
  std::vector<Eigen::Vector3d> normals_in_cam;
  std::vector<Eigen::Vector3d> mesh_normals;
  auto add_vertex = [&](const Eigen::Vector3d& point_in_world, const Eigen::Vector3d& normal_in_world) {
    const Eigen::Vector3d p = cam_from_world * point_in_world;
    pixels.emplace_back(f * p.x() / p.z() + cx, f * p.y() / p.z() + cy);
    depths.push_back(p.z());
    normals_in_cam.push_back(cam_from_world.rotation * normal_in_world);
    return static_cast<int>(depths.size()) - 1;
  };
  for (const TriMesh& mesh : meshes) {
    for (const MeshTriangle& t : mesh.triangles) {
      for (int k = 0; k < 3; ++k) {
        if (t[k] < 0 || static_cast<size_t>(t[k]) >= mesh.vertices.size()) {
          ThrowInputError("TriMesh", "vertex index " + std::to_string(t[k]) + " out of range");
        }
      }
    }
    if (options.smooth_normals) {
      ComputeVertexNormals(mesh.vertices, mesh.triangles, &mesh_normals);
      const int offset = static_cast<int>(depths.size());
      for (size_t v = 0; v < mesh.vertices.size(); ++v) add_vertex(mesh.vertices[v], mesh_normals[v]);
      for (const MeshTriangle& t : mesh.triangles) {
        triangles.emplace_back(t[0] + offset, t[1] + offset, t[2] + offset, t.segment);
      }
    } else {
      for (const MeshTriangle& t : mesh.triangles) {
        const Eigen::Vector3d& a = mesh.vertices[t[0]];
        const Eigen::Vector3d& b = mesh.vertices[t[1]];
        const Eigen::Vector3d& c = mesh.vertices[t[2]];
        const Eigen::Vector3d n = (b - a).cross(c - a).normalized();
        const int i = add_vertex(a, n), j = add_vertex(b, n), k = add_vertex(c, n);
        triangles.emplace_back(i, j, k, t.segment);
      }
    }
  }
  // Points behind the eye project to garbage; the near test below skips their triangles.

  RasterOptions ro;
  ro.depth = true;
  ro.triangle_ids = false;
  ro.mask = false;
  ro.shading = true;
  ro.near = options.near;
  ro.shading_options = options.shading;
  Rasterizer rasterizer(ro);
  RasterMesh rm;
  rm.pixels = pixels;
  rm.depths = depths;
  rm.triangles = triangles;
  rm.normals_in_cam = normals_in_cam;
  rasterizer.Render(rm, w, h);
  const ImageU8& big = rasterizer.shaded();
  if (ss == 1) return big;

  ImageU8 picture(view.width, view.height, 3);
  const int n = ss * ss;
  for (int y = 0; y < view.height; ++y) {
    for (int x = 0; x < view.width; ++x) {
      int sum[3] = {0, 0, 0};  // B, G, R
      for (int j = 0; j < ss; ++j) {
        const uint8_t* row = big.Pixel(x * ss, y * ss + j);
        for (int i = 0; i < 3 * ss; ++i) sum[i % 3] += row[i];
      }
      uint8_t* out = picture.Pixel(x, y);
      for (int c = 0; c < 3; ++c) out[c] = static_cast<uint8_t>((sum[c] + n / 2) / n);
    }
  }
  return picture;
}

ImageU8 TileImages(const std::vector<ImageU8>& pictures, int columns, int gap, Bgr8 gap_colour) {
  if (columns < 1) ThrowInputError("TileImages", "columns = " + std::to_string(columns) + ", expected >= 1");
  if (gap < 0) ThrowInputError("TileImages", "gap = " + std::to_string(gap) + ", expected >= 0");
  if (pictures.empty()) return ImageU8();
  int cell_w = 0, cell_h = 0;
  for (const ImageU8& p : pictures) {
    cell_w = std::max(cell_w, p.width);
    cell_h = std::max(cell_h, p.height);
  }
  const int n = static_cast<int>(pictures.size());
  const int cols = std::min(columns, n);
  const int rows = (n + cols - 1) / cols;
  ImageU8 out = MakeBgrImage(gap + cols * (cell_w + gap), gap + rows * (cell_h + gap), gap_colour);
  for (int i = 0; i < n; ++i) {
    const int ox = gap + (i % cols) * (cell_w + gap), oy = gap + (i / cols) * (cell_h + gap);
    const ImageU8& p = pictures[i];
    LEGTRACK_CHECK(p.channels == 3) << "TileImages: picture " << i << " is not BGR";
    for (int y = 0; y < p.height; ++y) std::copy(p.Row(y), p.Row(y) + p.Stride(), out.Pixel(ox, oy + y));
  }
  return out;
}

}  // namespace legtrack
