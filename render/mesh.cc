#include "render/mesh.h"

#include <Eigen/Geometry>
#include <cmath>
#include <map>
#include <numbers>
#include <utility>

#include "core/error.h"

namespace legtrack {

TriMesh MakeIcosphere(const Eigen::Vector3d& centre, double radius, int subdivisions) {
  LEGTRACK_CHECK(subdivisions >= 0 && subdivisions <= 8) << "subdivisions " << subdivisions;
  const double p = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d> v = {{-1, p, 0}, {1, p, 0}, {-1, -p, 0}, {1, -p, 0}, {0, -1, p}, {0, 1, p},
                                    {0, -1, -p}, {0, 1, -p}, {p, 0, -1}, {p, 0, 1}, {-p, 0, -1}, {-p, 0, 1}};
  for (Eigen::Vector3d& x : v) x.normalize();
  std::vector<Eigen::Vector3i> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                    {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                    {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                    {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (int s = 0; s < subdivisions; ++s) {
    std::map<std::pair<int, int>, int> midpoint;
    auto mid = [&](int a, int b) {
      const std::pair<int, int> key = std::minmax(a, b);
      auto it = midpoint.find(key);
      if (it != midpoint.end()) return it->second;
      v.push_back((v[a] + v[b]).normalized());
      midpoint.emplace(key, static_cast<int>(v.size()) - 1);
      return static_cast<int>(v.size()) - 1;
    };
    std::vector<Eigen::Vector3i> next;
    next.reserve(f.size() * 4);
    for (const Eigen::Vector3i& t : f) {
      const int ab = mid(t[0], t[1]), bc = mid(t[1], t[2]), ca = mid(t[2], t[0]);
      next.emplace_back(t[0], ab, ca);
      next.emplace_back(t[1], bc, ab);
      next.emplace_back(t[2], ca, bc);
      next.emplace_back(ab, bc, ca);
    }
    f = std::move(next);
  }
  TriMesh mesh;
  mesh.vertices.reserve(v.size());
  for (const Eigen::Vector3d& x : v) mesh.vertices.push_back(centre + radius * x);
  mesh.triangles.reserve(f.size());
  for (const Eigen::Vector3i& t : f) mesh.triangles.emplace_back(t[0], t[1], t[2]);
  return mesh;
}

TriMesh MakeBox(const Eigen::Vector3d& min, const Eigen::Vector3d& max) {
  TriMesh mesh;
  for (int i = 0; i < 8; ++i) {
    mesh.vertices.emplace_back((i & 1) ? max.x() : min.x(), (i & 2) ? max.y() : min.y(),
                               (i & 4) ? max.z() : min.z());
  }
  // Two outward triangles per face (vertex bit 0 = x, 1 = y, 2 = z).
  mesh.triangles = {{0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6},   // z = min, z = max
                    {0, 1, 5}, {0, 5, 4}, {2, 6, 7}, {2, 7, 3},   // y = min, y = max
                    {0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}};  // x = min, x = max
  return mesh;
}

TriMesh MakeCapsule(const Eigen::Vector3d& base, double radius, double length, int segments, int rings_per_cap,
                    int body_rings) {
  LEGTRACK_CHECK(segments >= 3 && rings_per_cap >= 1 && body_rings >= 1)
      << segments << " " << rings_per_cap << " " << body_rings;
  TriMesh mesh;
  // Rings from the bottom pole to the top pole; the poles are single vertices.
  std::vector<std::pair<double, double>> rings;  // (z, ring radius)
  for (int i = 1; i <= rings_per_cap; ++i) {
    const double a = -std::numbers::pi / 2 + std::numbers::pi / 2 * i / rings_per_cap;
    rings.emplace_back(radius * std::sin(a), radius * std::cos(a));
  }
  for (int i = 1; i <= body_rings; ++i) rings.emplace_back(length * i / body_rings, radius);
  for (int i = 1; i < rings_per_cap; ++i) {
    const double a = std::numbers::pi / 2 * i / rings_per_cap;
    rings.emplace_back(length + radius * std::sin(a), radius * std::cos(a));
  }
  mesh.vertices.push_back(base + Eigen::Vector3d(0, 0, -radius));
  for (const auto& [z, r] : rings) {
    for (int s = 0; s < segments; ++s) {
      const double phi = 2.0 * std::numbers::pi * s / segments;
      mesh.vertices.push_back(base + Eigen::Vector3d(r * std::cos(phi), r * std::sin(phi), z));
    }
  }
  mesh.vertices.push_back(base + Eigen::Vector3d(0, 0, length + radius));
  const int top = static_cast<int>(mesh.vertices.size()) - 1;
  const int num_rings = static_cast<int>(rings.size());
  auto at = [segments](int ring, int s) { return 1 + ring * segments + (s % segments); };
  for (int s = 0; s < segments; ++s) mesh.triangles.emplace_back(0, at(0, s + 1), at(0, s));
  for (int r = 0; r + 1 < num_rings; ++r) {
    for (int s = 0; s < segments; ++s) {
      mesh.triangles.emplace_back(at(r, s), at(r, s + 1), at(r + 1, s + 1));
      mesh.triangles.emplace_back(at(r, s), at(r + 1, s + 1), at(r + 1, s));
    }
  }
  for (int s = 0; s < segments; ++s) mesh.triangles.emplace_back(top, at(num_rings - 1, s), at(num_rings - 1, s + 1));
  return mesh;
}

void ComputeVertexNormals(std::span<const Eigen::Vector3d> vertices, std::span<const MeshTriangle> triangles,
                          std::vector<Eigen::Vector3d>* normals) {
  normals->assign(vertices.size(), Eigen::Vector3d::Zero());
  for (const MeshTriangle& t : triangles) {
    // The cross product's length is twice the area: area weighting for free.
    const Eigen::Vector3d n = (vertices[t[1]] - vertices[t[0]]).cross(vertices[t[2]] - vertices[t[0]]);
    for (int k = 0; k < 3; ++k) (*normals)[t[k]] += n;
  }
  for (Eigen::Vector3d& n : *normals) {
    const double norm = n.norm();
    if (norm > 0.0) n /= norm;
  }
}

}  // namespace legtrack
