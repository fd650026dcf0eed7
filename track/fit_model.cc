#include "track/fit_model.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "capture/marker_set.h"
#include "core/csv.h"
#include "core/enum_names.h"
#include "core/error.h"
#include "core/option_fields.h"
#include "core/text.h"
#include "model/model_generator.h"
#include "track/track_inputs.h"

namespace legtrack {
namespace fs = std::filesystem;

namespace {

constexpr EnumName<ModelRoute> kModelRouteNames[] = {
    {ModelRoute::kGiven, "model"}, {ModelRoute::kStatic, "static"}, {ModelRoute::kGeneric, "generic"},
    {ModelRoute::kScan, "scan"}};

double OriginDistance(const LegModel& model, const std::string& segment) {
  const int s = model.SegmentIndex(segment);
  return s < 0 ? 0.0 : model.definition().segments[s].origin_in_parent.norm();
}

// The trial's marker set: the one named (which must match), else the shipped set it matches.
MarkerSet StaticMarkerSet(const MarkerRecording& recording, const std::string& name) {
  if (name.empty()) return SelectMarkerSet(BuiltinMarkerSets(), recording, TrialKind::kStatic);
  const MarkerSet set = LoadMarkerSet(name);
  if (!MatchMarkerSet(set, recording, TrialKind::kStatic).complete()) {
    SelectMarkerSet({set}, recording, TrialKind::kStatic);  // throws, listing the missing markers
  }
  return set;
}

bool InStaticWindow(double t, const ScalingOptions& o) {
  return t >= o.start_time - 1e-9 && (o.end_time <= o.start_time || t <= o.end_time + 1e-9);
}

// Every marker's travel over the static window (the diagonal of the box around its positions; markers
// seen in fewer than half of the window's frames left out): the median and the largest.
void MeasureMarkerTravel(const MarkerRecording& recording, const ScalingOptions& options, StandingCheck* check) {
  std::vector<double> travels;
  int window = 0;
  for (int f = 0; f < recording.NumFrames(); ++f) window += InStaticWindow(recording.Time(f), options);
  for (int m = 0; m < recording.NumMarkers(); ++m) {
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
    int seen = 0;
    for (int f = 0; f < recording.NumFrames(); ++f) {
      if (!InStaticWindow(recording.Time(f), options) || !recording.IsValid(f, m)) continue;
      lo = lo.cwiseMin(recording.Position(f, m));
      hi = hi.cwiseMax(recording.Position(f, m));
      ++seen;
    }
    if (seen == 0 || 2 * seen < window) continue;
    travels.push_back((hi - lo).norm());
    if (travels.back() > check->largest_travel) {
      check->largest_travel = travels.back();
      check->largest_travel_marker = recording.marker_names()[m];
    }
  }
  check->frames = window;
  if (travels.empty()) return;
  const size_t k = travels.size() / 2;
  std::nth_element(travels.begin(), travels.begin() + static_cast<std::ptrdiff_t>(k), travels.end());
  check->median_travel = travels[k];
}

std::string Millimetres(double metres) { return FormatFixed(1000.0 * metres, 0) + " mm"; }

void RefuseMovingTrial(const fs::path& trial, const StandingCheck& c, const FitModelOptions& checks) {
  if (c.median_travel <= checks.max_static_marker_travel) return;
  ThrowInputError(trial.string(),
                  "is not a static trial: its markers travel " + Millimetres(c.median_travel) + " (the median over them; " +
                      c.largest_travel_marker + " the most, " + Millimetres(c.largest_travel) + ") over " +
                      CountOf(c.frames, "static frame") + ", where a standing trial's markers sway a few mm (at most " +
                      Millimetres(checks.max_static_marker_travel) + ", FitModelOptions.max_static_marker_travel)",
                  "Give the standing calibration trial to --static (a walking or movement trial belongs to "
                  "legtrack-convert), or choose its still part (scaling.start_time / end_time in --config)");
}

// A landmark's mean position over the static window (NaN when the set does not name it or it is never seen).
Eigen::Vector3d MeanLandmark(const MarkerRecording& recording, const MarkerSet& set, const MarkerSetMatch& match,
                             const std::string& role, const ScalingOptions& options) {
  const Eigen::Vector3d none = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  const int entry = set.EntryIndex(set.Landmark(role));
  const int column = entry < 0 ? -1 : match.recording_index[entry];
  if (column < 0) return none;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  int n = 0;
  for (int f = 0; f < recording.NumFrames(); ++f) {
    if (!InStaticWindow(recording.Time(f), options) || !recording.IsValid(f, column)) continue;
    sum += recording.Position(f, column);
    ++n;
  }
  return n > 0 ? Eigen::Vector3d(sum / n) : none;
}

// Per side, from the mean static markers: the ASIS's height above the lateral ankle marker over the
// path ASIS - lateral knee - lateral ankle (before the scaling, whose measures a bent leg makes
// implausible). 1 when a side's landmarks are missing (the scaling then names them).
void MeasureLegStraightness(const MarkerRecording& recording, const MarkerSet& set, const ScalingOptions& options,
                            StandingCheck* check) {
  const MarkerSetMatch match = MatchMarkerSet(set, recording, TrialKind::kStatic);
  double* out[2] = {&check->leg_straightness_r, &check->leg_straightness_l};
  for (int side = 0; side < 2; ++side) {
    const std::string p = side == 0 ? "r_" : "l_";
    const Eigen::Vector3d asis = MeanLandmark(recording, set, match, p + "asis", options);
    const Eigen::Vector3d knee = MeanLandmark(recording, set, match, p + "knee_lateral", options);
    const Eigen::Vector3d ankle = MeanLandmark(recording, set, match, p + "ankle_lateral", options);
    const double path = (asis - knee).norm() + (knee - ankle).norm();
    *out[side] = std::isfinite(path) && path > 0 ? (asis.z() - ankle.z()) / path : 1.0;
  }
}

void RefuseBentLegs(const fs::path& trial, const StandingCheck& c, const FitModelOptions& checks) {
  const double worst = std::min(c.leg_straightness_r, c.leg_straightness_l);
  if (worst >= checks.min_leg_straightness) return;
  const char* side = c.leg_straightness_r <= c.leg_straightness_l ? "right" : "left";
  ThrowInputError(trial.string(),
                  "is not a standing trial: the " + std::string(side) + " ASIS stands " + FormatFixed(worst, 2) +
                      " of the path over the lateral knee to the lateral ankle marker above that ankle marker (right " + FormatFixed(c.leg_straightness_r, 2) +
                      ", left " + FormatFixed(c.leg_straightness_l, 2) + "; standing straight gives about 0.98, sitting about 0.6; at "
                      "least " + FormatFixed(checks.min_leg_straightness, 2) + ", FitModelOptions.min_leg_straightness)",
                  "The static trial must be standing upright on both feet, legs straight (--posture standing): give "
                  "the standing calibration trial to --static");
}

}  // namespace

const char* ModelRouteToString(ModelRoute route) { return EnumToName(kModelRouteNames, route); }

SegmentLengths SegmentLengthsOf(const LegModel& model) {
  SegmentLengths l;
  l.thigh_r = OriginDistance(model, "shank_r");
  l.thigh_l = OriginDistance(model, "shank_l");
  l.shank_r = OriginDistance(model, "talus_r");
  l.shank_l = OriginDistance(model, "talus_l");
  auto foot = [&](const char* name) {
    const int s = model.SegmentIndex(name);
    return s >= 0 && model.definition().segments[s].scaling ? model.definition().segments[s].scaling->length : 0.0;
  };
  l.foot_r = foot("foot_r");
  l.foot_l = foot("foot_l");
  const int r = model.SegmentIndex("thigh_r"), left = model.SegmentIndex("thigh_l");
  if (r >= 0 && left >= 0) {
    l.hip_width = (model.definition().segments[r].origin_in_parent - model.definition().segments[left].origin_in_parent).norm();
  }
  return l;
}

void FitModelOptions::Validate() const {
  auto fail = [](const char* field, double value, const char* rule) {
    ThrowInputError(std::string("FitModelOptions.") + field + " = " + FormatDouble(value), rule);
  };
  if (!(max_static_marker_travel > 0) || !std::isfinite(max_static_marker_travel)) {
    fail("max_static_marker_travel", max_static_marker_travel, "must be > 0 m");
  }
  if (!(min_leg_straightness > 0) || min_leg_straightness > 1) {
    fail("min_leg_straightness", min_leg_straightness, "must be in (0, 1]");
  }
}

void VisitFields(FitModelOptions& o, OptionVisitor& v) {
  v.Field({"max_static_marker_travel", "Largest median travel of a static trial's markers, m"},
          &o.max_static_marker_travel);
  v.Field({"min_leg_straightness",
           "Smallest ASIS height above the lateral ankle marker over the ASIS - knee - ankle marker path, per side"},
          &o.min_leg_straightness);
}

FittedModel ModelFromFile(const fs::path& model) {
  FittedModel f;
  f.route = ModelRoute::kGiven;
  f.model.emplace(ReadSubjectModelWithMesh(model));
  f.source = model.string();
  return f;
}

FittedModel ModelFromStaticTrial(const StaticTrialRequest& request) {
  request.checks.Validate();
  const MarkerRecording recording = ReadMarkerRecording(request.trial, request.read);
  FittedModel f;
  f.route = ModelRoute::kStatic;
  f.source = request.trial.string();
  StandingCheck check;
  MeasureMarkerTravel(recording, request.scaling, &check);
  RefuseMovingTrial(request.trial, check, request.checks);
  const MarkerSet set = StaticMarkerSet(recording, request.marker_set);
  MeasureLegStraightness(recording, set, request.scaling, &check);
  RefuseBentLegs(request.trial, check, request.checks);
  ScalingOptions scaling = request.scaling;
  const auto& measured = recording.subject_measurements();
  if (request.mass > 0) {
    scaling.body_mass = request.mass;
    f.mass_source = "--mass";
  } else if (measured.count("body_mass")) {
    scaling.body_mass = measured.at("body_mass");
    f.mass_source = "the trial's PROCESSING:Bodymass";
  } else {
    f.mass_source = "default";
    f.warnings.push_back("no body mass: --mass not given and " + request.trial.filename().string() +
                         " carries none; the girths are regressed for " + FormatFixed(scaling.body_mass, 0) +
                         " kg (give --mass)");
  }
  f.mass = scaling.body_mass;
  SubjectScaling s = ScaleSubject(recording, set, scaling);
  if (s.model.definition().anthropometry) f.height = s.model.definition().anthropometry->height;
  f.warnings.insert(f.warnings.end(), s.summary.warnings.begin(), s.summary.warnings.end());
  f.scaling = s.summary;
  f.standing = check;
  f.model.emplace(std::move(s.model));
  return f;
}

FittedModel GenericModelForHeight(double height, double mass) {
  FittedModel f;
  f.route = ModelRoute::kGeneric;
  AnthropometricMeasures measures;
  measures.height = height;
  if (mass > 0) {
    measures.mass = mass;
    f.mass_source = "--mass";
  } else {
    f.mass_source = "default";
    f.warnings.push_back("no body mass: --mass not given; the girths are regressed for " +
                         FormatFixed(measures.mass, 0) + " kg (give --mass)");
  }
  measures.Validate("--height / --mass");
  f.mass = measures.mass;
  f.height = height;
  f.source = "generated for height " + FormatFixed(height, 2) + " m, mass " + FormatFixed(measures.mass, 0) + " kg";
  LegModelDefinition def = GenerateLegModelDefinition(measures);
  def.name = "generic";
  f.model.emplace(LegModel::FromDefinition(std::move(def), "the generated model"));
  return f;
}

FittedModel ModelFromScan(const std::filesystem::path& scan, FittedModel start, const ScanFitOptions& options) {
  ScanFitResult fit = FitScanFile(scan, *start.model, options);
  FittedModel f;
  f.route = ModelRoute::kScan;
  f.source = scan.string() + " (from " + start.source + ")";
  f.mass = start.mass;
  f.mass_source = start.mass_source;
  f.warnings = start.warnings;
  f.warnings.insert(f.warnings.end(), fit.summary.warnings.begin(), fit.summary.warnings.end());
  LegModelDefinition subject = fit.subject;
  subject.name = "scan";
  f.model.emplace(LegModel::FromDefinition(std::move(subject), scan.string() + "'s fitted model"));
  f.scan = std::move(fit);
  return f;
}

}  // namespace legtrack
