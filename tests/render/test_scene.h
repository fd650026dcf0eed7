// Test-only pinhole camera, scenes and a brute-force ray caster: the independent reference the
// rasteriser is checked against.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <limits>
#include <random>
#include <vector>

#include "render/mesh.h"
#include "render/rasterizer.h"

namespace legtrack::test {

// Undistorted pinhole in the camera frame (x right, y down, z forward), pixel centres at integers.
struct Pinhole {
  double fx = 520.0, fy = 480.0, cx = 317.3, cy = 241.7;
  Eigen::Vector2d Project(const Eigen::Vector3d& p) const {
    return Eigen::Vector2d(fx * p.x() / p.z() + cx, fy * p.y() / p.z() + cy);
  }
  // Ray direction through a pixel, with z = 1 (so a hit at parameter t has depth z = t).
  Eigen::Vector3d Ray(double u, double v) const { return Eigen::Vector3d((u - cx) / fx, (v - cy) / fy, 1.0); }
};

// A mesh projected through a Pinhole, with storage for the RasterMesh views.
struct Projected {
  TriMesh mesh;  // vertices in the camera frame
  std::vector<Eigen::Vector2d> pixels;
  std::vector<double> depths;
  std::vector<Eigen::Vector3d> normals;

  Projected(TriMesh m, const Pinhole& camera) : mesh(std::move(m)) {
    for (const Eigen::Vector3d& v : mesh.vertices) {
      pixels.push_back(camera.Project(v));
      depths.push_back(v.z());
    }
    ComputeVertexNormals(mesh.vertices, mesh.triangles, &normals);
  }
  RasterMesh View() const {
    RasterMesh r;
    r.pixels = pixels;
    r.depths = depths;
    r.triangles = mesh.triangles;
    r.positions = mesh.vertices;
    r.normals_in_cam = normals;
    return r;
  }
};

struct Hit {
  int triangle = -1;
  double t = std::numeric_limits<double>::infinity();  // = depth for Pinhole::Ray directions
  double u = 0, v = 0;                                 // Moeller-Trumbore barycentrics of b and c
};

// Moeller & Trumbore (1997), double precision, both sides.
inline bool IntersectRayTriangle(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, const Eigen::Vector3d& a,
                                 const Eigen::Vector3d& b, const Eigen::Vector3d& c, Hit* hit) {
  const Eigen::Vector3d e1 = b - a, e2 = c - a;
  const Eigen::Vector3d p = dir.cross(e2);
  const double det = e1.dot(p);
  if (std::abs(det) < 1e-300) return false;
  const double inv = 1.0 / det;
  const Eigen::Vector3d s = origin - a;
  const double u = s.dot(p) * inv;
  if (u < 0.0 || u > 1.0) return false;
  const Eigen::Vector3d q = s.cross(e1);
  const double v = dir.dot(q) * inv;
  if (v < 0.0 || u + v > 1.0) return false;
  const double t = e2.dot(q) * inv;
  if (!(t > 0.0)) return false;
  hit->t = t;
  hit->u = u;
  hit->v = v;
  return true;
}

// Distance from point p to segment ab (2-D).
inline double SegmentDistance(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double s = std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
  return (a + s * ab - p).norm();
}

// Sphere + box in front of it + a soup of random, mutually intersecting triangles; camera frame.
inline TriMesh MakeOcclusionScene(int num_soup_triangles, uint32_t seed) {
  TriMesh scene = MakeIcosphere(Eigen::Vector3d(0.15, 0.05, 3.0), 0.6, 2);
  scene.Append(MakeBox(Eigen::Vector3d(-0.7, -0.5, 2.2), Eigen::Vector3d(-0.05, 0.15, 2.7)), 1);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> ux(-1.2, 1.2), uy(-0.9, 0.9), uz(1.6, 4.5), ud(-0.35, 0.35);
  TriMesh soup;
  for (int i = 0; i < num_soup_triangles; ++i) {
    const Eigen::Vector3d c(ux(rng), uy(rng), uz(rng));
    const int base = static_cast<int>(soup.vertices.size());
    for (int k = 0; k < 3; ++k) soup.vertices.push_back(c + Eigen::Vector3d(ud(rng), ud(rng), ud(rng)));
    soup.triangles.emplace_back(base, base + 1, base + 2);
  }
  scene.Append(soup, 2);
  return scene;
}

}  // namespace legtrack::test
