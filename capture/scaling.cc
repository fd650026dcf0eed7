#include "capture/scaling.h"

#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <sstream>

#include "core/csv.h"
#include "core/enum_names.h"
#include "core/error.h"
#include "core/option_fields.h"
#include "core/rigid.h"
#include "core/text.h"
#include "model/kinematics.h"

namespace legtrack {

namespace {

constexpr EnumName<HipCentreMethod> kHipCentreMethodNames[] = {
    {HipCentreMethod::kHarrington2007, "harrington2007"},
    {HipCentreMethod::kVirtualMarkers, "virtual_markers"},
    {HipCentreMethod::kFunctional, "functional"},
};

}  // namespace

std::string HipCentreMethodToString(HipCentreMethod method) { return EnumToName(kHipCentreMethodNames, method); }

HipCentreMethod StringToHipCentreMethod(const std::string& text, const std::string& where) {
  return EnumFromName(kHipCentreMethodNames, text, where, "hip centre method");
}

void ScalingOptions::Validate() const {
  auto fail = [](const std::string& field, double value, const std::string& rule) {
    ThrowInputError("scaling." + field + " = " + FormatDouble(value), rule);
  };
  if (!(knee_width > 0) || knee_width > 0.3) fail("knee_width", knee_width, "must be in (0, 0.3] m");
  if (!(ankle_width > 0) || ankle_width > 0.3) fail("ankle_width", ankle_width, "must be in (0, 0.3] m");
  if (!(marker_radius >= 0) || marker_radius > 0.05) fail("marker_radius", marker_radius, "must be in [0, 0.05] m");
  if (!(joint_limit_margin >= 0) || joint_limit_margin > M_PI) {
    fail("joint_limit_margin", joint_limit_margin, "must be in [0, pi] rad");
  }
  if (!(knee_axis_min_range > 0) || knee_axis_min_range > M_PI) {
    fail("knee_axis_min_range", knee_axis_min_range, "must be in (0, pi] rad");
  }
  if (!(body_mass > 10) || body_mass > 300) fail("body_mass", body_mass, "must be in (10, 300] kg");
  if (!std::isfinite(start_time)) fail("start_time", start_time, "must be finite");
  if (!std::isfinite(end_time)) fail("end_time", end_time, "must be finite");
  mesh.Validate("scaling.mesh");
  functional.Validate();
  static_ik.Validate();
}

std::string ScalingSummary::BriefReport() const {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(1);
  s << static_trial << " (" << marker_set << ", " << CountOf(num_static_frames, "frame") << "): hip " << hip_centre_method
    << (hip_centre_detail.empty() ? "" : " (" + hip_centre_detail + ")") << ", knee " << knee_centre_method << (knee_axis_detail.empty() ? "" : " (" + knee_axis_detail + ")") << ", ankle " << ankle_centre_method << "; hip width " << 1000 * hip_width
    << " mm, thigh r/l " << 1000 * thigh_length_r << "/" << 1000 * thigh_length_l << " mm, shank r/l "
    << 1000 * shank_length_r << "/" << 1000 * shank_length_l << " mm; landmark fit RMS "
    << 1000 * landmark_rms_error << " mm; static IK marker RMS " << 1000 * static_rms_error << " mm, max "
    << 1000 * static_max_error << " mm (" << static_max_error_marker << ")";
  for (const std::string& w : warnings) s << "\n  warning: " << w;
  return s.str();
}

namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Mean static positions of the set's markers and the frames they came from.
struct StaticMeans {
  std::map<std::string, Vector3d> position;  // set entry name -> mean (world, m)
  int num_frames = 0;
};

StaticMeans MeanPositions(const MarkerRecording& trial, const MarkerSet& set, const ScalingOptions& options) {
  const MarkerSetMatch match = MatchMarkerSet(set, trial, TrialKind::kStatic);
  StaticMeans means;
  std::vector<int> frames;
  for (int f = 0; f < trial.NumFrames(); ++f) {
    const double t = trial.Time(f);
    if (t < options.start_time - 1e-9) continue;
    if (options.end_time > options.start_time && t > options.end_time + 1e-9) continue;
    frames.push_back(f);
  }
  if (frames.empty()) {
    ThrowInputError(trial.source().string(), "no static frame in the time window [" + FormatDouble(options.start_time) +
                                                 ", " + FormatDouble(options.end_time) + "] s");
  }
  means.num_frames = static_cast<int>(frames.size());
  for (size_t i = 0; i < set.markers.size(); ++i) {
    const int index = match.recording_index[i];
    if (index < 0) continue;
    Vector3d sum = Vector3d::Zero();
    int n = 0;
    for (int f : frames) {
      if (!trial.IsValid(f, index)) continue;
      sum += trial.Position(f, index);
      ++n;
    }
    if (n > 0) means.position[set.markers[i].name] = sum / n;
  }
  return means;
}

Vector3d Normalized(const Vector3d& v) { return v / v.norm(); }
// The part of v perpendicular to the unit vector axis, normalised.
Vector3d Orthogonal(const Vector3d& v, const Vector3d& axis) { return Normalized(v - v.dot(axis) * axis); }

// A knee or ankle width for one side: the static trial's measured one (ScalingOptions::
// widths_from_static_trial) or the default, and which it was (" (measured)" or " (default)").
struct MeasuredWidth {
  double metres = 0.0;
  std::string origin;
};
MeasuredWidth Width(const MarkerRecording& static_trial, const ScalingOptions& options, const std::string& what,
                    int side, double default_width) {
  const auto& measured = static_trial.subject_measurements();
  const auto it = measured.find(what + (side == 0 ? "_r" : "_l"));
  if (options.widths_from_static_trial && it != measured.end()) return {it->second, " (measured)"};
  return {default_width, " (default)"};
}
// Rotation with the given z axis and y axis close to `y_hint`.
Matrix3d FrameFromZY(const Vector3d& z, const Vector3d& y_hint) {
  Matrix3d R;
  const Vector3d zz = Normalized(z);
  const Vector3d y = Orthogonal(y_hint, zz);
  R.col(0) = y.cross(zz);
  R.col(1) = y;
  R.col(2) = zz;
  return R;
}

// A segment's IK markers in the functional (motion) trial: their recording columns and static means
// (NaN for a marker the static trial lacks; with `need_static` such markers are left out, as the
// cluster then maps a result into the static trial).
struct FunctionalCluster {
  std::vector<int> columns;
  std::vector<Vector3d> in_static;
};

FunctionalCluster ClusterInFunctionalTrial(const MarkerSet& set, const MarkerSetMatch& match, const StaticMeans& means,
                                           const MarkerRecording& trial, const std::string& segment, bool need_static,
                                           const std::string& purpose) {
  FunctionalCluster cluster;
  for (size_t i = 0; i < set.markers.size(); ++i) {
    const MarkerSetEntry& e = set.markers[i];
    if (e.segment != segment || !e.UsedInIk() || match.recording_index[i] < 0) continue;
    const auto it = means.position.find(e.name);
    if (need_static && it == means.position.end()) continue;
    cluster.columns.push_back(match.recording_index[i]);
    cluster.in_static.push_back(it == means.position.end() ? Vector3d::Constant(kNaN) : it->second);
  }
  if (cluster.columns.size() < 3) {
    ThrowInputError(trial.source().string(), "set '" + set.name + "' has " + CountOf(cluster.columns.size(), "marker") + " on " +
                                                 segment + " in this trial; " + purpose + " needs 3");
  }
  return cluster;
}

// The rigid map from the functional trial's frame `frame` into the static trial by a cluster whose
// markers are all in the static trial (and valid in that frame: a reference frame of the cluster).
Rigid3d StaticFromFunctional(const MarkerRecording& trial, const FunctionalCluster& cluster, int frame) {
  std::vector<Vector3d> reference;
  for (int column : cluster.columns) reference.push_back(trial.Position(frame, column));
  Rigid3d out;
  LEGTRACK_CHECK(FitRigidTransform(reference, cluster.in_static, &out.rotation, &out.translation));
  return out;
}

// What ScaleSubject's steps read: the trials, the set, the options, the static means and the motion
// trial's match with the set (when a functional hip centre or knee axis needs it).
struct ScalingInput {
  const MarkerRecording& static_trial;
  const MarkerSet& set;
  const ScalingOptions& options;
  const MarkerRecording* functional_trial;
  std::string trial_name;
  StaticMeans means;
  std::optional<MarkerSetMatch> functional_match;

