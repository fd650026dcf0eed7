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
#include "model/motion_io.h"
#include "prior/prior_file.h"
#include "track/overlay.h"
#include "track/track_inputs.h"

namespace legtrack {
namespace fs = std::filesystem;

void FitRequest::Validate() const {
  auto fail = [](const char* field, const std::string& value, const char* rule) {
    ThrowInputError(std::string("FitRequest.") + field + " = " + value, rule);
  };
  if (session.empty()) fail("session", "\"\"", "give the session folder (--session)");
  if (rig.empty()) fail("rig", "\"\"", "give the rig (--rig)");
  if (model.empty()) fail("model", "\"\"", "give the subject model (--model)");
  if (out.empty()) fail("out", "\"\"", "give the output folder (--out)");
  if (frame < -1) fail("frame", std::to_string(frame), "must be a session frame number, or -1 for the first");
  first_pose.Validate();
}

void VisitFields(FitRequest& r, OptionVisitor& v) {
  v.Field({"session", "Session folder (session.yaml, one folder or video per camera)"}, &r.session);
  v.Field({"rig", "Rig YAML (legtrack-calibrate; world: the floor frame)"}, &r.rig);
  v.Field({"model", "Subject model YAML with its mesh"}, &r.model);
  v.Field({"prior", "Pose prior YAML for the refinement (empty: none)"}, &r.prior);
  v.Field({"out", "Output folder"}, &r.out);
  v.Field({"frame", "Session frame to search (-1: the first frame every camera has)"}, &r.frame);
  v.Field({"cameras", "Cameras to use (names); empty: all of the session's"}, &r.cameras);
  v.Field({"overwrite", "Replace an earlier run's output folder"}, &r.overwrite);
  v.Section({"first_pose", "The first pose's search", "--"}, [&] { VisitFields(r.first_pose, v); });
}

std::string FitSummary::BriefReport() const {
  return "frame " + std::to_string(frame) + ": " + first_pose.BriefReport();
}

namespace {

// What the stage reads: the session's cameras and rig, the frame, its images, the model, the prior.
struct FitInputs {
  TrackInputs session;  // rig, session, cameras (track/track_inputs.h)
  MatchedFrame match;
  std::vector<ImageU8> images;
  std::vector<const ImageU8*> pointers;
  std::optional<LegModel> model;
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

FitInputs ReadFitInputs(const FitRequest& request) {
  request.Validate();
  FitInputs in;
  OpenSessionCameras(request.session, request.rig, request.cameras, &in.session);
  in.match = SelectFrame(request, in.session);
  CheckImageSizes(in.session);
  in.model.emplace(ReadSubjectModelWithMesh(request.model));
  if (!request.prior.empty()) in.prior.emplace(MakeParzenPrior(LoadPrior(request.prior)));
  LoadImages(&in);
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

void EmitSummary(const FitRequest& request, const FitInputs& in, const FitSummary& s, YAML::Emitter* out) {
  YAML::Emitter& y = *out;
  const FirstPoseSummary& f = s.first_pose;
  y << YAML::BeginMap;
  y << YAML::Key << "program" << YAML::Value << VersionString();
  y << YAML::Key << "request" << YAML::Value << YAML::BeginMap;
  EmitOptions(y, request);
  y << YAML::EndMap;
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
  y << YAML::Key << "cameras" << YAML::Value << YAML::BeginMap;
  for (size_t c = 0; c < f.cameras.size(); ++c) {
    const FirstPoseCamera& cam = f.cameras[c];
    y << YAML::Key << in.session.camera_names[c] << YAML::Value << YAML::Flow << YAML::BeginMap;
    y << YAML::Key << "has_image" << YAML::Value << cam.has_image;
    y << YAML::Key << "used" << YAML::Value << cam.used;
    y << YAML::Key << "confidence" << YAML::Value << YamlNumber(cam.confidence);
    y << YAML::Key << "region_score" << YAML::Value << YamlNumber(cam.region_score);
    y << YAML::Key << "silhouette_iou" << YAML::Value << YamlNumber(cam.iou);
    if (!cam.note.empty()) y << YAML::Key << "note" << YAML::Value << cam.note;
    y << YAML::EndMap;
  }
  y << YAML::EndMap;
  EmitCandidates(y, f);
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

void WriteResults(const FitRequest& request, const FitInputs& in, const FirstPoseFinder& finder, const FitSummary& s,
                  const fs::path& staging) {
  PoseFile pose;
  pose.pose = s.first_pose.pose;
  pose.frame = s.frame;
  pose.time = in.match.time;
  pose.has_time = true;
  WritePoseYaml(staging / "pose.yaml", pose);
  fs::create_directories(staging / "overlays");
  WriteOverlays(in, finder, s, staging / "overlays");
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
  FirstPoseOptions options = request.first_pose;
  options.tracker.use_prior = in.prior.has_value();
  StagedOutputFolder folder(request.out, request.overwrite, "legtrack-fit");
  FirstPoseFinder finder(*in.model, in.session.rig, in.prior ? &*in.prior : nullptr, options);
  FitSummary summary;
  summary.frame = in.match.tick;
  summary.first_pose = finder.Find(in.pointers);
  summary.out = request.out;
  summary.warnings = in.session.warnings;
  summary.warnings.insert(summary.warnings.end(), summary.first_pose.warnings.begin(), summary.first_pose.warnings.end());
  {
    OutputTransaction transaction;
    WriteResults(request, in, finder, summary, folder.staging());
    transaction.Commit();
  }
  folder.Commit();
  return summary;
}

}  // namespace legtrack
