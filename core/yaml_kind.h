// Which kind of legtrack file a YAML document is, by its top-level keys, so that a reader given the
// wrong kind of legtrack file says so ("this is a calibration target file, not a leg model file")
// instead of asking for the keys of the kind it expected. Header-only.
#pragma once

#include <yaml-cpp/yaml.h>

#include <string>

#include "core/error.h"
#include "core/yaml_io.h"

namespace legtrack {

// `kind` such as "a rig file", "a calibration target file", "a leg model file", "a pose prior file",
// "a scenario file", "a session file (session.yaml)"; `reason`: the keys that tell, e.g. "it has
// 'family:' and 'tags:'". Both empty when the document looks like none of them.
struct LegtrackYamlKind {
  std::string kind;
  std::string reason;
};

inline LegtrackYamlKind GuessLegtrackYamlKind(const YAML::Node& root) {
  if (!root.IsMap()) return {};
  const auto has = [&](const char* key) { return static_cast<bool>(root[key]); };
  const auto scalar = [&](const char* key) {
    return has(key) && root[key].IsScalar() ? root[key].Scalar() : std::string();
  };
  if (scalar("format") == "legtrack_leg_model") return {"a leg model file", "format: legtrack_leg_model"};
  if (scalar("format") == "legtrack_marker_set") return {"a marker set file", "format: legtrack_marker_set"};
  if (scalar("format").rfind("legtrack-detections", 0) == 0) {
    return {"a detections file", "format: " + scalar("format")};
  }
  if (has("family") && has("tags")) return {"a calibration target file", "it has 'family:' and 'tags:'"};
  if (has("kind") && has("board")) return {"a calibration target file", "it has 'kind:' and 'board:'"};
  if (has("joint_names") && has("sigma") && has("samples")) {
    return {"a pose prior file", "it has 'samples:', 'joint_names:' and 'sigma:'"};
  }
  if (has("frame_pattern")) return {"a session file (session.yaml)", "it has 'frame_pattern:'"};
  if (has("images_written") && has("scenario")) {
    return {"a simulation summary (simulation.yaml)", "it has 'scenario:' and 'images_written:'"};
  }
  if (has("meshes_written")) return {"a posed-mesh summary (pose_meshes.yaml)", "it has 'meshes_written:'"};
  if (has("views") && has("target")) {
    return {"a list of calibration views (cube_poses.yaml)", "it has 'target:' and 'views:'"};
  }
  if (has("num_leg_triangles")) return {"a segment table (truth/segments.yaml)", "it has 'num_leg_triangles:'"};
  if (has("cameras")) return {"a rig file", "it has 'cameras:'"};
  for (const char* key : {"disturbances", "subject", "scene", "timing", "outputs", "preset"}) {
    if (has(key)) return {"a scenario file", std::string("it has '") + key + ":'"};
  }
  return {};
}

// For readers, before reading any key: throws InputError naming the file when it is recognisably
// another kind of legtrack file than `expected` (a kind GuessLegtrackYamlKind names): "this is a
// calibration target file (it has 'family:' and 'tags:'), not a leg model file. <hint>".
inline void RejectOtherLegtrackKind(const YamlFile& file, const std::string& expected, const std::string& hint) {
  const LegtrackYamlKind kind = GuessLegtrackYamlKind(file.root());
  if (kind.kind.empty() || kind.kind == expected) return;
  ThrowInputError(file.name(), "this is " + kind.kind + " (" + kind.reason + "), not " + expected, hint);
}

}  // namespace legtrack
