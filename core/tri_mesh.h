// The project's one triangle mesh: the leg model's surface (model/leg_model.h SurfaceMesh), posed
// meshes (model/kinematics.h PoseMeshInto), the simulator's body and the renderer's primitives
// (render/mesh.h); the rasteriser (render/rasterizer.h RasterMesh) draws its triangles as they are.
//
// Orientation: outward, i.e. for a triangle (a, b, c) the normal (b - a) x (c - a) points out of the
// solid.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <vector>

namespace legtrack {

// One triangle: three vertex indices and the id of the segment (body part) it belongs to.
struct MeshTriangle {
  std::array<int32_t, 3> vertices{};  // indices into the mesh's vertices, (a, b, c)
  int32_t segment = 0;                // >= 0: the model's segment index, or the caller's part id

  MeshTriangle() = default;
  MeshTriangle(int32_t a, int32_t b, int32_t c, int32_t segment_id = 0) : vertices{a, b, c}, segment(segment_id) {}

  int32_t operator[](int corner) const { return vertices[corner]; }
  int32_t& operator[](int corner) { return vertices[corner]; }
  friend bool operator==(const MeshTriangle&, const MeshTriangle&) = default;
};
// Plain data of 16 bytes: meshes compare and copy as bytes (the rasteriser's edge-table check).
static_assert(sizeof(MeshTriangle) == 16);

struct TriMesh {
  std::vector<Eigen::Vector3d> vertices;  // metres, in the frame the mesh is given in
  std::vector<MeshTriangle> triangles;

  // Appends `other`, its vertex indices shifted, keeping its triangles' segments.
  void Append(const TriMesh& other) { AppendWith(other, nullptr); }
  // The same with every appended triangle in `segment`.
  void Append(const TriMesh& other, int32_t segment) { AppendWith(other, &segment); }

  friend bool operator==(const TriMesh&, const TriMesh&) = default;

 private:
  void AppendWith(const TriMesh& other, const int32_t* segment) {
    const auto offset = static_cast<int32_t>(vertices.size());
    vertices.insert(vertices.end(), other.vertices.begin(), other.vertices.end());
    for (const MeshTriangle& t : other.triangles) {
      triangles.emplace_back(t[0] + offset, t[1] + offset, t[2] + offset, segment != nullptr ? *segment : t.segment);
    }
  }
};

}  // namespace legtrack
