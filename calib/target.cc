#include "calib/target.h"

#include <Eigen/Eigenvalues>

#include <cmath>
#include <map>
#include <sstream>

#include "core/csv.h"
#include "core/error.h"
#include "core/yaml_io.h"
#include "core/yaml_kind.h"
#include "core/text.h"

namespace legtrack {
namespace {

Eigen::Vector3d ToVector3(const std::vector<double>& v) { return Eigen::Vector3d(v[0], v[1], v[2]); }

void EmitVector3(YAML::Emitter& out, const Eigen::Vector3d& v) {
  EmitNumberList(out, {v.x(), v.y(), v.z()});
}

// Checks one tag's geometry; returns an empty string when fine, else the problem.
std::string CheckTagGeometry(const PrintedTag& tag, const TargetValidationOptions& options) {
  const auto& c = tag.corners;
  double edges[4];
  double mean_edge = 0;
  for (int i = 0; i < 4; ++i) {
    edges[i] = (c[(i + 1) % 4] - c[i]).norm();
    mean_edge += edges[i] / 4;
  }
  if (!(mean_edge > 0) || !std::isfinite(mean_edge)) return "corners have zero or non-finite size";

  // Best-fit plane through the centroid: the normal is the eigenvector of the smallest eigenvalue.
  const Eigen::Vector3d centroid = (c[0] + c[1] + c[2] + c[3]) / 4;
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const auto& p : c) scatter += (p - centroid) * (p - centroid).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scatter);
  const Eigen::Vector3d normal = eig.eigenvectors().col(0);
  double worst_plane = 0;
  for (const auto& p : c) worst_plane = std::max(worst_plane, std::abs(normal.dot(p - centroid)));
  if (worst_plane > options.planarity_tolerance * mean_edge) {
    std::ostringstream s;
    s << "corners are not coplanar: a corner lies " << worst_plane << " m off the plane of the other "
      << "corners (tolerance " << options.planarity_tolerance * mean_edge << " m)";
    return s.str();
  }
  double worst_square = 0;
  for (double e : edges) worst_square = std::max(worst_square, std::abs(e - mean_edge));
  const double d0 = (c[2] - c[0]).norm() / std::sqrt(2.0);
  const double d1 = (c[3] - c[1]).norm() / std::sqrt(2.0);
  worst_square = std::max({worst_square, std::abs(d0 - mean_edge), std::abs(d1 - mean_edge)});
  if (worst_square > options.square_tolerance * mean_edge) {
    std::ostringstream s;
    s << "corners do not form a square: edges " << edges[0] << ", " << edges[1] << ", " << edges[2]
      << ", " << edges[3] << " m, diagonals/sqrt(2) " << d0 << ", " << d1 << " m";
    return s.str();
  }
  return {};
}

// The `tags:` list of a tag target: ids within the family, unique, four coplanar square corners each.
std::vector<PrintedTag> ReadTags(const YamlMap& root, TagFamily family) {
  const TagFamilyLayout layout = GetTagFamilyLayout(family);
  const std::string family_name = TagFamilyToString(family);
  std::vector<PrintedTag> tags;
  std::map<int, std::string> seen;  // id -> where it was first defined
  for (const YamlMap& tag_map : root.MapList("tags")) {
    PrintedTag tag;
    tag.id = tag_map.Get<int>("id");
    if (tag.id < 0 || tag.id >= layout.num_codes) {
      tag_map.Fail("id", "id " + std::to_string(tag.id) + " outside the family " + family_name,
                   "Valid ids are 0.." + std::to_string(layout.num_codes - 1));
    }
    if (auto [it, inserted] = seen.emplace(tag.id, tag_map.Where("id")); !inserted) {
      tag_map.Fail("id", "duplicate tag id " + std::to_string(tag.id) + " (first at " + it->second + ")",
                   "Tag ids must be unique, or a view is ambiguous");
    }
    tag.face = tag_map.GetOr<std::string>("face", "");
    if (!tag_map.Has("corners")) tag_map.Fail("", "missing key 'corners'", "Give four [x, y, z] corners");
    const YAML::Node corners = tag_map.node()["corners"];
    if (!corners.IsSequence() || corners.size() != 4) {
      tag_map.Fail("corners", "expected 4 corners [[x, y, z] x 4]",
                   "Corner order: bottom-left, bottom-right, top-right, top-left of the upright tag");
    }
    for (size_t k = 0; k < 4; ++k) {
      const YAML::Node corner = corners[k];
      bool ok = corner.IsSequence() && corner.size() == 3;
      for (size_t j = 0; ok && j < 3; ++j) {
        ok = corner[j].IsScalar() && ParseDouble(corner[j].Scalar(), &tag.corners[k][j]);
      }
      if (!ok) {
        tag_map.Fail("corners", "corner " + std::to_string(k) + " is not three numbers [x, y, z]");
      }
    }
    TargetValidationOptions validation;
    if (const std::string problem = CheckTagGeometry(tag, validation); !problem.empty()) {
      tag_map.Fail("corners", "tag id " + std::to_string(tag.id) + ": " + problem,
                   "Check the tag's four corners");
    }
    tag_map.Finish();
    tags.push_back(std::move(tag));
  }
  return tags;
}

