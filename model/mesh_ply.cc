// The project's only PCL translation unit for meshes: keep it small (PCL headers are heavy).
#include "model/mesh_ply.h"

#include <pcl/PolygonMesh.h>
#include <pcl/common/io.h>
#include <pcl/console/print.h>
#include <pcl/conversions.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_types.h>

#include <bit>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <mutex>

#include "core/atomic_file.h"
#include "core/enum_names.h"
#include "core/error.h"

namespace legtrack {
namespace {

constexpr EnumName<PlyEncoding> kPlyEncodingNames[] = {
    {PlyEncoding::kBinary, "binary"},
    {PlyEncoding::kAscii, "ascii"},
};

constexpr int kPaletteSize = 64;

void QuietPcl() {
  static std::once_flag once;
  std::call_once(once, [] { pcl::console::setVerbosityLevel(pcl::console::L_ERROR); });
}

const pcl::PCLPointField* FindField(const pcl::PCLPointCloud2& cloud, const std::string& name) {
  for (const auto& f : cloud.fields) {
    if (f.name == name) return &f;
  }
  return nullptr;
}

// Reads a numeric field of point i as double (int and float types).
bool ReadScalar(const pcl::PCLPointCloud2& cloud, const pcl::PCLPointField& field, size_t i, double* value) {
  const uint8_t* p = cloud.data.data() + i * cloud.point_step + field.offset;
  switch (field.datatype) {
    case pcl::PCLPointField::FLOAT32: {
      float v;
      std::memcpy(&v, p, sizeof v);
      *value = v;
      return true;
    }
    case pcl::PCLPointField::FLOAT64: {
      std::memcpy(value, p, sizeof(double));
      return true;
    }
    case pcl::PCLPointField::INT32: {
      int32_t v;
      std::memcpy(&v, p, sizeof v);
      *value = v;
      return true;
    }
    case pcl::PCLPointField::UINT32: {
      uint32_t v;
      std::memcpy(&v, p, sizeof v);
      *value = v;
      return true;
    }
    case pcl::PCLPointField::INT16: {
      int16_t v;
      std::memcpy(&v, p, sizeof v);
      *value = v;
      return true;
    }
    case pcl::PCLPointField::UINT16: {
      uint16_t v;
      std::memcpy(&v, p, sizeof v);
      *value = v;
      return true;
    }
    case pcl::PCLPointField::INT8: {
      int8_t v;
      std::memcpy(&v, p, sizeof v);
      *value = v;
      return true;
    }
    case pcl::PCLPointField::UINT8: {
      uint8_t v;
      std::memcpy(&v, p, sizeof v);
      *value = v;
      return true;
    }
    default:
      return false;
  }
}

// The header of the files WritePlyMesh writes.
std::string PlyHeader(PlyEncoding encoding, size_t num_vertices, size_t num_triangles, bool segment_colours) {
  std::string header = "ply\nformat ";
  header += encoding == PlyEncoding::kBinary ? "binary_little_endian 1.0\n" : "ascii 1.0\n";
  header += "comment legtrack leg model mesh: metres, vertex colour = segment (model/mesh_ply.h)\n";
  header += "element vertex " + std::to_string(num_vertices) + "\n";
  header += "property float x\nproperty float y\nproperty float z\n";
  if (segment_colours) header += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  header += "element face " + std::to_string(num_triangles) + "\n";
  header += "property list uchar int vertex_indices\nend_header\n";
  return header;
}

}  // namespace

std::string PlyEncodingToString(PlyEncoding value) { return EnumToName(kPlyEncodingNames, value); }

PlyEncoding StringToPlyEncoding(const std::string& value, const std::string& where) {
  return EnumFromName(kPlyEncodingNames, value, where, "PLY encoding");
}

std::array<unsigned char, 3> SegmentColour(int segment) {
  LEGTRACK_CHECK(segment >= 0 && segment < kPaletteSize) << "segment id " << segment;
  // Hues spaced by the golden angle, two saturation and two value levels: 64 distinct colours,
  // none of them grey.
  const double hue = std::fmod(segment * 0.6180339887498949 + 0.05, 1.0) * 6.0;
  const double saturation = (segment / 16) % 2 == 0 ? 0.65 : 0.40;
  const double value = (segment / 32) % 2 == 0 ? 0.92 : 0.70;
  const int sector = static_cast<int>(hue) % 6;
  const double f = hue - std::floor(hue);
  const double p = value * (1 - saturation), q = value * (1 - saturation * f), t = value * (1 - saturation * (1 - f));
  double r = 0, g = 0, b = 0;
  switch (sector) {
    case 0: r = value, g = t, b = p; break;
    case 1: r = q, g = value, b = p; break;
    case 2: r = p, g = value, b = t; break;
    case 3: r = p, g = q, b = value; break;
    case 4: r = t, g = p, b = value; break;
    default: r = value, g = p, b = q; break;
  }
  auto byte = [](double c) { return static_cast<unsigned char>(std::lround(c * 255.0)); };
  return {byte(r), byte(g), byte(b)};
}

size_t PlyMeshBinaryBytes(size_t num_vertices, size_t num_triangles, bool segment_colours) {
  return PlyHeader(PlyEncoding::kBinary, num_vertices, num_triangles, segment_colours).size() +
         num_vertices * (3 * sizeof(float) + (segment_colours ? 3 : 0)) +
         num_triangles * (1 + 3 * sizeof(int32_t));
}

void WritePlyMesh(const std::filesystem::path& path, std::span<const Eigen::Vector3d> vertices,
                  std::span<const MeshTriangle> triangles, std::span<const int> vertex_segment,
                  PlyEncoding encoding) {
  LEGTRACK_CHECK(vertex_segment.empty() || vertex_segment.size() == vertices.size());
  LEGTRACK_CHECK(!vertices.empty()) << "cannot write an empty mesh to " << path;
  const bool colours = !vertex_segment.empty();
  // Written here, not through PCL: PCL's writer does not check its stream, so a full disk left a
  // truncated mesh under a valid header. AtomicFileWriter checks every byte reached the file (and
  // names this file when not), and the reader (PCL) reads what this writes.
  AtomicFileWriter writer(path, /*binary=*/true);
  std::ostream& out = writer.stream();
  out << PlyHeader(encoding, vertices.size(), triangles.size(), colours);
  if (encoding == PlyEncoding::kBinary) {
    static_assert(std::endian::native == std::endian::little, "the PLY files are binary_little_endian");
    std::string buffer;
    buffer.reserve(vertices.size() * 15 + triangles.size() * 13);
    auto put = [&buffer](const auto& value) {
      buffer.append(reinterpret_cast<const char*>(&value), sizeof(value));
    };
    for (size_t i = 0; i < vertices.size(); ++i) {
      for (int axis = 0; axis < 3; ++axis) put(static_cast<float>(vertices[i][axis]));
      if (colours) {
        for (unsigned char c : SegmentColour(vertex_segment[i])) put(c);
      }
    }
    for (const auto& t : triangles) {
      put(static_cast<unsigned char>(3));
      for (int c = 0; c < 3; ++c) put(static_cast<int32_t>(t[c]));
    }
    out.write(buffer.data(), static_cast<std::streamsize>(buffer.size()));
  } else {
    char line[160];
    for (size_t i = 0; i < vertices.size(); ++i) {
      // Nine significant digits: every float rereads exactly.
      int n = std::snprintf(line, sizeof line, "%.9g %.9g %.9g", static_cast<float>(vertices[i].x()),
                            static_cast<float>(vertices[i].y()), static_cast<float>(vertices[i].z()));
      if (colours) {
        const auto c = SegmentColour(vertex_segment[i]);
        n += std::snprintf(line + n, sizeof line - n, " %d %d %d", c[0], c[1], c[2]);
      }
      out << line << "\n";
    }
    for (const auto& t : triangles) out << "3 " << t[0] << " " << t[1] << " " << t[2] << "\n";
  }
  writer.Commit();
}

PlyMesh ReadPlyMesh(const std::filesystem::path& path) {
  QuietPcl();
  const std::string where = path.string();
  if (!std::filesystem::is_regular_file(path)) ThrowInputError(where, "no such mesh file", "Check the path");
  pcl::PolygonMesh mesh;
  if (pcl::io::loadPLYFile(path.string(), mesh) < 0) {
    ThrowInputError(where, "cannot read as a PLY mesh", "Open it in MeshLab to check it");
  }
  const pcl::PCLPointCloud2& cloud = mesh.cloud;
  const size_t n = static_cast<size_t>(cloud.width) * cloud.height;
  const pcl::PCLPointField* fx = FindField(cloud, "x");
  const pcl::PCLPointField* fy = FindField(cloud, "y");
  const pcl::PCLPointField* fz = FindField(cloud, "z");
  if (!fx || !fy || !fz) ThrowInputError(where, "the vertices have no x, y, z properties");
  PlyMesh out;
  out.vertices.resize(n);
  for (size_t i = 0; i < n; ++i) {
    Eigen::Vector3d& v = out.vertices[i];
    if (!ReadScalar(cloud, *fx, i, &v.x()) || !ReadScalar(cloud, *fy, i, &v.y()) || !ReadScalar(cloud, *fz, i, &v.z())) {
      ThrowInputError(where, "unsupported type of the vertex coordinates");
    }
  }
  // Segment ids: an integer `segment` property, else the palette colours.
  if (const pcl::PCLPointField* fs = FindField(cloud, "segment")) {
    out.vertex_segment.resize(n);
    for (size_t i = 0; i < n; ++i) {
      double s = 0;
      if (!ReadScalar(cloud, *fs, i, &s) || s != std::floor(s) || s < 0) {
        ThrowInputError(where, "vertex " + std::to_string(i) + ": the segment property must be a non-negative integer");
      }
      out.vertex_segment[i] = static_cast<int>(s);
    }
  } else {
    const pcl::PCLPointField* fc = FindField(cloud, "rgb");
    if (!fc) fc = FindField(cloud, "rgba");
    if (fc) {
      std::map<std::array<unsigned char, 3>, int> palette;
      for (int s = 0; s < kPaletteSize; ++s) palette[SegmentColour(s)] = s;
      out.vertex_segment.resize(n);
      for (size_t i = 0; i < n; ++i) {
        pcl::RGB colour;
        std::memcpy(&colour, cloud.data.data() + i * cloud.point_step + fc->offset, sizeof colour);
        const auto it = palette.find({colour.r, colour.g, colour.b});
        if (it == palette.end()) {
          out.vertex_segment.clear();  // colours not written by us: no segment ids
          break;
        }
        out.vertex_segment[i] = it->second;
      }
    }
  }
  out.triangles.resize(mesh.polygons.size());
  for (size_t t = 0; t < mesh.polygons.size(); ++t) {
    const auto& poly = mesh.polygons[t].vertices;
    if (poly.size() != 3) {
      ThrowInputError(where, "face " + std::to_string(t) + " has " + std::to_string(poly.size()) + " vertices",
                      "Triangulate the mesh (MeshLab: Filters > Polygonal and Quad Mesh > Turn into a Pure-Triangular mesh)");
    }
    for (int c = 0; c < 3; ++c) {
      if (poly[c] < 0 || static_cast<size_t>(poly[c]) >= n) ThrowInputError(where, "face " + std::to_string(t) + " uses vertex " + std::to_string(poly[c]) + " of " + std::to_string(n));
      out.triangles[t][c] = static_cast<int>(poly[c]);
    }
    if (!out.vertex_segment.empty()) out.triangles[t].segment = out.vertex_segment[out.triangles[t][0]];
  }
  return out;
}

}  // namespace legtrack