  // Whether the static trial has the marker of landmark `role`.
  bool Has(const std::string& role) const {
    const std::string marker = set.Landmark(role);
    return !marker.empty() && means.position.count(marker) > 0;
  }
  // The static mean of landmark `role` (InputError naming `purpose` when the set or the trial lacks it).
  Vector3d Landmark(const std::string& role, const std::string& purpose) const {
    const std::string marker = set.Landmark(role);
    if (marker.empty()) {
      ThrowInputError(set.source.string(), "the marker set names no '" + role + "' landmark, needed for " + purpose);
    }
    const auto it = means.position.find(marker);
    if (it == means.position.end()) {
      ThrowInputError(trial_name, "the static trial lacks marker '" + marker + "' (landmark " + role + "), needed for " + purpose,
                      "Use a static trial with every landmark of set '" + set.name + "' visible");
    }
    return it->second;
  }
  // The IK markers of `segment` in the motion trial (ClusterInFunctionalTrial).
  FunctionalCluster Cluster(const std::string& segment, bool need_static, const std::string& purpose) const {
    return ClusterInFunctionalTrial(set, *functional_match, means, *functional_trial, segment, need_static, purpose);
  }
};

// The joint centres and segment frames measured in the static trial (world), side 0 right, 1 left.
struct StaticFrames {
  Vector3d r_asis, l_asis, mid_asis, mid_psis;
  Matrix3d Rp;  // world from the pelvis frame
  Vector3d hjc[2], kjc[2], ajc[2], heel[2], toe[2];
  Matrix3d R_thigh[2], R_shank[2], R_foot[2];
  std::optional<Vector3d> ankle_axis_in_world[2];  // right: lateral -> medial reversed (see MeasureAnkle)
};

// 1. Pelvis frame: x forward from the PSIS (or sacrum) to the ASIS midpoint, y to the left ASIS.
void MeasurePelvis(const ScalingInput& in, StaticFrames* fr) {
  const std::string hip_purpose = "the hip joint centres (pelvis frame)";
  fr->r_asis = in.Landmark("r_asis", hip_purpose);
  fr->l_asis = in.Landmark("l_asis", hip_purpose);
  const MarkerSet& set = in.set;
  if (!set.Landmark("r_psis").empty() && !set.Landmark("l_psis").empty() && (in.Has("r_psis") || set.Landmark("sacrum").empty())) {
    fr->mid_psis = 0.5 * (in.Landmark("r_psis", hip_purpose) + in.Landmark("l_psis", hip_purpose));
  } else {
    fr->mid_psis = in.Landmark("sacrum", hip_purpose);
  }
  fr->mid_asis = 0.5 * (fr->r_asis + fr->l_asis);
  const Vector3d y = Normalized(fr->l_asis - fr->r_asis);
  const Vector3d x = Orthogonal(fr->mid_asis - fr->mid_psis, y);
  fr->Rp.col(0) = x;
  fr->Rp.col(1) = y;
  fr->Rp.col(2) = x.cross(y);
}

// The motion trial's match with the set, for the functional hip centres and knee axes (InputError
// when they need a motion trial and there is none).
void MatchFunctionalTrial(ScalingInput* in) {
  const ScalingOptions& options = in->options;
  if (options.hip_centre == HipCentreMethod::kFunctional || options.knee_axis_from_motion) {
    if (in->functional_trial == nullptr) {
      if (options.hip_centre == HipCentreMethod::kFunctional) {
        ThrowInputError(in->trial_name, "hip centre method 'functional' needs a motion trial", "Pass a functional (motion) trial or use harrington2007");
      }
      ThrowInputError(in->trial_name, "the functional knee axis needs a motion trial", "Pass a motion trial or turn knee_axis_from_motion off");
    }
    in->functional_match = MatchMarkerSet(in->set, *in->functional_trial, TrialKind::kDynamic);
  }
}

// 2. Hip joint centres: Harrington et al. 2007's regression, functional (SCoRE from the motion
// trial), or the set's virtual markers.
void MeasureHipCentres(const ScalingInput& in, StaticFrames* fr, ScalingSummary* summary) {
  Vector3d* hjc = fr->hjc;
  if (in.options.hip_centre == HipCentreMethod::kHarrington2007) {
    const double pw = 1000.0 * (fr->l_asis - fr->r_asis).norm();
    const double pd = 1000.0 * (fr->mid_asis - fr->mid_psis).norm();
    // Harrington et al. 2007 (mm, ISB axes: x anterior, y superior, z lateral) -> ours (x, y left, z up).
    const double x = -0.24 * pd - 9.9, up = -0.30 * pw - 10.9, lateral = 0.33 * pw + 7.3;
    hjc[0] = fr->mid_asis + fr->Rp * (Vector3d(x, -lateral, up) / 1000.0);
    hjc[1] = fr->mid_asis + fr->Rp * (Vector3d(x, lateral, up) / 1000.0);
    summary->hip_centre_method = "harrington2007";
  } else if (in.options.hip_centre == HipCentreMethod::kFunctional) {
    const std::string purpose = "the functional hip centre";
    const MarkerRecording& trial = *in.functional_trial;
    const FunctionalCluster pelvis = in.Cluster("pelvis", true, purpose);
    for (int side = 0; side < 2; ++side) {
      const FunctionalCluster thigh = in.Cluster(side == 0 ? "thigh_r" : "thigh_l", false, purpose);
      const FunctionalJointCentre c = EstimateFunctionalJointCentre(trial, pelvis.columns, thigh.columns, in.options.functional);
      hjc[side] = StaticFromFunctional(trial, pelvis, c.reference_frame_a) * c.centre_in_a_reference;
      summary->hip_centre_detail += std::string(summary->hip_centre_detail.empty() ? "" : "; ") +
                                    (side == 0 ? "right" : "left") + " from " + trial.source().filename().string() + ": " +
                                    c.BriefReport();
    }
    summary->hip_centre_method = "functional";
  } else {
    hjc[0] = in.Landmark("r_hip_centre", "the hip joint centres (virtual_markers method)");
    hjc[1] = in.Landmark("l_hip_centre", "the hip joint centres (virtual_markers method)");
    summary->hip_centre_method = "virtual_markers";
  }
  summary->hip_centre_r = hjc[0];
  summary->hip_centre_l = hjc[1];
}

// 3. The knee centre of `side` (epicondyle midpoint, virtual marker, or lateral marker + knee width)
// and its axis (pointing left, as the model's); returns the method.
std::string MeasureKnee(const ScalingInput& in, int side, StaticFrames* fr, Vector3d* knee_axis) {
  const std::string p = side == 0 ? "r_" : "l_";
  const double toward_left = side == 0 ? 1.0 : -1.0;  // medial is +y for the right leg
  const std::string knee_purpose = "the " + std::string(side == 0 ? "right" : "left") + " knee joint centre";
  Vector3d* kjc = fr->kjc;
  *knee_axis = fr->Rp.col(1);
  if (in.Has(p + "knee_lateral") && in.Has(p + "knee_medial")) {
    const Vector3d lat = in.Landmark(p + "knee_lateral", knee_purpose), med = in.Landmark(p + "knee_medial", knee_purpose);
    kjc[side] = 0.5 * (lat + med);
    *knee_axis = Normalized(toward_left * (med - lat));
    return "epicondyle midpoint";
  }
  if (in.options.use_virtual_joint_centres && in.Has(p + "knee_centre")) {
    kjc[side] = in.Landmark(p + "knee_centre", knee_purpose);
    if (in.Has(p + "knee_lateral")) *knee_axis = Normalized(toward_left * (kjc[side] - in.Landmark(p + "knee_lateral", knee_purpose)));
    return "virtual markers";
  }
  const Vector3d lat = in.Landmark(p + "knee_lateral", knee_purpose);
  const Vector3d medial = toward_left * Orthogonal(fr->Rp.col(1), Normalized(fr->hjc[side] - lat));
  const MeasuredWidth width = Width(in.static_trial, in.options, "knee_width", side, in.options.knee_width);
  kjc[side] = lat + (0.5 * width.metres + in.options.marker_radius) * medial;
  return "lateral marker + knee width" + width.origin;
}

// The functional knee axis of `side` from the motion trial, turned to the side of `knee_axis` (the
// epicondyle one); its angle to that one goes into the summary.
Vector3d FunctionalKneeAxis(const ScalingInput& in, int side, const Vector3d& knee_axis, ScalingSummary* summary) {
  const std::string purpose = "the functional knee axis";
  const std::string sfx = side == 0 ? "_r" : "_l";
  const MarkerRecording& trial = *in.functional_trial;
  const FunctionalCluster thigh = in.Cluster("thigh" + sfx, true, purpose);
  const FunctionalCluster shank = in.Cluster("shank" + sfx, false, purpose);
  const FunctionalHingeAxis a =
      EstimateFunctionalHingeAxis(trial, thigh.columns, shank.columns, in.options.knee_axis_min_range, in.options.functional);
  const Matrix3d R = StaticFromFunctional(trial, thigh, a.reference_frame_a).rotation;
  Vector3d axis = R * a.axis_in_a_reference;
  if (axis.dot(knee_axis) < 0) axis = -axis;
  std::ostringstream detail;
  detail.setf(std::ios::fixed);
  detail.precision(1);
  detail << (summary->knee_axis_detail.empty() ? "" : "; ") << (side == 0 ? "right" : "left") << " functional axis "
         << std::acos(std::clamp(axis.dot(knee_axis), -1.0, 1.0)) * 180.0 / M_PI << " deg from the epicondyle one, " << a.BriefReport();
  summary->knee_axis_detail += detail.str();
  return axis;
}

// 4. The ankle centre of `side` (malleolus midpoint, virtual marker, or lateral marker + ankle
// width), with the axis of the malleoli; returns the method.
std::string MeasureAnkle(const ScalingInput& in, int side, StaticFrames* fr) {
  const std::string p = side == 0 ? "r_" : "l_";
  const double toward_left = side == 0 ? 1.0 : -1.0;  // medial is +y for the right leg
  const std::string ankle_purpose = "the " + std::string(side == 0 ? "right" : "left") + " ankle joint centre";
  Vector3d* ajc = fr->ajc;
  if (in.Has(p + "ankle_lateral") && in.Has(p + "ankle_medial")) {
    const Vector3d lat = in.Landmark(p + "ankle_lateral", ankle_purpose), med = in.Landmark(p + "ankle_medial", ankle_purpose);
    ajc[side] = 0.5 * (lat + med);
    // The model's ankle axis points to the subject's right for both legs (dorsiflexion positive with
    // the mirrored left axes, core/joints.h): lateral -> medial on the left, medial -> lateral on the right.
    fr->ankle_axis_in_world[side] = Normalized(side == 0 ? Vector3d(lat - med) : Vector3d(med - lat));
    return "malleolus midpoint";
  }
  if (in.options.use_virtual_joint_centres && in.Has(p + "ankle_centre")) {
    ajc[side] = in.Landmark(p + "ankle_centre", ankle_purpose);
    return "virtual markers";
  }
  const Vector3d lat = in.Landmark(p + "ankle_lateral", ankle_purpose);
  const Vector3d medial = toward_left * Orthogonal(fr->R_thigh[side].col(1), Normalized(fr->kjc[side] - lat));
  const MeasuredWidth width = Width(in.static_trial, in.options, "ankle_width", side, in.options.ankle_width);
  ajc[side] = lat + (0.5 * width.metres + in.options.marker_radius) * medial;
  return "lateral marker + ankle width" + width.origin;
}

// 3./4. Knee and ankle centres and the leg frames of both sides, their methods into the summary.
void MeasureLegs(const ScalingInput& in, StaticFrames* fr, ScalingSummary* summary) {
  std::string knee_method, ankle_method;
  for (int side = 0; side < 2; ++side) {
    const std::string p = side == 0 ? "r_" : "l_";
    Vector3d knee_axis;
    const std::string km = MeasureKnee(in, side, fr, &knee_axis);
    if (in.options.knee_axis_from_motion) knee_axis = FunctionalKneeAxis(in, side, knee_axis, summary);
    const Vector3d thigh_z = Normalized(fr->hjc[side] - fr->kjc[side]);
    fr->R_thigh[side] = FrameFromZY(thigh_z, knee_axis);
    const std::string am = MeasureAnkle(in, side, fr);
    fr->R_shank[side] = FrameFromZY(fr->kjc[side] - fr->ajc[side], fr->R_thigh[side].col(1));
    fr->heel[side] = in.Landmark(p + "heel", "the foot frame");
    fr->toe[side] = in.Landmark(p + "toe", "the foot frame");
    Vector3d forward = fr->toe[side] - fr->heel[side];
    forward.z() = 0.0;
    Matrix3d& R_foot = fr->R_foot[side];
    R_foot.col(0) = Normalized(forward);
    R_foot.col(2) = Vector3d::UnitZ();
    R_foot.col(1) = Vector3d::UnitZ().cross(R_foot.col(0));
    knee_method = side == 0 ? km : (km == knee_method ? km : knee_method + " / " + km);
    ankle_method = side == 0 ? am : (am == ankle_method ? am : ankle_method + " / " + am);
  }
  summary->knee_centre_method = knee_method;
  summary->ankle_centre_method = ankle_method;
}

// 5. The subject model without markers: the generator's for the measured lengths, each side's thigh
// and shank at its own length, the ankle axes from the malleoli, the joint limits widened by the margin.
LegModelDefinition SubjectDefinition(const ScalingInput& in, const StaticFrames& fr, ScalingSummary* summary) {
  const ScalingOptions& options = in.options;
  const Vector3d* hjc = fr.hjc;
  const Vector3d* kjc = fr.kjc;
  const Vector3d* ajc = fr.ajc;
  summary->hip_width = (hjc[0] - hjc[1]).norm();
  const double lt[2] = {(hjc[0] - kjc[0]).norm(), (hjc[1] - kjc[1]).norm()};
  const double ls[2] = {(kjc[0] - ajc[0]).norm(), (kjc[1] - ajc[1]).norm()};
  summary->thigh_length_r = lt[0];
  summary->thigh_length_l = lt[1];
  summary->shank_length_r = ls[0];
  summary->shank_length_l = ls[1];
  AnthropometricMeasures measures;
  measures.thigh_length = 0.5 * (lt[0] + lt[1]);
  measures.shank_length = 0.5 * (ls[0] + ls[1]);
  measures.hip_width = summary->hip_width;
  measures.ankle_height = std::clamp(0.5 * (ajc[0].z() + ajc[1].z()), 0.03, 0.15);
  const double foot = 0.5 * ((fr.toe[0] - fr.heel[0]).head<2>().norm() + (fr.toe[1] - fr.heel[1]).head<2>().norm());
  // Hip (greater trochanter) height = 0.530 H (Drillis & Contini via Winter 2009): for the girths only.
  measures.height = std::clamp((measures.thigh_length + measures.shank_length + measures.ankle_height) / 0.530, 1.0, 2.3);
  measures.foot_length = std::clamp(foot, 0.5 * 0.152 * measures.height, 1.5 * 0.152 * measures.height);
  measures.mass = options.body_mass;
  measures.Validate(in.trial_name +
                    ": the static trial gives implausible segment measures (check the marker set's landmarks and "
                    "the trial's units)");
  LegModelDefinition def = GenerateLegModelDefinition(measures, options.mesh);
  def.name = "subject:" + summary->static_trial;
  auto segment_def = [&](const std::string& name) -> SegmentDefinition& {
    for (auto& s : def.segments) {
      if (s.name == name) return s;
    }
    LEGTRACK_CHECK(false) << "generated model lacks segment " << name;
    return def.segments.front();
  };
  for (int side = 0; side < 2; ++side) {
    const std::string sfx = side == 0 ? "_r" : "_l";
    segment_def("thigh" + sfx).scaling->length = lt[side];
    segment_def("shank" + sfx).origin_in_parent = Vector3d(0, 0, -lt[side]);
    segment_def("shank" + sfx).scaling->length = ls[side];
    segment_def("talus" + sfx).origin_in_parent = Vector3d(0, 0, -ls[side]);
  }
  def.markers.clear();
  if (options.ankle_axis_from_malleoli) {
    for (int side = 0; side < 2; ++side) {
      if (!fr.ankle_axis_in_world[side]) continue;
      auto& joints = segment_def(side == 0 ? "talus_r" : "talus_l").joints;
      LEGTRACK_CHECK(joints.size() == 1);
      joints[0].axis = fr.R_shank[side].transpose() * *fr.ankle_axis_in_world[side];
    }
  }
  for (auto& s : def.segments) {
    for (auto& j : s.joints) {
      j.limit.lower -= options.joint_limit_margin;
      j.limit.upper += options.joint_limit_margin;
    }
  }
  return def;
}

// A point of a segment's frame (its origin, or kAxisLength along one of its axes): a marker of the
// static fit model.
struct FramePoint {
  std::string segment;
  Vector3d in_segment;
};

// The static fit's frame points (L = 0.1 m from each origin) on the fitted segments, as markers of `fit_def`.
std::vector<FramePoint> AddFramePoints(LegModelDefinition* fit_def) {
  constexpr double kAxisLength = 0.1;
  std::vector<FramePoint> frame_points;
  const std::vector<std::string> fit_segments = {"pelvis", "thigh_r", "shank_r", "foot_r", "thigh_l", "shank_l", "foot_l"};
  for (const std::string& seg : fit_segments) {
    frame_points.push_back({seg, Vector3d::Zero()});
    for (int a = 0; a < 3; ++a) frame_points.push_back({seg, kAxisLength * Vector3d::Unit(a)});
  }
  for (size_t i = 0; i < frame_points.size(); ++i) {
    fit_def->markers.push_back({"frame" + std::to_string(i), frame_points[i].segment, frame_points[i].in_segment});
  }
  return frame_points;
}

// Static pose: fit the model's frames to the measured ones; the landmark fit into the summary.
LegPose FitStaticPose(const ScalingInput& in, const StaticFrames& fr, const LegModelDefinition& def, ScalingSummary* summary) {
  LegModelDefinition fit_def = def;
  const std::vector<FramePoint> frame_points = AddFramePoints(&fit_def);
  const LegModel fit_model = LegModel::FromDefinition(fit_def, "static fit model");
  std::vector<IkMarker> fit_markers;
  // The foot frame's points weigh kFootFrameWeight: they set the foot's two joint angles but must not
  // pull the shank (see step 5 in scaling.h).
  constexpr double kFootFrameWeight = 1e-4;
  for (size_t i = 0; i < frame_points.size(); ++i) {
    const bool foot = frame_points[i].segment.rfind("foot", 0) == 0;
    fit_markers.push_back({fit_def.markers[i].name, static_cast<int>(i), -1, foot ? kFootFrameWeight : 1.0});
  }
  InverseKinematicsOptions fit_options = in.options.static_ik;
  fit_options.max_iterations = std::max(fit_options.max_iterations, 200);
  fit_options.min_markers_per_segment = 1;
  InverseKinematics fit(fit_model, fit_markers, fit_options);
  auto frame_targets = [&](const std::string& seg, const Vector3d& origin, const Matrix3d& R, std::vector<Vector3d>* out) {
    for (size_t i = 0; i < frame_points.size(); ++i) {
      if (frame_points[i].segment == seg) (*out)[i] = origin + R * frame_points[i].in_segment;
    }
  };
  const Vector3d hip_mid = 0.5 * (fr.hjc[0] + fr.hjc[1]);
  std::vector<Vector3d> targets(frame_points.size(), Vector3d::Zero());
  frame_targets("pelvis", hip_mid, fr.Rp, &targets);
  for (int side = 0; side < 2; ++side) {
    const std::string sfx = side == 0 ? "_r" : "_l";
    frame_targets("thigh" + sfx, fr.hjc[side], fr.R_thigh[side], &targets);
    frame_targets("shank" + sfx, fr.kjc[side], fr.R_shank[side], &targets);
  }
  LegPose pose;
  pose.world_from_pelvis.rotation = fr.Rp;
  pose.world_from_pelvis.translation = hip_mid;
  pose.angles = fit_model.ClampToLimits(JointAngles::Zero());
  IkFrameResult fit_result;
  LegState fit_state(fit_model);
  // The foot's origin (subtalar centre) hangs off the ankle: its target is where the current fit puts
  // it, with the measured foot orientation; a few rounds settle it.
  for (int round = 0; round < 4; ++round) {
    UpdateKinematics(fit_model, pose, &fit_state);
    for (int side = 0; side < 2; ++side) {
      const std::string seg = side == 0 ? "foot_r" : "foot_l";
      const Vector3d origin = fit_state.world_from_segment(fit_model.SegmentIndex(seg)).translation;
      frame_targets(seg, origin, fr.R_foot[side], &targets);
    }
    fit.SolveFrame(targets, pose, &fit_result);
    pose = fit_result.pose;
  }
  summary->landmark_rms_error = fit_result.rms_error;
  summary->static_angles = pose.angles;
  return pose;
}

// 6. Markers from the static pose: the set's offsets, or the static means in their segment's frame.
void PlaceMarkers(const ScalingInput& in, const LegPose& pose, LegModelDefinition* def, ScalingSummary* summary) {
  LegModel bare = LegModel::FromDefinition(*def, "subject model");
  LegState state(bare);
  UpdateKinematics(bare, pose, &state);
  for (const MarkerSetEntry& e : in.set.markers) {
    const int segment = bare.SegmentIndex(e.segment);
    if (segment < 0) ThrowInputError(in.set.source.string(), "marker '" + e.name + "' is on segment '" + e.segment + "', which the model lacks");
    MarkerDefinition m;
    m.name = e.name;
    m.segment = e.segment;
    if (e.offset) {
      m.offset = *e.offset;
    } else {
      const auto it = in.means.position.find(e.name);
      if (it == in.means.position.end()) {
        if (!e.is_virtual && !e.static_only) summary->warnings.push_back("marker " + e.name + " is not in the static trial: not placed, not used in IK");
        continue;
      }
      m.offset = state.world_from_segment(segment).Inverse() * it->second;
    }
    def->markers.push_back(m);
  }
}

// 7. Static marker errors with the final model (frames in the time window, unflagged).
void StaticMarkerErrors(const ScalingInput& in, SubjectScaling* result) {
  const ScalingOptions& options = in.options;
  const IkTrialResult static_ik = SolveTrial(result->model, in.set, in.static_trial, options.static_ik);
  double sum_rms = 0;
  int n = 0;
  for (size_t f = 0; f < static_ik.frames.size(); ++f) {
    const double t = static_ik.times[f];
    if (t < options.start_time - 1e-9) continue;
    if (options.end_time > options.start_time && t > options.end_time + 1e-9) continue;
    const IkFrameResult& r = static_ik.frames[f];
    if (r.flagged || !std::isfinite(r.rms_error)) continue;
    sum_rms += r.rms_error;
    ++n;
    if (r.max_error > result->summary.static_max_error) {
      result->summary.static_max_error = r.max_error;
      result->summary.static_max_error_marker = static_ik.marker_names[r.max_error_marker];
    }
  }
  result->summary.static_rms_error = n ? sum_rms / n : kNaN;
}

}  // namespace

