#include "track/fit_stage.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>
#include <optional>
#include <sstream>

#include "capture/session_io.h"
#include "core/atomic_file.h"
#include "core/cli.h"
#include "core/error.h"
#include "core/image_file.h"
#include "core/log.h"
#include "core/option_fields.h"
#include "core/option_yaml.h"
#include "core/output_transaction.h"
#include "core/text.h"
#include "core/yaml_io.h"
#include "core/csv.h"
#include "model/model_io.h"
#include "model/shaped_model.h"
#include "model/motion_io.h"
#include "prior/prior_file.h"
#include "track/overlay.h"
#include "track/track_inputs.h"

namespace legtrack {
namespace fs = std::filesystem;

namespace {

std::string Quoted(const fs::path& p) { return "\"" + p.string() + "\""; }

// The route's fields: one route, and no field of another route.
void ValidateRoute(const FitRequest& r) {
  auto fail = [](const std::string& field, const std::string& value, const std::string& rule) {
    ThrowInputError("FitRequest." + field + " = " + value, rule);
  };
  if (!r.scan.empty() && !r.static_trial.empty()) {
    fail("scan", Quoted(r.scan),
         "give one subject model route, not both --scan and --static (" + r.static_trial.string() +
             "): drop one (the scan gives the surface and the joint centres, the static trial the joint centres)");
  }
  if (!r.model.empty() && !r.static_trial.empty()) {
    fail("model", Quoted(r.model),
         "give one subject model, not both --model and --static (" + r.static_trial.string() +
             "): drop --model to fit the model from the static trial, or drop --static to use the given model");
  }
  if (r.height != 0.0 && !(r.height > 0.5 && r.height < 2.5)) {
    fail("height", FormatDouble(r.height),
         std::string("must be a standing height in (0.5, 2.5) m") +
             (r.height >= 50 && r.height < 250 ? " (it reads as centimetres: give " + FormatDouble(r.height / 100) + ")" : ""));
  }
  if (r.mass != 0.0 && !(r.mass > 10 && r.mass <= 300)) fail("mass", FormatDouble(r.mass), "must be in (10, 300] kg");
  if (r.height != 0.0 && !r.model.empty()) {
    fail("height", FormatDouble(r.height),
         r.scan.empty() ? "the given model (--model) has its own size: drop --height"
                        : "the scan fit starts from the given model (--model), which has its own size: drop --height");
  }
  if (r.height != 0.0 && !r.static_trial.empty()) {
    fail("height", FormatDouble(r.height), "the static trial (--static) gives the segment lengths: drop --height");
  }
  if (r.mass != 0.0 && !r.model.empty()) {
    fail("mass", FormatDouble(r.mass), "the given model (--model) has its own girths: drop --mass");
  }
  if (!r.marker_set.empty() && r.static_trial.empty()) {
    fail("marker_set", "\"" + r.marker_set + "\"", "a marker set is for a static trial (--static): drop --marker-set");
  }
  if (r.model.empty() && r.static_trial.empty() && r.height == 0.0 && r.scan.empty()) {
    fail("model", "\"\"",
         "no subject model: give --scan SCAN (a surface scan), --static TRIAL (a static marker trial), --model "
         "SUBJECT.yaml (with --session), or --session with --height H (the generated model for that height)");
  }
  if (r.session.empty() && !r.model.empty() && r.scan.empty()) {
    fail("session", "\"\"",
         "a given model (--model) without a session leaves nothing to fit: give --session and --rig to find its "
         "first pose");
  }
  if (r.session.empty() && r.height != 0.0 && r.scan.empty()) {
    fail("session", "\"\"",
         "--height sizes the generated model for a session: give --session and --rig (or write the model with "
         "legtrack-model measured)");
  }
}

}  // namespace

void FitRequest::Validate() const {
  auto fail = [](const char* field, const std::string& value, const char* rule) {
    ThrowInputError(std::string("FitRequest.") + field + " = " + value, rule);
  };
  if (out.empty()) fail("out", "\"\"", "give the output folder (--out)");
  if (refine_shape && session.empty()) {
    fail("refine_shape", "true", "the shape is refined from a session's images: give --session and --rig");
  }
  ValidateRoute(*this);
  if (!session.empty() && rig.empty()) fail("rig", "\"\"", "give the session's rig (--rig)");
  if (session.empty() && !rig.empty()) fail("session", "\"\"", "a rig (--rig) is for a session: give --session");
  if (session.empty() && !prior.empty()) fail("prior", Quoted(prior), "a prior is for a session's first pose: drop --prior");
  if (frame < -1) fail("frame", std::to_string(frame), "must be a session frame number, or -1 for the first");
  if (!static_trial.empty()) {
    scaling.Validate();
    static_checks.Validate();
  }
  if (!scan.empty()) {
    scan_fit.Validate("scan_fit");
    scan_picture.Validate();
  }
  if (!session.empty()) first_pose.Validate();
  if (refine_shape) shape_fit.Validate();
  if (!(shape_fit_max_iou_drop >= 0.0 && shape_fit_max_iou_drop <= 1.0)) {
    fail("shape_fit_max_iou_drop", FormatDouble(shape_fit_max_iou_drop), "must be in [0, 1]");
  }
}

ModelRoute FitRequest::Route() const {
  if (!scan.empty()) return ModelRoute::kScan;
  if (!static_trial.empty()) return ModelRoute::kStatic;
  if (!model.empty()) return ModelRoute::kGiven;
  return ModelRoute::kGeneric;
}

void VisitFields(FitRequest& r, OptionVisitor& v) {
  v.Field({"model", "Subject model YAML with its mesh (the given-model route)"}, &r.model);
  v.Field({"static_trial", "Static marker trial, .c3d or .trc (the static route)", "--static"}, &r.static_trial);
  v.Field({"scan", "Surface scan, PLY or PCD (the scan route; start: --model, or the generated model for --height)"},
          &r.scan);
  v.Field({"marker_set", "Marker set of the static trial: a shipped name or a YAML file (empty: found)"}, &r.marker_set);
  v.Field({"height", "Standing height, m, of the generated model for a session (0: none)"}, &r.height);
  v.Field({"mass", "Body mass, kg, for the girths (0: the static trial's, else 70 kg)"}, &r.mass);
  v.Field({"session", "Session folder (session.yaml, one folder or video per camera); empty: the model only"},
          &r.session);
  v.Field({"rig", "Rig YAML (legtrack-calibrate; world: the floor frame)"}, &r.rig);
  v.Field({"prior", "Pose prior YAML for the refinement (empty: none)"}, &r.prior);
  v.Field({"out", "Output folder"}, &r.out);
  v.Field({"frame", "Session frame to search (-1: the first frame every camera has)"}, &r.frame);
  v.Field({"cameras", "Cameras to use (names); empty: all of the session's"}, &r.cameras);
  v.Field({"overwrite", "Replace an earlier run's output folder"}, &r.overwrite);
  v.Section({"read", "How the static trial is read", kNoFlag}, [&] { VisitFields(r.read, v); });
  v.Section({"scaling", "Scaling from the static trial", "--"}, [&] { VisitFields(r.scaling, v); });
  v.Section({"static_checks", "The static trial's standing check", kNoFlag}, [&] { VisitFields(r.static_checks, v); });
  v.Section({"scan_fit", "The fit to a surface scan (model/scan_fit.h)", "--"}, [&] { VisitFields(r.scan_fit, v); });
  v.Section({"scan_picture", "The scan fit's picture", kNoFlag}, [&] { VisitFields(r.scan_picture, v); });
  v.Section({"first_pose", "The first pose's search", "--"}, [&] { VisitFields(r.first_pose, v); });
  v.Field({"refine_shape", "Refine the model's lengths and girths from the session frame's images"}, &r.refine_shape);
  v.Field({"shape_fit_max_iou_drop", "A shape fit lowering the mean silhouette IoU by more than this is not kept", kNoFlag},
          &r.shape_fit_max_iou_drop);
  v.Section({"shape_fit", "The shape from the images (track/shape_fit.h)", kNoFlag}, [&] { VisitFields(r.shape_fit, v); });
}

std::string FitSummary::BriefReport() const {
  const SegmentLengths& l = lengths;
  std::string s = std::string("model (") + ModelRouteToString(route) + "): thigh " + FormatFixed(l.thigh_r, 3) + " / " +
                  FormatFixed(l.thigh_l, 3) + " m, shank " + FormatFixed(l.shank_r, 3) + " / " + FormatFixed(l.shank_l, 3) +
                  " m, hip width " + FormatFixed(l.hip_width, 3) + " m";
  if (scaling) s += "; " + scaling->BriefReport();
  if (shape) s += "\n" + shape->BriefReport();
  if (has_pose) s += "\nframe " + std::to_string(frame) + ": " + first_pose.BriefReport();
  return s;
}

namespace {

// What the stage reads: the subject model by its route; with a session its cameras and rig, the
// frame, its images and the prior.
struct FitInputs {
  FittedModel fitted;
  bool has_session = false;
  TrackInputs session;  // rig, session, cameras (track/track_inputs.h)
  MatchedFrame match;
  std::vector<ImageU8> images;
  std::vector<const ImageU8*> pointers;
  std::optional<ParzenPrior> prior;
};

// The frame searched: the request's, else the first every selected camera has, else the first.
MatchedFrame SelectFrame(const FitRequest& request, const TrackInputs& in) {
  const std::vector<MatchedFrame>& matches = in.session->matches();
  if (matches.empty()) {
    ThrowInputError(request.session.string(), "the session has no frames",
                    "Check session.yaml's frame_pattern and the camera folders");
  }
  auto cameras_with_frame = [&](const MatchedFrame& m) {
    int n = 0;
    for (int s : in.session_camera) n += m.frames[s] >= 0;
    return n;
  };
  if (request.frame >= 0) {
    for (const MatchedFrame& m : matches) {
      if (m.tick == request.frame) return m;
    }
    ThrowInputError("--frame " + std::to_string(request.frame), "the session has no such frame",
                    "It has frames " + std::to_string(matches.front().tick) + ".." + std::to_string(matches.back().tick));
  }
  for (const MatchedFrame& m : matches) {
    if (cameras_with_frame(m) == static_cast<int>(in.session_camera.size())) return m;
  }
  return matches.front();
}

void LoadImages(FitInputs* in) {
  const TrackInputs& s = in->session;
  SessionFrameLoader loader(*s.session, ColorMode::kBgr, &s.rig);
  in->images.resize(s.camera_names.size());
  in->pointers.assign(s.camera_names.size(), nullptr);
  int present = 0;
  for (size_t c = 0; c < s.camera_names.size(); ++c) {
    const int frame = in->match.frames[s.session_camera[c]];
    if (frame < 0) {
      in->session.warnings.push_back(s.camera_names[c] + " has no image of frame " + std::to_string(in->match.tick) +
                                     ": left out");
      continue;
    }
    loader.LoadInto(s.camera_names[c], frame, &in->images[c]);
    in->pointers[c] = &in->images[c];
    ++present;
  }
  if (present < 2) {
    ThrowInputError("frame " + std::to_string(in->match.tick) + " of " + s.session->folder().string(),
                    "has images of " + CountOf(present, "camera") + " (" + Join(s.camera_names) + " selected)",
                    "The first pose needs two cameras or more: choose another frame with --frame");
  }
}

double MeanOf(const std::vector<double>& values) {
  double sum = 0.0;
  for (double v : values) sum += v;
  return values.empty() ? 0.0 : sum / values.size();
}

// The shape fit is kept unless the model's silhouette overlaps the segmentation less after it than
// before, on average over the cameras, by more than `max_drop`.
bool ShapeFitAccepted(const ShapeFitSummary& s, double max_drop) {
  return MeanOf(s.iou_after) >= MeanOf(s.iou_before) - max_drop;
}

// The place a route makes the model: one function per route (track/fit_model.h).
FittedModel SubjectModel(const FitRequest& request) {
  switch (request.Route()) {
    case ModelRoute::kGiven:
      return ModelFromFile(request.model);
    case ModelRoute::kStatic: {
      StaticTrialRequest s;
      s.trial = request.static_trial;
      s.marker_set = request.marker_set;
      s.mass = request.mass;
      s.read = request.read;
      s.scaling = request.scaling;
      s.checks = request.static_checks;
      return ModelFromStaticTrial(s);
    }
    case ModelRoute::kGeneric:
      return GenericModelForHeight(request.height, request.mass);
    case ModelRoute::kScan: {
      // The fit rescales its start to the scan's height; 1.75 m only sets the generated girths' build.
      FittedModel start = !request.model.empty() ? ModelFromFile(request.model)
                                                 : GenericModelForHeight(request.height > 0 ? request.height : 1.75, request.mass);
      return ModelFromScan(request.scan, std::move(start), request.scan_fit);
    }
  }
  LEGTRACK_CHECK(false) << "unknown route";
  return {};
}

// The session's cameras, frame and prior first (quick to check), then the model, then the images.
FitInputs ReadFitInputs(const FitRequest& request) {
  request.Validate();
  FitInputs in;
  in.has_session = !request.session.empty();
  if (in.has_session) {
    OpenSessionCameras(request.session, request.rig, request.cameras, &in.session);
    in.match = SelectFrame(request, in.session);
    CheckImageSizes(in.session);
    if (!request.prior.empty()) in.prior.emplace(MakeParzenPrior(LoadPrior(request.prior)));
  }
  in.fitted = SubjectModel(request);
  if (in.has_session) LoadImages(&in);
  return in;
}

void EmitCandidates(YAML::Emitter& y, const FirstPoseSummary& s) {
  y << YAML::Key << "candidates" << YAML::Value << YAML::BeginSeq;
  for (size_t i = 0; i < s.candidates.size(); ++i) {
    const FirstPoseCandidate& c = s.candidates[i];
    y << YAML::BeginMap;
    y << YAML::Key << "posture" << YAML::Value << c.posture;
    y << YAML::Key << "heading_deg" << YAML::Value << YamlNumber(std::round(c.heading * 180.0 / M_PI * 10.0) / 10.0);
    y << YAML::Key << "region_score" << YAML::Value << YamlNumber(c.region_score);
    y << YAML::Key << "refined" << YAML::Value << c.refined;
    if (c.refined) {
      y << YAML::Key << "fit_score" << YAML::Value << YamlNumber(c.fit_score);
      y << YAML::Key << "edge_support" << YAML::Value << YamlNumber(c.edge_support);
      y << YAML::Key << "pose" << YAML::Value << YAML::Flow;
      EmitPoseMap(y, c.pose);
    }
    if (static_cast<int>(i) == s.best) y << YAML::Key << "chosen" << YAML::Value << true;
    y << YAML::EndMap;
  }
  y << YAML::EndSeq;
}

void EmitLengths(YAML::Emitter& y, const SegmentLengths& l) {
  y << YAML::Key << "lengths" << YAML::Value << YAML::Flow << YAML::BeginMap;
  const std::pair<const char*, double> rows[] = {{"thigh_r", l.thigh_r}, {"thigh_l", l.thigh_l}, {"shank_r", l.shank_r},
                                                 {"shank_l", l.shank_l}, {"foot_r", l.foot_r},   {"foot_l", l.foot_l},
                                                 {"hip_width", l.hip_width}};
  for (const auto& [key, value] : rows) y << YAML::Key << key << YAML::Value << YamlNumber(value);
  y << YAML::EndMap;
}

void EmitScaling(YAML::Emitter& y, const ScalingSummary& s, const StandingCheck& c) {
  y << YAML::Key << "static_trial" << YAML::Value << YAML::BeginMap;
  y << YAML::Key << "marker_set" << YAML::Value << s.marker_set;
  y << YAML::Key << "frames" << YAML::Value << s.num_static_frames;
  y << YAML::Key << "hip_centre_method" << YAML::Value << s.hip_centre_method;
  y << YAML::Key << "knee_centre_method" << YAML::Value << s.knee_centre_method;
  y << YAML::Key << "ankle_centre_method" << YAML::Value << s.ankle_centre_method;
  y << YAML::Key << "static_rms_error" << YAML::Value << YamlNumber(s.static_rms_error);
  y << YAML::Key << "static_max_error" << YAML::Value << YamlNumber(s.static_max_error);
  y << YAML::Key << "static_max_error_marker" << YAML::Value << s.static_max_error_marker;
  y << YAML::Key << "landmark_rms_error" << YAML::Value << YamlNumber(s.landmark_rms_error);
  y << YAML::Key << "meets_guideline" << YAML::Value << s.MeetsGuideline();
  y << YAML::Key << "standing" << YAML::Value << YAML::Flow << YAML::BeginMap;
  y << YAML::Key << "median_marker_travel" << YAML::Value << YamlNumber(c.median_travel);
  y << YAML::Key << "largest_marker_travel" << YAML::Value << YamlNumber(c.largest_travel);
  y << YAML::Key << "largest_travel_marker" << YAML::Value << c.largest_travel_marker;
  y << YAML::Key << "leg_straightness_r" << YAML::Value << YamlNumber(c.leg_straightness_r);
  y << YAML::Key << "leg_straightness_l" << YAML::Value << YamlNumber(c.leg_straightness_l);
  y << YAML::EndMap;
  y << YAML::EndMap;
}

// The model's route, source, size and shape, and for the static route the scaling's residuals.
void EmitModel(YAML::Emitter& y, const FittedModel& f, const FitSummary& s) {
  y << YAML::Key << "model" << YAML::Value << YAML::BeginMap;
  y << YAML::Key << "route" << YAML::Value << ModelRouteToString(f.route);
  y << YAML::Key << "source" << YAML::Value << f.source;
  y << YAML::Key << "file" << YAML::Value << "subject.yaml";
  if (f.height > 0) y << YAML::Key << "height" << YAML::Value << YamlNumber(f.height);
  if (f.mass > 0) {
    y << YAML::Key << "mass" << YAML::Value << YamlNumber(f.mass);
    y << YAML::Key << "mass_source" << YAML::Value << f.mass_source;
  }
  EmitLengths(y, s.lengths);
  y << YAML::Key << "segments" << YAML::Value << YAML::BeginMap;
  for (const SegmentDefinition& seg : f.model->definition().segments) {
    if (!seg.scaling) continue;
    y << YAML::Key << seg.name << YAML::Value << YAML::Flow << YAML::BeginMap;
    y << YAML::Key << "length" << YAML::Value << YamlNumber(seg.scaling->length);
    y << YAML::Key << "girth" << YAML::Value << YamlNumber(seg.scaling->girth);
    y << YAML::EndMap;
  }
  y << YAML::EndMap;
  if (f.scaling) EmitScaling(y, *f.scaling, *f.standing);
  if (s.shape) {
    const ShapeFitSummary& sh = *s.shape;
    y << YAML::Key << "shape_from_images" << YAML::Value << YAML::BeginMap;
    y << YAML::Key << "rounds" << YAML::Value << sh.rounds;
    y << YAML::Key << "settled" << YAML::Value << sh.settled;
    y << YAML::Key << "kept" << YAML::Value << s.shape_kept;
    y << YAML::Key << "parameters_at_bounds" << YAML::Value << sh.parameters_at_bounds;
    y << YAML::Key << "iou_before" << YAML::Value << YAML::Flow << sh.iou_before;
    y << YAML::Key << "iou_after" << YAML::Value << YAML::Flow << sh.iou_after;
    y << YAML::Key << "parameters" << YAML::Value << YAML::BeginMap;
    for (size_t i = 0; i < sh.parameter_names.size(); ++i) {
      y << YAML::Key << sh.parameter_names[i] << YAML::Value << YAML::Flow << YAML::BeginMap;
      y << YAML::Key << "start" << YAML::Value << YamlNumber(sh.start_shape(i));
      y << YAML::Key << "fitted" << YAML::Value << YamlNumber(sh.shape(i));
      y << YAML::EndMap;
    }
    y << YAML::EndMap;
    y << YAML::EndMap;
  }
  if (f.scan) {
    y << YAML::Key << "scan" << YAML::Value;
    EmitScanFitSummary(y, f.scan->summary);
    y << YAML::Key << "picture" << YAML::Value << "scan_fit.png";
  }
  y << YAML::EndMap;
}

void EmitFirstPose(const FitRequest& request, const FitInputs& in, const FitSummary& s, YAML::Emitter* out) {
  YAML::Emitter& y = *out;
  const FirstPoseSummary& f = s.first_pose;
  y << YAML::Key << "frame" << YAML::Value << s.frame;
  y << YAML::Key << "time" << YAML::Value << YamlNumber(in.match.time);
  y << YAML::Key << "prior" << YAML::Value << (in.prior ? request.prior.string() : std::string("none"));
  y << YAML::Key << "floor_search" << YAML::Value << YAML::BeginMap;
  y << YAML::Key << "position" << YAML::Value << YAML::Flow << std::vector<double>{f.floor_position.x(), f.floor_position.y()};
  y << YAML::Key << "score" << YAML::Value << YamlNumber(f.floor_score);
  y << YAML::Key << "grid_points" << YAML::Value << f.floor_points;
  y << YAML::EndMap;
  y << YAML::Key << "pose" << YAML::Value << YAML::Flow;
  EmitPoseMap(y, f.pose);
  y << YAML::Key << "fit_score" << YAML::Value << YamlNumber(f.fit_score);
  y << YAML::Key << "polish" << YAML::Value << YAML::Flow << YAML::BeginMap;
  y << YAML::Key << "tracker_calls" << YAML::Value << f.polish_passes;
  y << YAML::Key << "settled" << YAML::Value << f.polish_settled << YAML::EndMap;
  y << YAML::Key << "cameras" << YAML::Value << YAML::BeginMap;
  for (size_t c = 0; c < f.cameras.size(); ++c) {
    const FirstPoseCamera& cam = f.cameras[c];
    y << YAML::Key << in.session.camera_names[c] << YAML::Value << YAML::Flow << YAML::BeginMap;
    y << YAML::Key << "has_image" << YAML::Value << cam.has_image;
    y << YAML::Key << "used" << YAML::Value << cam.used;
    y << YAML::Key << "confidence" << YAML::Value << YamlNumber(cam.confidence);
    y << YAML::Key << "region_score" << YAML::Value << YamlNumber(cam.region_score);
    y << YAML::Key << "silhouette_iou" << YAML::Value << YamlNumber(cam.iou);
    y << YAML::Key << "people_detected" << YAML::Value << cam.people;
    y << YAML::Key << "person_iou" << YAML::Value << YamlNumber(cam.person_iou);
    if (!cam.note.empty()) y << YAML::Key << "note" << YAML::Value << cam.note;
    y << YAML::EndMap;
  }
  y << YAML::EndMap;
  EmitCandidates(y, f);
}

void EmitSummary(const FitRequest& request, const FitInputs& in, const FitSummary& s, YAML::Emitter* out) {
  YAML::Emitter& y = *out;
  y << YAML::BeginMap;
  y << YAML::Key << "program" << YAML::Value << VersionString();
  y << YAML::Key << "request" << YAML::Value << YAML::BeginMap;
  EmitOptions(y, request);
  y << YAML::EndMap;
  EmitModel(y, in.fitted, s);
  if (s.has_pose) EmitFirstPose(request, in, s, out);
  y << YAML::EndMap;
}

void WriteOverlays(const FitInputs& in, const FirstPoseFinder& finder, const FitSummary& s, const fs::path& dir) {
  ImageU8 overlay;
  for (size_t c = 0; c < in.pointers.size(); ++c) {
    if (in.pointers[c] == nullptr) continue;
    const FirstPoseCamera& cam = s.first_pose.cameras[c];
    const std::string caption = in.session.camera_names[c] + " frame " + std::to_string(s.frame) + "  conf " +
                                FormatFixed(cam.confidence, 2) + "  IoU " + FormatFixed(cam.iou, 2) + (cam.used ? "" : "  (left out)");
    const Tracker& t = finder.tracker();
    DrawOverlay(*in.pointers[c], finder.view(static_cast<int>(c)), t.phi(static_cast<int>(c)),
                t.matched_pixels(static_cast<int>(c)), caption, cam.confidence, &overlay);
    WritePng(dir / (in.session.camera_names[c] + ".png"), overlay);
  }
}

void WriteResults(const FitRequest& request, const FitInputs& in, const FirstPoseFinder* finder, const FitSummary& s,
                  const fs::path& staging) {
  WriteLegModel(staging / "subject.yaml", *in.fitted.model);
  if (in.fitted.scan) WriteScanFitPicture(*in.fitted.scan, staging / "scan_fit.png", request.scan_picture);
  if (s.has_pose) {
    PoseFile pose;
    pose.pose = s.first_pose.pose;
    pose.frame = s.frame;
    pose.time = in.match.time;
    pose.has_time = true;
    WritePoseYaml(staging / "pose.yaml", pose);
    fs::create_directories(staging / "overlays");
    WriteOverlays(in, *finder, s, staging / "overlays");
  }
  std::string warnings;
  for (const std::string& w : s.warnings) warnings += w + "\n";
  WriteFileAtomically(staging / "warnings.txt", warnings);
  YAML::Emitter y;
  EmitSummary(request, in, s, &y);
  WriteYamlAtomically(staging / "fit.yaml", y);
}

}  // namespace

FitSummary RunFit(const FitRequest& request) {
  FitInputs in = ReadFitInputs(request);
  for (const std::string& w : in.session.warnings) LogWarning(w);
  StagedOutputFolder folder(request.out, request.overwrite, "legtrack-fit");
  FitSummary summary;
  summary.route = in.fitted.route;
  summary.lengths = SegmentLengthsOf(*in.fitted.model);
  summary.scaling = in.fitted.scaling;
  summary.out = request.out;
  summary.warnings = in.fitted.warnings;
  summary.warnings.insert(summary.warnings.end(), in.session.warnings.begin(), in.session.warnings.end());
  std::optional<FirstPoseFinder> finder;
  if (in.has_session) {
    FirstPoseOptions options = request.first_pose;
    options.tracker.use_prior = in.prior.has_value();
    finder.emplace(*in.fitted.model, in.session.rig, in.prior ? &*in.prior : nullptr, options);
    summary.has_pose = true;
    summary.frame = in.match.tick;
    summary.first_pose = finder->Find(in.pointers);
    if (request.refine_shape) {
      // The shape from the frame's images, from the found pose; then the first pose again for the
      // refined model (levelled, with the prior when given), which the overlays show.
      ShapeFitOptions so = request.shape_fit;
      so.num_threads = request.first_pose.num_threads;
      so.segmentation = options.tracker.segmentation;
      so.model_view = options.tracker.model_view;
      so.matching = options.tracker.matching;
      const ShapeFitFrame frame{summary.first_pose.pose, in.pointers};
      summary.shape = FitShapeToImages(*in.fitted.model, in.session.rig, std::span<const ShapeFitFrame>(&frame, 1), so);
      summary.warnings.insert(summary.warnings.end(), summary.shape->warnings.begin(), summary.shape->warnings.end());
    }
    if (summary.shape && !ShapeFitAccepted(*summary.shape, request.shape_fit_max_iou_drop)) {
      summary.shape_kept = false;
      summary.warnings.push_back(
          "the shape fitted to the images was not kept: the model's silhouette overlaps the segmentation less after it "
          "(mean IoU " + FormatFixed(MeanOf(summary.shape->iou_before), 3) + " before, " +
          FormatFixed(MeanOf(summary.shape->iou_after), 3) + " after): the images do not tell this subject's shape "
          "(trunk, arms or background inside the segmentation); the route's model is written");
    } else if (summary.shape) {
      summary.shape_kept = true;
      finder.reset();  // it refers to the model replaced below
      in.fitted.model.emplace(
          LegModel::FromDefinition(DefinitionWithShape(*in.fitted.model, summary.shape->shape, "shape fit"),
                                   "the model refined from the images"));
      in.fitted.source += ", shape refined from frame " + std::to_string(in.match.tick) + "'s images";
      summary.lengths = SegmentLengthsOf(*in.fitted.model);
      finder.emplace(*in.fitted.model, in.session.rig, in.prior ? &*in.prior : nullptr, options);
      summary.first_pose = finder->Find(in.pointers);
    }
    summary.warnings.insert(summary.warnings.end(), summary.first_pose.warnings.begin(),
                            summary.first_pose.warnings.end());
  }
  {
    OutputTransaction transaction;
    WriteResults(request, in, finder ? &*finder : nullptr, summary, folder.staging());
    transaction.Commit();
  }
  folder.Commit();
  return summary;
}

}  // namespace legtrack
