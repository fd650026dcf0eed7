// Triangle meshes as PLY files (read through PCL, written here; PCL stays inside mesh_ply.cc).
//
// Written files hold `element vertex` with float x, y, z and uchar red, green, blue, and
// `element face` with `list uchar int vertex_indices`: MeshLab and Blender open them. The colour
// encodes the vertex's segment (SegmentColour below), so each segment shows in its own colour and
// the segment ids survive the file; a reader also accepts an integer vertex property `segment`.
// Coordinates are single precision in the file: a mesh whose coordinates are floats rereads exactly.
#pragma once

#include <Eigen/Core>
#include <array>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "core/tri_mesh.h"

namespace legtrack {

enum class PlyEncoding { kBinary, kAscii };
std::string PlyEncodingToString(PlyEncoding value);
// InputError naming `where`, the value and the accepted names.
PlyEncoding StringToPlyEncoding(const std::string& value, const std::string& where = "");

// A mesh as read: each triangle's segment is its first vertex's segment id (0 without ids).
struct PlyMesh : TriMesh {
  // Per-vertex segment id; empty when the file has neither segment colours nor a segment property.
  std::vector<int> vertex_segment;
};

// Distinct colour of segment id `segment` (0..63): the palette the writer uses.
std::array<unsigned char, 3> SegmentColour(int segment);

// Writes atomically (the triangles' vertex indices; their segments are the vertices'). `vertex_segment` is empty or one id in [0, 64) per vertex (empty: all grey,
// read back as no ids). Throws InputError naming `path` when the file cannot be written whole (a
// full disk included): then no file is left at `path` (nor its temporary).
void WritePlyMesh(const std::filesystem::path& path, std::span<const Eigen::Vector3d> vertices,
                  std::span<const MeshTriangle> triangles, std::span<const int> vertex_segment,
                  PlyEncoding encoding = PlyEncoding::kBinary);

// The size in bytes of the binary file WritePlyMesh writes (the ASCII one is at most about 3 times it).
size_t PlyMeshBinaryBytes(size_t num_vertices, size_t num_triangles, bool segment_colours);

// Reads a PLY mesh (ASCII or binary; faces must be triangles). InputError naming the file for an
// unreadable file, a non-triangle face or an index out of range. Colours outside the palette (a
// repainted mesh) give no segment ids (vertex_segment empty).
PlyMesh ReadPlyMesh(const std::filesystem::path& path);

}  // namespace legtrack
