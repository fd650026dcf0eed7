// Closed primitives to build scenes from (core/tri_mesh.h meshes, every triangle in segment 0) and
// per-vertex normals for shading.
//
// Orientation: every primitive is outward-oriented, i.e. for a triangle (a, b, c) the normal
// (b - a) x (c - a) points out of the solid (see render/rasterizer.h for what that means on screen).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <vector>

#include "core/tri_mesh.h"

namespace legtrack {

// Icosphere: an icosahedron subdivided `subdivisions` times (20 * 4^s triangles: s = 4 gives 5,120),
// vertices on the sphere. Nearly uniform triangles, so silhouettes approach the true outline evenly.
TriMesh MakeIcosphere(const Eigen::Vector3d& centre, double radius, int subdivisions);

// Axis-aligned box [min, max], 12 triangles.
TriMesh MakeBox(const Eigen::Vector3d& min, const Eigen::Vector3d& max);

// Capsule along the z axis of its own frame from `base` (centre of the lower cap) `length` up,
// radius `radius`: `segments` vertices around, `rings_per_cap` rings per hemisphere, `body_rings` + 1
// rings on the cylinder. Triangles: 2 * segments * (2 * rings_per_cap + body_rings - 1).
TriMesh MakeCapsule(const Eigen::Vector3d& base, double radius, double length, int segments, int rings_per_cap,
                    int body_rings);

// Area-weighted unit vertex normals of an outward-oriented mesh, in the frame of `vertices`. Writes
// into *normals (resized; reuse the vector across frames to avoid allocation). Vertices of no or only
// degenerate triangles get (0, 0, 0).
void ComputeVertexNormals(std::span<const Eigen::Vector3d> vertices, std::span<const MeshTriangle> triangles,
                          std::vector<Eigen::Vector3d>* normals);

}  // namespace legtrack