// The optional `faces:` list (the printed sheets).
std::vector<PrintedFace> ReadFaces(const YamlMap& root) {
  std::vector<PrintedFace> faces;
  if (!root.Has("faces")) return faces;
  for (const YamlMap& face_map : root.MapList("faces")) {
    PrintedFace face;
    face.name = face_map.Get<std::string>("name");
    face.image = face_map.Get<std::string>("image");
    face.dpi = face_map.Get<double>("dpi");
    if (!(face.dpi > 0)) face_map.Fail("dpi", "must be positive");
    const auto size_m = face_map.GetVector("size_m", 2);
    face.size_m = Eigen::Vector2d(size_m[0], size_m[1]);
    const auto size_px = face_map.Get<std::vector<int>>("size_px");
    if (size_px.size() != 2) face_map.Fail("size_px", "expected [width, height]");
    face.size_px = Eigen::Vector2i(size_px[0], size_px[1]);
    face.origin = ToVector3(face_map.GetVector("origin", 3));
    face.x_axis = ToVector3(face_map.GetVector("x_axis", 3));
    face.y_axis = ToVector3(face_map.GetVector("y_axis", 3));
    face.corner_square_m = face_map.GetOr<double>("corner_square_m", 0.0);
    if (face.corner_square_m < 0) face_map.Fail("corner_square_m", "must not be negative");
    if (std::abs(face.x_axis.norm() - 1) > 1e-9 || std::abs(face.y_axis.norm() - 1) > 1e-9 ||
        std::abs(face.x_axis.dot(face.y_axis)) > 1e-9) {
      face_map.Fail("x_axis", "x_axis and y_axis must be orthogonal unit vectors");
    }
    face_map.Finish();
    faces.push_back(std::move(face));
  }
  return faces;
}

}  // namespace

namespace internal {
void CheckDpi(double dpi) {
  if (!(dpi > 0) || !std::isfinite(dpi)) ThrowInputError("dpi", "must be positive, got " + std::to_string(dpi));
}
}  // namespace internal

void PrintedFace::FitPrintSize(double width_m, double height_m) {
  const double pixel = PixelSize();
  // Far beyond any printable sheet (CheckPrintCost states the cost); here only no integer overflow.
  if (!(width_m / pixel < 1e9 && height_m / pixel < 1e9)) {
    ThrowInputError("dpi", "a sheet of " + FormatDouble(width_m) + " x " + FormatDouble(height_m) + " m at " +
                               FormatDouble(dpi) + " dpi would be more than 1e9 pixels wide",
                    "Is --dpi a slip (3000 for 300)? Office printers print 300-1200 dpi");
  }
  size_px = Eigen::Vector2i(static_cast<int>(std::ceil(width_m / pixel - 1e-9)),
                            static_cast<int>(std::ceil(height_m / pixel - 1e-9)));
  size_m = size_px.cast<double>() * pixel;
}

