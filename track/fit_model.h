// The fit stage's subject model, one function per route (track/fit_stage.h picks the route):
//   - given:   a model file (ReadSubjectModelWithMesh), used as it is;
//   - static:  a static marker trial scaled by legtrack-convert's scaling (capture/scaling.h
//              ScaleSubject, the marker set found as convert finds it): segment lengths and joint
//              centres from the markers, girths from the anthropometric regression of
//              model/anthropometry.h (height from the leg length, the body mass given, or the
//              trial's, or the default), checked to be a standing trial first;
//   - generic: the generated model (model/model_generator.h, as `legtrack-model measured`) for a
//              standing height and body mass, for a session with no scan and no markers;
//   - scan:    a surface scan (PLY or PCD) with the model registered to it, pose and shape together
//              (model/scan_fit.h: articulated ICP), starting from a given model or the generated
//              one for a height (default 1.75 m; the fit rescales it to the scan's height first).
// Each returns a FittedModel: the model and what it came from, for fit.yaml.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "capture/recording_io.h"
#include "capture/scaling.h"
#include "model/leg_model.h"
#include "model/scan_fit.h"

namespace legtrack {

class OptionVisitor;

enum class ModelRoute { kGiven, kStatic, kGeneric, kScan };
const char* ModelRouteToString(ModelRoute route);  // "model", "static", "generic", "scan"

// Segment lengths of a model at its reference shape, m: hip centre to knee centre (thigh), knee to
// ankle centre (shank), the foot segment's length (heel to toe tip; 0 for a foot without scaling),
// and the distance between the hip centres.
struct SegmentLengths {
  double thigh_r = 0.0, thigh_l = 0.0, shank_r = 0.0, shank_l = 0.0, foot_r = 0.0, foot_l = 0.0;
  double hip_width = 0.0;
};
SegmentLengths SegmentLengthsOf(const LegModel& model);

// How far a static trial is from standing still and straight (FitModelOptions's limits).
struct StandingCheck {
  // The markers' travel over the static frames (each marker's: the diagonal of the box around its
  // positions), m: the median over the markers, and the largest with its marker; the frames counted.
  double median_travel = 0.0;
  double largest_travel = 0.0;
  std::string largest_travel_marker;
  int frames = 0;
  // Per side (right, left), from the mean static markers: the ASIS's height above the lateral ankle
  // marker over the path ASIS - lateral knee - lateral ankle marker (1: the leg straight and
  // vertical; about 0.6 sitting).
  double leg_straightness_r = 0.0, leg_straightness_l = 0.0;
};

// The static route's options (the scaling's are ScalingOptions, beside them in FitRequest).
struct FitModelOptions {
  // A static trial's markers sway by a few millimetres; when their median travel over the static
  // frames exceeds this (m, > 0) the trial is a movement, not a static one. Default 0.10 m (the
  // shared static trials: medians 4-11 mm, the largest single marker 13-76 mm, a head or hand; their
  // walking trials: metres).
  double max_static_marker_travel = 0.10;
  // Smallest leg straightness (StandingCheck, in (0, 1]) of a standing static trial, each side.
  // Default 0.90 (the shared static trials: 0.976-0.981; simulated sitting, hips and knees at 90
  // degrees: 0.64; one hip at 45 and its knee at 90 degrees: 0.78).
  double min_leg_straightness = 0.90;
  void Validate() const;  // InputError "FitModelOptions.<field> = <value>: <rule>"
};
void VisitFields(FitModelOptions& options, OptionVisitor& visit);

struct FittedModel {
  ModelRoute route = ModelRoute::kGiven;
  std::optional<LegModel> model;
  std::string source;  // the file, or "generated for height 1.80 m, mass 75 kg"
  // The body mass the girths were regressed from (static and generic routes), kg, and where it
  // came from: "--mass", "the trial's PROCESSING:Bodymass" or "default".
  double mass = 0.0;
  std::string mass_source;
  double height = 0.0;  // m: given (generic) or regressed from the leg (static); 0 for a given model
  // Static route: the scaling's report (residuals, methods) and the standing check.
  std::optional<ScalingSummary> scaling;
  std::optional<StandingCheck> standing;
  std::vector<std::string> warnings;
  // Scan route: the fit (its summary, and the points with their residuals for the picture).
  std::optional<ScanFitResult> scan;
};

// The inputs of the static route.
struct StaticTrialRequest {
  std::filesystem::path trial;  // .c3d or .trc
  std::string marker_set;       // a shipped set's name or a YAML file; empty: found from the trial
  double mass = 0.0;            // kg; 0: the trial's, else ScalingOptions' default, with a warning
  RecordingReadOptions read;
  ScalingOptions scaling;
  FitModelOptions checks;
};

// The given model file with its mesh.
FittedModel ModelFromFile(const std::filesystem::path& model);
// The static route: InputError naming the trial for a file that cannot be read, a trial lacking
// the set's markers (per set, its missing ones), a trial that moves or is not standing
// (StandingCheck against `checks`), or scaling that fails (capture/scaling.h).
FittedModel ModelFromStaticTrial(const StaticTrialRequest& request);
// The generated model for `height` (m) and `mass` (kg; 0: the default, with a warning).
FittedModel GenericModelForHeight(double height, double mass);
// The scan route: `start` (ModelFromFile or GenericModelForHeight) registered to the scan
// (model/scan_fit.h FitScanFile); InputError naming the scan for one that cannot be read, in other
// units or axes than `options` say, with too few points near the model, or missing a leg.
FittedModel ModelFromScan(const std::filesystem::path& scan, FittedModel start, const ScanFitOptions& options);

}  // namespace legtrack
