#include "capture/marker_set.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <unordered_map>
#include <set>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/text.h"
#include "core/yaml_io.h"
#include "core/yaml_kind.h"

namespace legtrack {

// Generated at configure time from capture/marker_sets/*.yaml (capture/CMakeLists.txt): pairs of
// (file stem, YAML text).
namespace internal {
const std::vector<std::pair<std::string, std::string>>& BuiltinMarkerSetTexts();
}  // namespace internal

namespace {

constexpr const char* kFormat = "legtrack_marker_set";
constexpr int kVersion = 1;

}  // namespace

const std::vector<std::string>& MarkerSetSegmentNames() {
  static const std::vector<std::string> names = {"pelvis", "thigh_r", "shank_r", "talus_r", "foot_r",
                                                 "thigh_l", "shank_l", "talus_l", "foot_l"};
  return names;
}

const std::vector<std::string>& MarkerSetLandmarkRoles() {
  static const std::vector<std::string> roles = [] {
    std::vector<std::string> r = {"r_asis", "l_asis", "r_psis", "l_psis", "sacrum"};
    for (const char* side : {"r_", "l_"}) {
      for (const char* role : {"knee_lateral", "knee_medial", "ankle_lateral", "ankle_medial", "heel", "toe",
                               "hip_centre", "knee_centre", "ankle_centre"}) {
        r.push_back(std::string(side) + role);
      }
    }
    return r;
  }();
  return roles;
}

int MarkerSet::EntryIndex(const std::string& entry_name) const {
  for (size_t i = 0; i < markers.size(); ++i) {
    if (markers[i].name == entry_name) return static_cast<int>(i);
  }
  return -1;
}

std::string MarkerSet::Landmark(const std::string& role) const {
  const auto it = landmarks.find(role);
  return it == landmarks.end() ? std::string() : it->second;
}

MarkerSet ParseMarkerSet(const std::string& text, const std::string& where) {
  const YamlFile file = YamlFile::Parse(text, where);
  RejectOtherLegtrackKind(file, "a marker set file", "Give a marker set (format: legtrack_marker_set) to --marker-set");
  const YamlMap root = file.RootMap();
  const std::string format = root.Get<std::string>("format");
  if (format != kFormat) root.Fail("format", "expected '" + std::string(kFormat) + "', got '" + format + "'");
  const int version = root.Get<int>("version");
  if (version != kVersion) root.Fail("version", "unsupported version " + std::to_string(version), "This program reads version 1");
  MarkerSet set;
  set.name = root.Get<std::string>("name");
  if (set.name.empty()) root.Fail("name", "the set needs a name");
  set.description = root.GetOr<std::string>("description", "");
  set.source = where;

  const auto& segments = MarkerSetSegmentNames();
  std::set<std::string> names_seen;  // names and aliases, lower case (recordings are matched case-insensitively)
  for (const YamlMap& m : root.MapList("markers")) {
    MarkerSetEntry e;
    e.name = m.Get<std::string>("name");
    if (e.name.empty()) m.Fail("name", "empty marker name");
    e.aliases = m.GetOr<std::vector<std::string>>("aliases", {});
    e.segment = m.Get<std::string>("segment");
    if (std::find(segments.begin(), segments.end(), e.segment) == segments.end()) {
      m.Fail("segment", "unknown segment '" + e.segment + "' for marker '" + e.name + "'",
             "Use one of: " + Join(segments));
    }
    e.weight = m.GetOr<double>("weight", 1.0);
    if (!(e.weight >= 0.0) || !std::isfinite(e.weight)) m.Fail("weight", "weight must be a finite number >= 0");
    if (m.Has("offset")) {
      const YAML::Node node = m.node()["offset"];
      if (node.IsScalar() && node.Scalar() == "from_static") {
        e.offset.reset();
      } else if (node.IsSequence()) {
        const std::vector<double> v = m.GetVector("offset", 3);
        e.offset = Eigen::Vector3d(v[0], v[1], v[2]);
      } else {
        m.Fail("offset", "expected [x, y, z] (metres, segment frame) or from_static");
      }
    }
    e.static_only = m.GetOr<bool>("static_only", false);
    e.is_virtual = m.GetOr<bool>("virtual", false);
    e.optional = m.GetOr<bool>("optional", false);
    e.tracking = m.GetOr<bool>("tracking", false);
    m.Finish();
    std::vector<std::string> all = e.aliases;
    all.insert(all.begin(), e.name);
    for (const std::string& n : all) {
      if (!names_seen.insert(Lower(n)).second) {
        m.Fail("name", "marker name or alias '" + n + "' appears twice in the set (names are matched ignoring case)");
      }
    }
    set.markers.push_back(std::move(e));
  }
  if (set.markers.empty()) root.Fail("markers", "the set lists no markers");

  const YamlMap landmarks = root.Map("landmarks");
  const auto& roles = MarkerSetLandmarkRoles();
  for (const std::string& role : landmarks.Keys()) {
    if (std::find(roles.begin(), roles.end(), role) == roles.end()) {
      landmarks.Fail(role, "unknown landmark role '" + role + "'", "Known roles: " + Join(roles));
    }
    const std::string marker = landmarks.Get<std::string>(role);
    if (set.EntryIndex(marker) < 0) {
      landmarks.Fail(role, "landmark '" + role + "' names '" + marker + "', which is not in the set's markers");
    }
    set.landmarks[role] = marker;
  }
  landmarks.Finish();
  const bool psis = set.landmarks.count("r_psis") && set.landmarks.count("l_psis");
  if (!set.landmarks.count("r_asis") || !set.landmarks.count("l_asis") || !(psis || set.landmarks.count("sacrum"))) {
    landmarks.Fail("", "the pelvis landmarks are incomplete",
                   "Name r_asis, l_asis and either r_psis + l_psis or sacrum (the hip joint centre regression needs them)");
  }
  root.Finish();
  return set;
}

MarkerSet ReadMarkerSet(const std::filesystem::path& path) {
  if (!std::filesystem::is_regular_file(path)) {
    ThrowInputError(path.string(), "marker set file not found", "Give a YAML file or a shipped set: " + Join(BuiltinMarkerSetNames()));
  }
  MarkerSet set = ParseMarkerSet(ReadFileToString(path), path.string());
  set.source = path;
  return set;
}

std::string MarkerSetToYaml(const MarkerSet& set) {
  YAML::Emitter out;
  out << YAML::BeginMap;
  out << YAML::Key << "format" << YAML::Value << kFormat;
  out << YAML::Key << "version" << YAML::Value << kVersion;
  out << YAML::Key << "name" << YAML::Value << set.name;
  if (!set.description.empty()) out << YAML::Key << "description" << YAML::Value << set.description;
  out << YAML::Key << "landmarks" << YAML::Value << YAML::BeginMap;
  for (const auto& [role, marker] : set.landmarks) out << YAML::Key << role << YAML::Value << marker;
  out << YAML::EndMap;
  out << YAML::Key << "markers" << YAML::Value << YAML::BeginSeq;
  for (const MarkerSetEntry& e : set.markers) {
    out << YAML::Flow << YAML::BeginMap;
    out << YAML::Key << "name" << YAML::Value << e.name;
    if (!e.aliases.empty()) out << YAML::Key << "aliases" << YAML::Value << YAML::Flow << e.aliases;
    out << YAML::Key << "segment" << YAML::Value << e.segment;
    out << YAML::Key << "weight" << YAML::Value << YamlNumber(e.weight);
    if (e.offset) {
      out << YAML::Key << "offset" << YAML::Value;
      EmitNumberList(out, {e.offset->x(), e.offset->y(), e.offset->z()});
    }
    if (e.static_only) out << YAML::Key << "static_only" << YAML::Value << true;
    if (e.is_virtual) out << YAML::Key << "virtual" << YAML::Value << true;
    if (e.optional) out << YAML::Key << "optional" << YAML::Value << true;
    if (e.tracking) out << YAML::Key << "tracking" << YAML::Value << true;
    out << YAML::EndMap;
  }
  out << YAML::EndSeq << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

std::vector<std::string> BuiltinMarkerSetNames() {
  std::vector<std::string> names;
  for (const auto& [stem, text] : internal::BuiltinMarkerSetTexts()) names.push_back(stem);
  return names;
}

MarkerSet BuiltinMarkerSet(const std::string& name) {
  for (const auto& [stem, text] : internal::BuiltinMarkerSetTexts()) {
    if (stem == name) {
      MarkerSet set = ParseMarkerSet(text, "builtin:" + stem);
      set.source = "builtin:" + stem;
      return set;
    }
  }
  ThrowInputError("marker set '" + name + "'", "no shipped marker set of that name",
                  "Shipped sets: " + Join(BuiltinMarkerSetNames()) + "; or give a YAML file");
}

std::vector<MarkerSet> BuiltinMarkerSets() {
  std::vector<MarkerSet> sets;
  for (const std::string& name : BuiltinMarkerSetNames()) sets.push_back(BuiltinMarkerSet(name));
  return sets;
}

MarkerSet LoadMarkerSet(const std::string& name_or_file) {
  const std::filesystem::path path(name_or_file);
  const std::string ext = Lower(path.extension().string());
  if (std::filesystem::exists(path) || ext == ".yaml" || ext == ".yml") return ReadMarkerSet(path);
  return BuiltinMarkerSet(name_or_file);
}

MarkerSetMatch MatchMarkerSet(const MarkerSet& set, const MarkerRecording& recording, TrialKind kind) {
  MarkerSetMatch match;
  std::unordered_map<std::string, int> lower_index;
  for (int i = 0; i < recording.NumMarkers(); ++i) lower_index.emplace(Lower(recording.marker_names()[i]), i);
  std::set<std::string> landmark_markers;
  for (const auto& [role, marker] : set.landmarks) landmark_markers.insert(marker);
  for (const MarkerSetEntry& e : set.markers) {
    int index = recording.MarkerIndex(e.name);
    for (size_t a = 0; index < 0 && a < e.aliases.size(); ++a) index = recording.MarkerIndex(e.aliases[a]);
    if (index < 0) {
      std::vector<std::string> all = e.aliases;
      all.insert(all.begin(), e.name);
      for (const std::string& n : all) {
        const auto it = lower_index.find(Lower(n));
        if (it != lower_index.end()) {
          index = it->second;
          break;
        }
      }
    }
    // A name that exists but holds no sample at all is as good as absent.
    if (index >= 0 && recording.NumValidFrames(index) == 0) index = -1;
    match.recording_index.push_back(index);
    if (index >= 0) {
      ++match.num_matched;
      continue;
    }
    // Landmarks are required in static trials except the virtual joint centres and the medial
    // markers, for which scaling has documented fallbacks (capture/scaling.h).
    const bool is_pelvis_landmark = landmark_markers.count(e.name) &&
                                    (e.name == set.Landmark("r_asis") || e.name == set.Landmark("l_asis") ||
                                     e.name == set.Landmark("r_psis") || e.name == set.Landmark("l_psis") ||
                                     e.name == set.Landmark("sacrum"));
    const bool required_dynamic = !e.optional && !e.static_only && !e.is_virtual;
    const bool required = kind == TrialKind::kDynamic ? required_dynamic : (required_dynamic || is_pelvis_landmark);
    if (required) match.missing.push_back(e.name);
  }
  return match;
}

const MarkerSet& SelectMarkerSet(const std::vector<MarkerSet>& candidates, const MarkerRecording& recording,
                                 TrialKind kind) {
  LEGTRACK_CHECK(!candidates.empty());
  int best = -1, best_count = -1;
  std::string report;
  for (size_t i = 0; i < candidates.size(); ++i) {
    const MarkerSetMatch match = MatchMarkerSet(candidates[i], recording, kind);
    if (match.complete()) {
      if (match.num_matched > best_count) {
        best = static_cast<int>(i);
        best_count = match.num_matched;
      }
    } else {
      report += "\n  " + candidates[i].name + " lacks " + std::to_string(match.missing.size()) + ": " +
                Join(match.missing);
    }
  }
  if (best < 0) {
    ThrowInputError(recording.source().string(), "the recording's markers match no marker set:" + report,
                    "Give --marker-set with a YAML file describing this recording's markers");
  }
  return candidates[best];
}

}  // namespace legtrack
