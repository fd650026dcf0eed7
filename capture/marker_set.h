// Marker sets: which recorded marker sits on which segment of the leg model, how much the inverse
// kinematics trusts it, what else it may be called, and which markers name the anatomical landmarks
// that subject scaling needs (capture/scaling.h).
//
// YAML format (units: metres; segment frames as in model/leg_model.h):
//   format: legtrack_marker_set
//   version: 1
//   name: gait2354
//   description: "OpenSim gait2354 / Hamner markers"     # free text, optional
//   landmarks:                      # anatomical roles -> marker names (each must be listed below)
//     r_asis: R.ASIS                # required: r_asis, l_asis and either r_psis + l_psis or sacrum
//     sacrum: V.Sacral
//     r_knee_lateral: R.Knee.Lat    # optional per side (r_ / l_): knee_lateral, knee_medial,
//     r_knee_medial: R.Knee.Med     #   ankle_lateral, ankle_medial, heel, toe, and the virtual
//     ...                           #   joint centres hip_centre, knee_centre, ankle_centre
//   markers:
//     - name: R.ASIS                # the name used in outputs
//       aliases: [RASI, r.ASIS]     # other spellings accepted in recordings (optional)
//       segment: pelvis             # one of MarkerSetSegmentNames()
//       weight: 10                  # IK weight (>= 0; default 1); residuals are sqrt(weight) x metres
//       offset: from_static         # default; or [x, y, z] in the segment frame (m, reference shape)
//       static_only: false          # true: only in static trials (medial knee/ankle): scaling only
//       virtual: false              # true: a point computed by the lab (joint centre), not a marker:
//                                   #   used as a landmark if named there, never in IK
//       optional: false             # true: a recording may lack it and still match the set
//       tracking: false             # true: a tracking-cluster marker (thigh / shank plates on soft
//                                   #   tissue), not an anatomical landmark; fitted like any other
//                                   #   unless ConvertOptions::exclude_tracking_markers (AddBiomechanics'
//                                   #   IK on our own scaling) leaves it out of the fit, as
//                                   #   AddBiomechanics leaves its model file's <fixed>false</fixed> ones
//
// Matching a recording (MatchMarkerSet): every marker that is not optional, static_only or virtual
// must be present under its name or an alias (static trials: the landmarks too). A recording that
// matches none of the candidate sets is an InputError listing, per set, the markers it lacks.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "capture/marker_recording.h"

namespace legtrack {

struct MarkerSetEntry {
  std::string name;
  std::vector<std::string> aliases;
  std::string segment;
  // IK weight (>= 0). The residual of a marker is sqrt(weight) times its distance in metres.
  double weight = 1.0;
  // Offset in the segment frame (m, reference shape); nullopt = placed from the static trial.
  std::optional<Eigen::Vector3d> offset;
  bool static_only = false;
  bool is_virtual = false;
  bool optional = false;
  // A tracking-cluster marker, not an anatomical one (see the file comment). Default false.
  bool tracking = false;

  // True when the marker takes part in IK on dynamic trials.
  bool UsedInIk() const { return !static_only && !is_virtual && weight > 0.0; }
};

struct MarkerSet {
  std::string name;
  std::string description;
  std::filesystem::path source;  // file it was read from ("builtin:<name>" for shipped sets)
  std::vector<MarkerSetEntry> markers;
  // Landmark role -> marker name (a name of `markers`). Roles: MarkerSetLandmarkRoles().
  std::map<std::string, std::string> landmarks;

  // Index of the entry whose name (not alias) is `name`, or -1.
  int EntryIndex(const std::string& name) const;
  // The marker name of a landmark role, or "" when the set does not name it.
  std::string Landmark(const std::string& role) const;
};

// The segment names a marker set may use (our model's: pelvis, thigh_r, shank_r, talus_r, foot_r and
// the _l mirrors).
const std::vector<std::string>& MarkerSetSegmentNames();
// Every landmark role (r_asis, l_asis, r_psis, l_psis, sacrum and per side r_/l_ knee_lateral,
// knee_medial, ankle_lateral, ankle_medial, heel, toe, hip_centre, knee_centre, ankle_centre).
const std::vector<std::string>& MarkerSetLandmarkRoles();

// Parses marker-set YAML; `where` names the file in messages. InputError (file:line:col, key) for a
// missing or unknown key, a wrong type, an unknown segment or landmark role, a landmark naming no
// marker, a negative weight, an offset that is neither [x, y, z] nor from_static, a duplicate name or
// alias, a set without the pelvis landmarks.
MarkerSet ParseMarkerSet(const std::string& text, const std::string& where);
MarkerSet ReadMarkerSet(const std::filesystem::path& path);
// The YAML text of a set (reads back equal through ParseMarkerSet).
std::string MarkerSetToYaml(const MarkerSet& set);

// The sets shipped in capture/marker_sets/*.yaml (compiled into the library), by name.
std::vector<std::string> BuiltinMarkerSetNames();
// InputError listing the shipped names for an unknown one.
MarkerSet BuiltinMarkerSet(const std::string& name);
std::vector<MarkerSet> BuiltinMarkerSets();
// A shipped set's name, or a YAML file (an existing path or anything ending in .yaml/.yml).
MarkerSet LoadMarkerSet(const std::string& name_or_file);

enum class TrialKind { kDynamic, kStatic };

// How a set's markers map to a recording's columns.
struct MarkerSetMatch {
  // Per set entry: marker index in the recording, or -1 when absent.
  std::vector<int> recording_index;
  // Names of required entries (and, for static trials, landmarks) the recording lacks.
  std::vector<std::string> missing;
  int num_matched = 0;
  bool complete() const { return missing.empty(); }
};

// Matches by name, then by each alias (exact, then case-insensitive).
MarkerSetMatch MatchMarkerSet(const MarkerSet& set, const MarkerRecording& recording, TrialKind kind);

// The candidate that matches completely with the most markers. InputError naming the recording and,
// per candidate set, its missing markers when none matches.
const MarkerSet& SelectMarkerSet(const std::vector<MarkerSet>& candidates, const MarkerRecording& recording,
                                 TrialKind kind);

}  // namespace legtrack