SubjectScaling ScaleSubject(const MarkerRecording& static_trial, const MarkerSet& set, const ScalingOptions& options,
                            const MarkerRecording* functional_trial) {
  options.Validate();
  ScalingInput in{static_trial, set, options, functional_trial, static_trial.source().string(),
                  MeanPositions(static_trial, set, options), std::nullopt};
  ScalingSummary summary;
  summary.static_trial = static_trial.source().filename().string();
  summary.marker_set = set.name;
  summary.num_static_frames = in.means.num_frames;
  StaticFrames frames;
  MeasurePelvis(in, &frames);
  MatchFunctionalTrial(&in);
  MeasureHipCentres(in, &frames, &summary);
  MeasureLegs(in, &frames, &summary);
  LegModelDefinition def = SubjectDefinition(in, frames, &summary);
  const LegPose pose = FitStaticPose(in, frames, def, &summary);
  PlaceMarkers(in, pose, &def, &summary);
  SubjectScaling result{LegModel::FromDefinition(def, "subject model"), pose, summary};
  StaticMarkerErrors(in, &result);
  return result;
}

void VisitFields(ScalingOptions& o, OptionVisitor& v) {
  VisitChoice(v,
              {"hip_centre",
               "Hip joint centre: harrington2007 (regression on the pelvis markers), virtual_markers (the lab's "
               "hip-centre markers in the static trial, e.g. R_HJC / L_HJC) or functional (SCoRE over the trial)"},
              &o.hip_centre, kHipCentreMethodNames, "hip centre method");
  v.Field({"functional_min_frames", "SCoRE: frames needed", kNoFlag}, &o.functional.min_frames);
  v.Field({"functional_min_conditioning", "SCoRE: smallest conditioning of its system", kNoFlag},
          &o.functional.min_conditioning);
  v.Field({"use_virtual_joint_centres", "Use the set's virtual knee / ankle centres without medial markers", kNoFlag},
          &o.use_virtual_joint_centres);
  v.Field({"start_time", "Static frames from this time, s", kNoFlag}, &o.start_time);
  v.Field({"end_time", "Static frames up to this time, s (<= start_time: to the end)", kNoFlag}, &o.end_time);
  v.Field({"knee_width",
           "Knee width for sets without medial markers, m, where the static trial does not carry the subject's (a "
           "C3D's PROCESSING:RKneeWidth / LKneeWidth)"},
          &o.knee_width);
  v.Field({"ankle_width",
           "Ankle width for sets without medial markers, m, where the static trial does not carry the subject's "
           "(PROCESSING:RAnkleWidth / LAnkleWidth)"},
          &o.ankle_width);
  v.Field({"widths_from_static_trial",
           "Use --knee-width / --ankle-width even where the static trial carries measured widths",
           "!--ignore-measured-widths"},
          &o.widths_from_static_trial);
  v.Field({"marker_radius", "Marker radius, m", kNoFlag}, &o.marker_radius);
  v.Field({"ankle_axis_from_malleoli", "Ankle axis through the malleoli when the static trial has both", kNoFlag},
          &o.ankle_axis_from_malleoli);
  v.Field({"knee_axis_from_motion",
           "Knee axis from each trial's thigh and shank markers (functional hinge axis) instead of the epicondyle "
           "line (needs 3 IK markers on each thigh and shank)",
           "--functional-knee-axis"},
          &o.knee_axis_from_motion);
  v.Field({"knee_axis_min_range", "Smallest knee rotation range for the functional knee axis, radians", kNoFlag},
          &o.knee_axis_min_range);
  v.Field({"joint_limit_margin", "Widening of the generated model's joint limits on both sides, radians", kNoFlag},
          &o.joint_limit_margin);
  v.Field({"body_mass", "Body mass for the generated model's girths, kg", kNoFlag}, &o.body_mass);
  v.Section({"static_ik", "IK of the static pose report", kNoFlag}, [&] { VisitFields(o.static_ik, v); });
}

}  // namespace legtrack