TargetPlanes FindTargetPlanes(const Target& target, const TargetValidationOptions& options) {
  TargetPlanes planes;
  if (target.IsPointTarget()) {
    planes.num_planes = target.points.empty() ? 0 : 1;
    if (planes.num_planes == 1) planes.tags_in_plane.push_back(0);
    return planes;
  }
  struct Plane {
    std::vector<Eigen::Vector3d> points;
    Eigen::Vector3d centroid, normal;
    void Fit() {
      centroid = Eigen::Vector3d::Zero();
      for (const auto& p : points) centroid += p;
      centroid /= static_cast<double>(points.size());
      Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
      for (const auto& p : points) scatter += (p - centroid) * (p - centroid).transpose();
      normal = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(scatter).eigenvectors().col(0);
    }
  };
  std::vector<Plane> groups;
  for (const PrintedTag& tag : target.tags) {
    double edge = 0;
    for (int k = 0; k < 4; ++k) edge += (tag.corners[(k + 1) % 4] - tag.corners[k]).norm() / 4;
    const double tolerance = options.coplanar_tolerance * edge;
    int found = -1;
    for (size_t g = 0; g < groups.size() && found < 0; ++g) {
      bool in = true;
      for (const auto& c : tag.corners) in = in && std::abs(groups[g].normal.dot(c - groups[g].centroid)) <= tolerance;
      if (in) found = static_cast<int>(g);
    }
    if (found < 0) {
      found = static_cast<int>(groups.size());
      groups.emplace_back();
      planes.tags_in_plane.push_back(0);
    }
    for (const auto& c : tag.corners) groups[found].points.push_back(c);
    groups[found].Fit();
    planes.plane_of_tag.push_back(found);
    ++planes.tags_in_plane[found];
  }
  planes.num_planes = static_cast<int>(groups.size());
  return planes;
}

int Target::FindTag(int id) const {
  for (size_t i = 0; i < tags.size(); ++i) {
    if (tags[i].id == id) return static_cast<int>(i);
  }
  return -1;
}

void ValidateTarget(const Target& target, const std::string& where,
                    const TargetValidationOptions& options) {
  if (target.IsPointTarget()) {
    ValidatePointBoard(*target.board, where);
    if (!target.tags.empty()) ThrowInputError(where, "a " + target.kind + " target holds no tags");
    Target expected;
    FillBoardPoints(*target.board, target.points.empty() ? "" : target.points[0].face, &expected);
    if (expected.points != target.points) {
      ThrowInputError(where, "the points do not match the board (" + CountOf(target.points.size(), "point") +
                                 ", the board has " + std::to_string(expected.points.size()) + ")",
                      "Generate the target with legtrack-calibrate make-target");
    }
    return;
  }
  const TagFamilyLayout layout = GetTagFamilyLayout(target.family);
  if (target.tags.empty()) ThrowInputError(where, "the target has no tags", "List them under 'tags:'");
  std::map<int, size_t> seen;
  for (size_t i = 0; i < target.tags.size(); ++i) {
    const PrintedTag& tag = target.tags[i];
    const std::string what = where + " (tags[" + std::to_string(i) + "], id " + std::to_string(tag.id) + ")";
    if (tag.id < 0 || tag.id >= layout.num_codes) {
      ThrowInputError(what, "id outside the family " + TagFamilyToString(target.family),
                      "Valid ids are 0.." + std::to_string(layout.num_codes - 1));
    }
    if (auto [it, inserted] = seen.emplace(tag.id, i); !inserted) {
      ThrowInputError(what, "duplicate tag id " + std::to_string(tag.id) + " (also tags[" +
                                std::to_string(it->second) + "])",
                      "Tag ids must be unique, or a view is ambiguous");
    }
    if (const std::string problem = CheckTagGeometry(tag, options); !problem.empty()) {
      ThrowInputError(what, problem, "Check the tag's four corners");
    }
  }
  // Face names against the geometry: one name, one plane.
  const TargetPlanes planes = FindTargetPlanes(target, options);
  std::map<std::string, size_t> first_of_face;  // face name -> its first tag
  std::map<int, size_t> named_of_plane;          // plane -> its first named tag
  for (size_t i = 0; i < target.tags.size(); ++i) {
    const PrintedTag& tag = target.tags[i];
    if (tag.face.empty()) continue;
    const int plane = planes.plane_of_tag[i];
    const auto [face_it, new_face] = first_of_face.emplace(tag.face, i);
    if (!new_face && planes.plane_of_tag[face_it->second] != plane) {
      const PrintedTag& other = target.tags[face_it->second];
      ThrowInputError(where, "face '" + tag.face + "' is not flat: its tags " + std::to_string(other.id) + " and " +
                                 std::to_string(tag.id) + " lie in different planes",
                      "A face is one flat sheet: check these tags' corners, or give tags on different planes "
                      "different face names (or none: tags are grouped by their geometry)");
    }
    const auto [plane_it, new_plane] = named_of_plane.emplace(plane, i);
    const PrintedTag& first = target.tags[plane_it->second];
    if (!new_plane && first.face != tag.face) {
      ThrowInputError(where, "faces '" + first.face + "' and '" + tag.face + "' lie in one plane (tags " +
                                 std::to_string(first.id) + " and " + std::to_string(tag.id) + ")",
                      "Give the tags of one flat sheet one face name, or check these tags' corners");
    }
  }
}

