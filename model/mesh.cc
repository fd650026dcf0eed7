#include "model/mesh.h"

#include <algorithm>
#include <cstdint>
#include <map>
#include <set>
#include <sstream>
#include <utility>
#include <vector>

namespace legtrack {

std::string SegmentMeshReport::ToString() const {
  std::ostringstream out;
  out << num_vertices << " vertices, " << num_triangles << " triangles, " << num_non_manifold_edges
      << " non-manifold edges, " << num_inconsistent_edges << " inconsistently oriented edges, "
      << num_unused_vertices << " unused vertices, volume " << signed_volume << " m^3, Euler characteristic "
      << euler_characteristic;
  return out.str();
}

SegmentMeshReport CheckSegmentMesh(const SurfaceMesh& mesh, int segment) {
  SegmentMeshReport report;
  std::map<std::pair<int, int>, int> directed;    // (from, to) -> count
  std::map<std::pair<int, int>, int> undirected;  // (min, max) -> count
  std::set<int> used;
  for (const auto& tri : mesh.triangles) {
    if (mesh.vertex_segment[tri[0]] != segment) continue;
    ++report.num_triangles;
    const Eigen::Vector3d& a = mesh.vertices[tri[0]];
    const Eigen::Vector3d& b = mesh.vertices[tri[1]];
    const Eigen::Vector3d& c = mesh.vertices[tri[2]];
    report.signed_volume += a.dot(b.cross(c)) / 6.0;
    for (int e = 0; e < 3; ++e) {
      const int from = tri[e], to = tri[(e + 1) % 3];
      used.insert(from);
      ++directed[{from, to}];
      ++undirected[{std::min(from, to), std::max(from, to)}];
    }
  }
  for (const auto& [edge, count] : undirected) {
    if (count != 2) ++report.num_non_manifold_edges;
  }
  for (const auto& [edge, count] : directed) {
    if (count > 1) ++report.num_inconsistent_edges;
  }
  for (size_t v = 0; v < mesh.vertex_segment.size(); ++v) {
    if (mesh.vertex_segment[v] != segment) continue;
    ++report.num_vertices;
    if (!used.count(static_cast<int>(v))) ++report.num_unused_vertices;
  }
  report.euler_characteristic =
      report.num_vertices - static_cast<int>(undirected.size()) + report.num_triangles;
  return report;
}

}  // namespace legtrack
