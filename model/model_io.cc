#include "model/model_io.h"

#include <yaml-cpp/yaml.h>

#include "core/atomic_file.h"
#include "core/cli.h"
#include "core/error.h"
#include "core/joint_plausibility.h"
#include "core/output_transaction.h"
#include "core/yaml_io.h"
#include "core/yaml_kind.h"

namespace legtrack {
namespace {

constexpr const char* kFormat = "legtrack_leg_model";
constexpr int kVersion = 1;

Eigen::Vector3d GetVector3(const YamlMap& map, const std::string& key) {
  const std::vector<double> v = map.GetVector(key, 3);
  return Eigen::Vector3d(v[0], v[1], v[2]);
}

double GetPositive(const YamlMap& map, const std::string& key) {
  const double value = map.Get<double>(key);
  if (!(value > 0.0)) {
    map.Fail(key, "must be a positive length, got " + YamlNumber(value), "Lengths and girths are in metres");
  }
  return value;
}

SegmentScaling ParseScaling(const YamlMap& map) {
  SegmentScaling s;
  s.length_axis = GetVector3(map, "length_axis");
  s.length = GetPositive(map, "length");
  s.girth = GetPositive(map, "girth");
  map.Finish();
  return s;
}

AnthropometricMeasures ParseAnthropometry(const YamlMap& map) {
  AnthropometricMeasures a;
  a.height = GetPositive(map, "height");
  a.mass = map.Get<double>("mass");
  if (!(a.mass > 0.0)) map.Fail("mass", "must be positive (kg)");
  std::pair<const char*, double*> optional[] = {
      {"thigh_length", &a.thigh_length}, {"shank_length", &a.shank_length}, {"ankle_height", &a.ankle_height},
      {"foot_length", &a.foot_length},   {"foot_breadth", &a.foot_breadth}, {"hip_width", &a.hip_width},
      {"pelvis_girth", &a.pelvis_girth}, {"thigh_girth", &a.thigh_girth},   {"shank_girth", &a.shank_girth},
  };
  for (auto& [key, value] : optional) {
    if (map.Has(key)) *value = GetPositive(map, key);
  }
  map.Finish();
  return a;
}

void EmitVector3(YAML::Emitter& out, const char* key, const Eigen::Vector3d& v) {
  out << YAML::Key << key << YAML::Value;
  EmitNumberList(out, {v.x(), v.y(), v.z()});
}

}  // namespace

LegModelDefinition ParseLegModelDefinition(const std::string& text, const std::string& name,
                                           std::string* mesh_file) {
  const YamlFile file = YamlFile::Parse(text, name);
  RejectOtherLegtrackKind(file, "a leg model file",
                          "Give a leg model YAML (legtrack-model generic or measured writes one)");
  const YamlMap root = file.RootMap();
  if (root.Get<std::string>("format") != kFormat) {
    root.Fail("format", std::string("expected '") + kFormat + "'", "Is this a leg model file?");
  }
  if (root.Get<int>("version") != kVersion) {
    root.Fail("version", "unsupported version", "This program reads version " + std::to_string(kVersion));
  }
  LegModelDefinition def;
  def.name = root.Get<std::string>("name");
  const std::string mesh = root.Get<std::string>("mesh");
  if (mesh.empty()) root.Fail("mesh", "empty mesh file name");
  if (mesh_file) *mesh_file = mesh;
  def.standing_height = root.Get<double>("standing_height");
  if (!(def.standing_height >= 0.0)) root.Fail("standing_height", "must be zero or positive (m)");
  if (root.Has("anthropometry")) def.anthropometry = ParseAnthropometry(root.Map("anthropometry"));
  root.GetOr<std::string>("program", "");

  const std::vector<YamlMap> segments = root.MapList("segments");
  if (segments.empty()) root.Fail("segments", "the model needs at least the root segment");
  std::array<bool, kNumJoints> seen{};
  for (size_t k = 0; k < segments.size(); ++k) {
    const YamlMap& s = segments[k];
    SegmentDefinition seg;
    seg.name = s.Get<std::string>("name");
    if (seg.name.empty()) s.Fail("name", "empty segment name");
    for (const auto& other : def.segments) {
      if (other.name == seg.name) s.Fail("name", "segment '" + seg.name + "' defined twice");
    }
    if (k == 0) {
      if (s.Has("parent")) s.Fail("parent", "the first segment is the root and has no parent", "List the pelvis first");
    } else {
      seg.parent = s.Get<std::string>("parent");
      bool found = false;
      for (const auto& other : def.segments) found = found || other.name == seg.parent;
      if (!found) s.Fail("parent", "parent '" + seg.parent + "' is not a segment listed above", "List every parent before its children");
      seg.origin_in_parent = GetVector3(s, "origin_in_parent");
      seg.rotation_in_parent = GetVector3(s, "rotation_in_parent");
      for (const YamlMap& j : s.MapList("joints")) {
        JointDefinition joint;
        joint.name = j.Get<std::string>("name");
        const int index = JointIndexFromName(joint.name);
        if (index < 0) j.Fail("name", "unknown joint '" + joint.name + "'", "Joint names are those of core/joints.h (hip_flexion_r, ...)");
        if (seen[index]) j.Fail("name", "joint '" + joint.name + "' appears twice");
        seen[index] = true;
        joint.axis = GetVector3(j, "axis");
        if (std::abs(joint.axis.norm() - 1.0) >= 1e-3) j.Fail("axis", "the axis must be a unit vector");
        const std::vector<double> limits = j.GetVector("limits", 2);
        if (!(limits[0] <= limits[1])) j.Fail("limits", "expected [lower, upper] with lower <= upper (radians)");
        for (const double limit : limits) {
          if (!(std::abs(limit) <= kMaxPlausibleJointAngle)) {
            j.Fail("limits", "limit " + YamlNumber(limit) + " of '" + joint.name + "' is " + FormatDegrees(limit) +
                                 " read as radians, and no leg joint turns beyond 180 degrees",
                   std::abs(limit) <= 360.0 ? "The limits are probably in degrees: convert them to radians (x pi/180)"
                                            : "Joint limits are radians, within [-3.1416, 3.1416]");
          }
        }
        joint.limit = {limits[0], limits[1]};
        j.Finish();
        seg.joints.push_back(joint);
      }
      if (seg.joints.size() > LegModel::kMaxJointsPerSegment) s.Fail("joints", "at most 3 joints per segment");
    }
    if (s.Has("scaling")) seg.scaling = ParseScaling(s.Map("scaling"));
    s.Finish();
    def.segments.push_back(std::move(seg));
  }
  for (int j = 0; j < kNumJoints; ++j) {
    if (!seen[j]) root.Fail("segments", "joint '" + std::string(kJointNames[j]) + "' is missing", "Every model has all 12 joints");
  }
  if (root.Has("markers")) {
    for (const YamlMap& m : root.MapList("markers")) {
      MarkerDefinition marker;
      marker.name = m.Get<std::string>("name");
      marker.segment = m.Get<std::string>("segment");
      bool found = false;
      for (const auto& s : def.segments) found = found || s.name == marker.segment;
      if (!found) m.Fail("segment", "unknown segment '" + marker.segment + "'");
      marker.offset = GetVector3(m, "offset");
      m.Finish();
      def.markers.push_back(marker);
    }
  }
  root.Finish();
  return def;
}

LegModelDefinition ReadLegModelDefinition(const std::filesystem::path& yaml_path,
                                          std::filesystem::path* mesh_file) {
  std::string mesh;
  LegModelDefinition def = ParseLegModelDefinition(ReadFileToString(yaml_path), yaml_path.string(), &mesh);
  if (mesh_file) *mesh_file = yaml_path.parent_path() / mesh;
  return def;
}

LegModel ReadLegModel(const std::filesystem::path& yaml_path) {
  std::filesystem::path mesh_file;
  LegModelDefinition def = ReadLegModelDefinition(yaml_path, &mesh_file);
  PlyMesh ply = ReadPlyMesh(mesh_file);
  if (ply.vertex_segment.size() != ply.vertices.size()) {
    ThrowInputError(mesh_file.string(), "the vertices carry no segment ids (palette colours or a 'segment' property)",
                    "Write the mesh with legtrack-model, or add an integer vertex property 'segment'");
  }
  def.mesh.vertices = std::move(ply.vertices);
  def.mesh.vertex_segment = std::move(ply.vertex_segment);
  def.mesh.triangles = std::move(ply.triangles);
  return LegModel::FromDefinition(std::move(def), yaml_path.string() + " with mesh " + mesh_file.string());
}

std::string LegModelDefinitionToYaml(const LegModelDefinition& def, const std::string& mesh_file) {
  YAML::Emitter out;
  out << YAML::Comment(
      "legtrack leg model. Metres, radians. Pelvis frame: origin midway between the hip joint centres, x forward, "
      "y left, z up. Each segment frame has its origin at its joint centre; joints rotate in chain order about "
      "their axes (body-fixed). See model/leg_model.h and model/model_io.h.");
  out << YAML::BeginMap;
  out << YAML::Key << "format" << YAML::Value << kFormat;
  out << YAML::Key << "version" << YAML::Value << kVersion;
  out << YAML::Key << "name" << YAML::Value << def.name;
  out << YAML::Key << "mesh" << YAML::Value << mesh_file;
  out << YAML::Key << "standing_height" << YAML::Value << YamlNumber(def.standing_height);
  if (def.anthropometry) {
    const AnthropometricMeasures& a = *def.anthropometry;
    out << YAML::Key << "anthropometry" << YAML::Value << YAML::Flow << YAML::BeginMap;
    const std::pair<const char*, double> fields[] = {
        {"height", a.height},           {"mass", a.mass},
        {"thigh_length", a.thigh_length}, {"shank_length", a.shank_length},
        {"ankle_height", a.ankle_height}, {"foot_length", a.foot_length},
        {"foot_breadth", a.foot_breadth}, {"hip_width", a.hip_width},
        {"pelvis_girth", a.pelvis_girth}, {"thigh_girth", a.thigh_girth},
        {"shank_girth", a.shank_girth},
    };
    for (const auto& [key, value] : fields) {
      // Zero means "derived" and is not a valid positive length in the file: leave it out.
      if (value > 0.0) out << YAML::Key << key << YAML::Value << YamlNumber(value);
    }
    out << YAML::EndMap;
  }
  out << YAML::Key << "program" << YAML::Value << VersionString();
  out << YAML::Key << "segments" << YAML::Value << YAML::BeginSeq;
  for (size_t k = 0; k < def.segments.size(); ++k) {
    const SegmentDefinition& s = def.segments[k];
    out << YAML::BeginMap;
    out << YAML::Key << "name" << YAML::Value << s.name;
    if (k > 0) {
      out << YAML::Key << "parent" << YAML::Value << s.parent;
      EmitVector3(out, "origin_in_parent", s.origin_in_parent);
      EmitVector3(out, "rotation_in_parent", s.rotation_in_parent);
    }
    if (s.scaling) {
      out << YAML::Key << "scaling" << YAML::Value << YAML::Flow << YAML::BeginMap;
      EmitVector3(out, "length_axis", s.scaling->length_axis);
      out << YAML::Key << "length" << YAML::Value << YamlNumber(s.scaling->length);
      out << YAML::Key << "girth" << YAML::Value << YamlNumber(s.scaling->girth);
      out << YAML::EndMap;
    }
    if (k > 0) {
      out << YAML::Key << "joints" << YAML::Value << YAML::BeginSeq;
      for (const JointDefinition& j : s.joints) {
        out << YAML::Flow << YAML::BeginMap;
        out << YAML::Key << "name" << YAML::Value << j.name;
        EmitVector3(out, "axis", j.axis);
        out << YAML::Key << "limits" << YAML::Value;
        EmitNumberList(out, {j.limit.lower, j.limit.upper});
        out << YAML::EndMap;
      }
      out << YAML::EndSeq;
    }
    out << YAML::EndMap;
  }
  out << YAML::EndSeq;
  out << YAML::Key << "markers" << YAML::Value << YAML::BeginSeq;
  for (const MarkerDefinition& m : def.markers) {
    out << YAML::Flow << YAML::BeginMap;
    out << YAML::Key << "name" << YAML::Value << m.name;
    out << YAML::Key << "segment" << YAML::Value << m.segment;
    EmitVector3(out, "offset", m.offset);
    out << YAML::EndMap;
  }
  out << YAML::EndSeq;
  out << YAML::EndMap;
  LEGTRACK_CHECK(out.good()) << "YAML emitter: " << out.GetLastError();
  return std::string(out.c_str()) + "\n";
}

std::filesystem::path WriteLegModel(const std::filesystem::path& yaml_path, const LegModel& model,
                                    PlyEncoding encoding) {
  std::filesystem::path mesh_path = yaml_path;
  mesh_path.replace_extension(".ply");
  if (mesh_path == yaml_path) {
    ThrowInputError(yaml_path.string(), "the model file ends in .ply, the name of its mesh beside it",
                    "Name the model file .yaml (the mesh is written beside it as .ply)");
  }
  // Both paths checked before either is written; both files renamed into place together (or none).
  CheckOutputFile(yaml_path, "the model file");
  CheckOutputFile(mesh_path, "the model's mesh");
  OutputTransaction transaction;
  const LegModelDefinition& def = model.definition();
  WritePlyMesh(mesh_path, def.mesh.vertices, def.mesh.triangles, def.mesh.vertex_segment, encoding);
  WriteFileAtomically(yaml_path, LegModelDefinitionToYaml(def, mesh_path.filename().string()));
  transaction.Commit();
  return mesh_path;
}

}  // namespace legtrack
