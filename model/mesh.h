// Checks on the model's surface mesh: closed, 2-manifold and outward-oriented per segment.
#pragma once

#include <Eigen/Core>
#include <string>

#include "model/leg_model.h"

namespace legtrack {

// Topology of the triangles of one segment.
struct SegmentMeshReport {
  int num_vertices = 0;   // vertices bound to the segment
  int num_triangles = 0;
  // Undirected edges used by a number of triangles other than two (0 for a closed 2-manifold).
  int num_non_manifold_edges = 0;
  // Directed edges used twice: two neighbours disagree on orientation (0 when consistent).
  int num_inconsistent_edges = 0;
  // Vertices bound to the segment that no triangle uses.
  int num_unused_vertices = 0;
  // Enclosed volume by the divergence theorem, m^3 (> 0 when the normals point outward).
  double signed_volume = 0.0;
  // Euler characteristic V - E + F (2 for a closed surface of sphere topology).
  int euler_characteristic = 0;

  bool IsClosedManifold() const {
    return num_triangles > 0 && num_non_manifold_edges == 0 && num_inconsistent_edges == 0 &&
           num_unused_vertices == 0 && signed_volume > 0.0;
  }
  std::string ToString() const;
};

// Report for the triangles of `segment` (vertices in the mesh's own frame, the pelvis zero frame).
SegmentMeshReport CheckSegmentMesh(const SurfaceMesh& mesh, int segment);

}  // namespace legtrack
