// The project's only PCL translation unit for meshes: keep it small (PCL headers are heavy).
#include "model/mesh_ply.h"

#include <pcl/PolygonMesh.h>
#include <pcl/common/io.h>
#include <pcl/console/print.h>
#include <pcl/conversions.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_types.h>

#include <cmath>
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

void WritePlyMesh(const std::filesystem::path& path, std::span<const Eigen::Vector3d> vertices,
                  std::span<const std::array<int, 3>> triangles, std::span<const int> vertex_segment,
                  PlyEncoding encoding) {
  QuietPcl();
  LEGTRACK_CHECK(vertex_segment.empty() || vertex_segment.size() == vertices.size());
  LEGTRACK_CHECK(!vertices.empty()) << "cannot write an empty mesh to " << path;
  pcl::PolygonMesh mesh;
  if (vertex_segment.empty()) {
    pcl::PointCloud<pcl::PointXYZ> cloud;
    cloud.resize(vertices.size());
    for (size_t i = 0; i < vertices.size(); ++i) {
      cloud[i].getVector3fMap() = vertices[i].cast<float>();
    }
    pcl::toPCLPointCloud2(cloud, mesh.cloud);
  } else {
    pcl::PointCloud<pcl::PointXYZRGB> cloud;
    cloud.resize(vertices.size());
    for (size_t i = 0; i < vertices.size(); ++i) {
      cloud[i].getVector3fMap() = vertices[i].cast<float>();
      const auto c = SegmentColour(vertex_segment[i]);
      cloud[i].r = c[0];
      cloud[i].g = c[1];
      cloud[i].b = c[2];
    }
    pcl::toPCLPointCloud2(cloud, mesh.cloud);
  }
  mesh.polygons.resize(triangles.size());
  for (size_t t = 0; t < triangles.size(); ++t) {
    mesh.polygons[t].vertices = {static_cast<pcl::index_t>(triangles[t][0]), static_cast<pcl::index_t>(triangles[t][1]),
                                 static_cast<pcl::index_t>(triangles[t][2])};
  }
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path());
  AtomicFileWriter writer(path, /*binary=*/true);
  const std::string temporary = writer.temporary_path().string();
  const int status = encoding == PlyEncoding::kBinary ? pcl::io::savePLYFileBinary(temporary, mesh)
                                                      : pcl::io::savePLYFile(temporary, mesh, 9);
  if (status != 0) ThrowInputError(path.string(), "cannot write the PLY mesh (PCL status " + std::to_string(status) + ")");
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
  }
  return out;
}

}  // namespace legtrack
