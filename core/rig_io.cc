#include "core/rig_io.h"

#include <cmath>
#include <map>

#include "core/atomic_file.h"
#include "core/camera_io.h"
#include "core/yaml_io.h"
#include "core/yaml_kind.h"

namespace legtrack {
namespace {

Rig ReadRigFromFile(const YamlFile& file) {
  const YamlMap root = file.RootMap();
  Rig rig;
  RejectOtherLegtrackKind(file, "a rig file", "Give the rig.yaml a calibration wrote (legtrack-calibrate --out)");

  const std::vector<YamlMap> entries = root.MapList("cameras");
  if (entries.empty()) {
    root.Fail("cameras", "the camera list is empty", "List at least one camera");
  }
  std::map<std::string, std::string> first_seen;  // name -> position of its first entry
  for (const YamlMap& entry : entries) {
    Camera camera = ReadCamera(entry);
    const auto [it, inserted] = first_seen.emplace(camera.name, entry.Where("name"));
    if (!inserted) {
      entry.Fail("name", "camera name '" + camera.name + "' is used twice (first at " + it->second + ")",
                 "Camera names must be unique: they name the image folders of a session");
    }
    rig.cameras.push_back(std::move(camera));
  }

  const YamlMap world = root.Map("world");
  rig.world.kind = StringToWorldFrameKind(world.Get<std::string>("frame"), world.Where("frame"));
  rig.world.description = world.GetOr<std::string>("description", "");
  world.Finish();

  if (root.Has("summary") && !root.node()["summary"].IsNull()) {
    const YamlMap summary = root.Map("summary");
    for (const std::string& name : summary.Keys()) {
      const YamlMap item = summary.Map(name);
      if (!first_seen.count(name)) {
        summary.Fail(name, "summary for camera '" + name + "', which is not in the camera list",
                     "Remove the entry or fix the name");
      }
      CameraFitSummary entry;
      entry.camera = name;
      entry.rms_px = item.Get<double>("rms_px");
      if (!(entry.rms_px >= 0.0) || !std::isfinite(entry.rms_px)) {
        item.Fail("rms_px", "rms_px must be a finite number >= 0, got " + YamlNumber(entry.rms_px),
                  "It is the RMS reprojection error in pixels");
      }
      entry.observations = item.Get<int>("observations");
      if (entry.observations < 0) {
        item.Fail("observations", "observations must be >= 0, got " + std::to_string(entry.observations));
      }
      item.Finish();
      rig.summary.push_back(entry);
    }
  }
  root.Finish();

  const std::string problem = rig.Validate();
  if (!problem.empty()) ThrowInputError(file.name(), problem);  // not reached for files read above
  return rig;
}

}  // namespace

Rig ReadRig(const std::filesystem::path& path) { return ReadRigFromFile(YamlFile::Load(path)); }

Rig ParseRig(const std::string& text, const std::string& name) {
  return ReadRigFromFile(YamlFile::Parse(text, name));
}

std::string RigToYaml(const Rig& rig) {
  const std::string problem = rig.Validate();
  LEGTRACK_CHECK(problem.empty()) << "writing an invalid rig: " << problem;
  YAML::Emitter out;
  out << YAML::BeginMap;
  out << YAML::Key << "cameras" << YAML::Value << YAML::BeginSeq;
  for (const Camera& camera : rig.cameras) EmitCamera(out, camera);
  out << YAML::EndSeq;
  out << YAML::Key << "world" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "frame" << YAML::Value << WorldFrameKindToString(rig.world.kind);
  out << YAML::Key << "description" << YAML::Value << YAML::DoubleQuoted << rig.world.description;
  out << YAML::EndMap;
  if (!rig.summary.empty()) {
    // In camera order, whatever the order of the vector: the file reads like the camera list.
    out << YAML::Key << "summary" << YAML::Value << YAML::BeginMap;
    for (const Camera& camera : rig.cameras) {
      for (const CameraFitSummary& entry : rig.summary) {
        if (entry.camera != camera.name) continue;
        out << YAML::Key << entry.camera << YAML::Value << YAML::Flow << YAML::BeginMap;
        out << YAML::Key << "rms_px" << YAML::Value << YamlNumber(entry.rms_px);
        out << YAML::Key << "observations" << YAML::Value << entry.observations;
        out << YAML::EndMap;
      }
    }
    out << YAML::EndMap;
  }
  out << YAML::EndMap;
  LEGTRACK_CHECK(out.good()) << "YAML emitter: " << out.GetLastError();
  return std::string(out.c_str()) + "\n";
}

void WriteRig(const std::filesystem::path& path, const Rig& rig) { WriteFileAtomically(path, RigToYaml(rig)); }

}  // namespace legtrack
