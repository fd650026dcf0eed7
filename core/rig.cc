#include "core/rig.h"

#include <cmath>
#include <set>

#include "core/enum_names.h"
namespace legtrack {

namespace {

constexpr EnumName<WorldFrameKind> kWorldFrameKindNames[] = {
    {WorldFrameKind::kFloor, "floor", "z up, floor at z = 0"},
    {WorldFrameKind::kTarget, "target", "the calibration target's frame"},
    {WorldFrameKind::kCamera, "camera", "the first camera's frame"},
};

}  // namespace

const char* WorldFrameKindToString(WorldFrameKind kind) { return EnumToName(kWorldFrameKindNames, kind); }

WorldFrameKind StringToWorldFrameKind(const std::string& name, const std::string& where) {
  return EnumFromName(kWorldFrameKindNames, name, where, "world frame");
}

const Camera* Rig::Find(const std::string& name) const {
  const int index = IndexOf(name);
  return index < 0 ? nullptr : &cameras[index];
}

int Rig::IndexOf(const std::string& name) const {
  for (size_t i = 0; i < cameras.size(); ++i) {
    if (cameras[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

std::vector<std::string> Rig::CameraNames() const {
  std::vector<std::string> names;
  names.reserve(cameras.size());
  for (const Camera& camera : cameras) names.push_back(camera.name);
  return names;
}

std::string Rig::Validate() const {
  if (cameras.empty()) return "the rig has no cameras";
  std::set<std::string> names;
  for (const Camera& camera : cameras) {
    const std::string problem = camera.Validate();
    if (!problem.empty()) return "camera '" + camera.name + "': " + problem;
    if (!names.insert(camera.name).second) return "duplicate camera name '" + camera.name + "'";
  }
  std::set<std::string> summarised;
  for (const CameraFitSummary& entry : summary) {
    if (!names.count(entry.camera)) return "summary names camera '" + entry.camera + "', which is not in the rig";
    if (!summarised.insert(entry.camera).second) return "two summary entries for camera '" + entry.camera + "'";
    if (!(entry.rms_px >= 0.0) || !std::isfinite(entry.rms_px)) {
      return "summary of camera '" + entry.camera + "': rms_px must be finite and >= 0";
    }
    if (entry.observations < 0) return "summary of camera '" + entry.camera + "': observations must be >= 0";
  }
  return "";
}

}  // namespace legtrack