Target ReadTarget(const std::filesystem::path& path) {
  const YamlFile file = YamlFile::Load(path);
  const YamlMap root = file.RootMap();
  RejectOtherLegtrackKind(file, "a calibration target file", "Give the target YAML that legtrack-calibrate make-target wrote");
  Target target;
  target.kind = root.GetOr<std::string>("kind", "custom");
  if (target.kind != "cube" && target.kind != "board" && target.kind != "aprilgrid" &&
      target.kind != "custom" && target.kind != "chessboard" && target.kind != "charuco") {
    root.Fail("kind", "unknown target kind '" + target.kind + "'",
              "Use cube, board, aprilgrid, custom, chessboard or charuco");
  }
  if (target.kind == "chessboard" || target.kind == "charuco") {
    target.board = internal::ParsePointBoard(root.Map("board"), StringToPointBoardKind(target.kind, root.Where("kind")));
    FillBoardPoints(*target.board, "front", &target);
    if (root.Has("points")) internal::CheckListedPoints(root, target);
  } else {
    const std::string family = root.Get<std::string>("family");
    target.family = StringToTagFamily(family, root.Where("family"));
    target.tags = ReadTags(root, target.family);
  }
  target.faces = ReadFaces(root);
  root.Finish();
  ValidateTarget(target, path.string());
  return target;
}

void WriteTarget(const std::filesystem::path& path, const Target& target) {
  ValidateTarget(target, path.string());
  YAML::Emitter out;
  out << YAML::Comment(
      "legtrack calibration target. Units: metres, target frame. Corner order (AprilTag det->p[0..3]): "
      "bottom-left, bottom-right, top-right, top-left of the upright printed tag.");
  out << YAML::BeginMap;
  if (target.IsPointTarget()) {
    out << YAML::Key << "kind" << YAML::Value << target.kind;
    internal::EmitPointBoard(out, *target.board);
    internal::EmitPoints(out, target);
  } else {
    out << YAML::Key << "family" << YAML::Value << TagFamilyToString(target.family);
    out << YAML::Key << "kind" << YAML::Value << target.kind;
    out << YAML::Key << "tags" << YAML::Value << YAML::BeginSeq;
    for (const PrintedTag& tag : target.tags) {
      out << YAML::BeginMap;
      out << YAML::Key << "id" << YAML::Value << tag.id;
      if (!tag.face.empty()) out << YAML::Key << "face" << YAML::Value << YAML::DoubleQuoted << tag.face;
      out << YAML::Key << "corners" << YAML::Value << YAML::Flow << YAML::BeginSeq;
      for (const auto& c : tag.corners) EmitVector3(out, c);
      out << YAML::EndSeq;
      out << YAML::EndMap;
    }
    out << YAML::EndSeq;
  }
  if (!target.faces.empty()) {
    out << YAML::Key << "faces" << YAML::Value << YAML::BeginSeq;
    for (const PrintedFace& face : target.faces) {
      out << YAML::BeginMap;
      out << YAML::Key << "name" << YAML::Value << YAML::DoubleQuoted << face.name;
      out << YAML::Key << "image" << YAML::Value << face.image;
      out << YAML::Key << "dpi" << YAML::Value << YamlNumber(face.dpi);
      out << YAML::Key << "size_m" << YAML::Value;
      EmitNumberList(out, {face.size_m.x(), face.size_m.y()});
      out << YAML::Key << "size_px" << YAML::Value << YAML::Flow << YAML::BeginSeq << face.size_px.x()
          << face.size_px.y() << YAML::EndSeq;
      out << YAML::Key << "origin" << YAML::Value;
      EmitVector3(out, face.origin);
      out << YAML::Key << "x_axis" << YAML::Value;
      EmitVector3(out, face.x_axis);
      out << YAML::Key << "y_axis" << YAML::Value;
      EmitVector3(out, face.y_axis);
      if (face.corner_square_m > 0) {
        out << YAML::Key << "corner_square_m" << YAML::Value << YamlNumber(face.corner_square_m);
      }
      out << YAML::EndMap;
    }
    out << YAML::EndSeq;
  }
  out << YAML::EndMap;
  WriteYamlAtomically(path, out);
}

}  // namespace legtrack
