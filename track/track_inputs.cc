#include "track/track_inputs.h"

#include <algorithm>
#include <cmath>

#include "capture/session_io.h"
#include "core/csv.h"
#include "core/error.h"
#include "core/rig_io.h"
#include "core/text.h"
#include "model/model_io.h"
#include "model/motion_io.h"
#include "prior/prior_file.h"
#include "track/motion_compare.h"
#include "track/track_stage.h"

namespace legtrack {
namespace {

constexpr double kRadToDeg = 180.0 / M_PI;

bool ParseInt(const std::string& text, int* value) {
  if (text.empty()) return false;
  size_t used = 0;
  try {
    *value = std::stoi(text, &used);
  } catch (...) {
    return false;
  }
  return used == text.size();
}

// The index of the time nearest `t` and its distance (s).
int NearestTime(const std::vector<double>& times, double t, double* distance) {
  int row = 0;
  *distance = 1e300;
  for (size_t i = 0; i < times.size(); ++i) {
    const double d = std::abs(times[i] - t);
    if (d < *distance) *distance = d, row = static_cast<int>(i);
  }
  return row;
}

// The tracked cameras: the request's names (or every session camera), each in the session and the rig.
void SelectCameras(const std::filesystem::path& session, const std::filesystem::path& rig,
                   const std::vector<std::string>& cameras, const Rig& full_rig, TrackInputs* in) {
  const SessionConfig& config = in->session->config();
  for (const std::string& w : CheckSessionCameras(config, full_rig, rig.string())) in->warnings.push_back(w);
  std::vector<std::string> names = cameras;
  if (names.empty()) {
    for (const SessionCamera& c : config.cameras) names.push_back(c.name);
  }
  for (const std::string& name : names) {
    const int s = in->session->CameraIndex(name);
    if (s < 0) {
      ThrowInputError("--cameras " + name, "the session " + session.string() + " has no camera '" + name + "'",
                      "Its cameras: " + Join(full_rig.CameraNames()));
    }
    const Camera* camera = full_rig.Find(name);
    if (camera == nullptr) {
      ThrowInputError(rig.string(), "has no camera '" + name + "' (the session has it)",
                      "Its cameras: " + Join(full_rig.CameraNames()) + "; calibrate it or leave it out with --cameras");
    }
    if (std::find(in->camera_names.begin(), in->camera_names.end(), name) != in->camera_names.end()) {
      ThrowInputError("--cameras", "names '" + name + "' twice", "Name each camera once");
    }
    in->camera_names.push_back(name);
    in->session_camera.push_back(s);
    in->rig.cameras.push_back(*camera);
  }
  in->rig.world = full_rig.world;
}

}  // namespace

void CheckImageSizes(const TrackInputs& in) {
  SessionFrameLoader loader(*in.session, ColorMode::kBgr, &in.rig);
  for (size_t c = 0; c < in.camera_names.size(); ++c) {
    const CameraFrames& frames = in.session->camera(in.camera_names[c]);
    if (frames.present.empty()) continue;
    ImageU8 image;
    loader.LoadInto(in.camera_names[c], frames.present.front(), &image);
  }
}

namespace {

void SelectTicks(const TrackRequest& request, TrackInputs* in) {
  const std::vector<MatchedFrame>& matches = in->session->matches();
  if (matches.empty()) {
    ThrowInputError(request.session.string(), "the session has no frames",
                    "Check session.yaml's frame_pattern and the camera folders");
  }
  int first = matches.front().tick, last = matches.back().tick;
  ParseFrameRange(request.frames, "--frames", &first, &last);
  first = std::max(first, matches.front().tick);
  last = std::min(last, matches.back().tick);
  bool any = false;
  size_t m = 0;
  for (int tick = first; tick <= last; ++tick) {
    while (m < matches.size() && matches[m].tick < tick) ++m;
    int index = -1;
    if (m < matches.size() && matches[m].tick == tick) {
      for (int s : in->session_camera) {
        if (matches[m].frames[s] >= 0) index = static_cast<int>(m);
      }
    }
    any = any || index >= 0;
    in->ticks.push_back(tick);
    in->match_index.push_back(index);
  }
  if (!any) {
    ThrowInputError("--frames " + request.frames, "no frame of the tracked cameras lies in that range",
                    "The session has frames " + std::to_string(matches.front().tick) + ".." +
                        std::to_string(matches.back().tick));
  }
}

void ReadModelAndPrior(const TrackRequest& request, TrackInputs* in) {
  in->model.emplace(ReadSubjectModelWithMesh(request.model));
  if (!request.tracker.use_prior) return;
  if (request.prior.empty()) {
    ThrowInputError("--prior", "no prior given", "Give a prior YAML (legtrack-convert or legtrack-prior), or --no-prior");
  }
  // LoadPrior names the file and the key for joints outside the model's 12 (kJointNames).
  in->prior.emplace(MakeParzenPrior(LoadPrior(request.prior)));
}

// The row of an angles CSV for the first tracked frame (or the request's init_frame / init_time).
void InitialPoseFromCsv(const TrackRequest& request, int first_tick, TrackInputs* in) {
  const Motion motion = ReadMotionCsv(request.init);
  int row = -1;
  if (request.init_frame >= 0) {
    row = request.init_frame - motion.first_frame;
    if (row < 0 || row >= static_cast<int>(motion.NumFrames())) {
      ThrowInputError("--init-frame " + std::to_string(request.init_frame),
                      request.init.string() + " holds frames " + std::to_string(motion.first_frame) + ".." +
                          std::to_string(motion.first_frame + static_cast<int>(motion.NumFrames()) - 1));
    }
  } else if (request.init_time >= 0.0) {
    double best = 0.0;
    row = NearestTime(motion.times, request.init_time, &best);
    if (best > 0.5 / motion.sample_rate) {
      ThrowInputError("--init-time " + FormatDouble(request.init_time), "no row of " + request.init.string() +
                                                                            " lies within half a frame of it");
    }
  } else {
    row = first_tick - motion.first_frame;
    if (row < 0 || row >= static_cast<int>(motion.NumFrames())) row = 0;
  }
  in->initial_pose = motion.poses[row];
  in->initial_pose_source = request.init.string() + " frame " + std::to_string(motion.first_frame + row);
}

// The row of an OpenSim .mot / .sto (legtrack's own or a foreign IK's, read as the evaluation reads
// references): by init_frame (row index from 0), init_time, or the time of the first tracked frame.
void InitialPoseFromMot(const TrackRequest& request, double first_time, TrackInputs* in) {
  const ComparedMotion motion = ReadComparedMotion(request.init);
  if (!motion.HasPelvis()) {
    ThrowInputError(request.init.string(), "has no pelvis columns (pelvis_tilt/list/rotation/tx/ty/tz)",
                    "The first pose needs the pelvis: give a .mot with it, an angles CSV or a pose YAML");
  }
  int row = 0;
  if (request.init_frame >= 0) {
    row = request.init_frame;
    if (row >= static_cast<int>(motion.NumFrames())) {
      ThrowInputError("--init-frame " + std::to_string(row), request.init.string() + " has " +
                                                                  CountOf(motion.NumFrames(), "row"));
    }
  } else {
    double distance = 0.0;
    row = NearestTime(motion.times, request.init_time >= 0.0 ? request.init_time : first_time, &distance);
  }
  in->initial_pose.world_from_pelvis = motion.world_from_pelvis[row];
  in->initial_pose.angles = motion.angles[row];
  std::vector<std::string> missing;
  for (int j = 0; j < kNumJoints; ++j) {
    if (!motion.present[j]) missing.emplace_back(kJointNames[j]);
  }
  if (!missing.empty()) {
    in->initial_pose.angles = in->model->ClampToLimits(in->initial_pose.angles);
    in->warnings.push_back(request.init.string() + " has no " + Join(missing) + ": the first pose starts them at 0");
  }
  in->initial_pose_source = request.init.string() + " row " + std::to_string(row) + " (time " +
                            FormatDouble(motion.times[row]) + " s)";
}

void CheckInitialPose(const TrackRequest& request, const TrackInputs& in) {
  const auto& limits = in.model->joint_limits();
  for (int j = 0; j < kNumJoints; ++j) {
    const double a = in.initial_pose.angles(j);
    if (a < limits[j].lower - 1e-9 || a > limits[j].upper + 1e-9) {
      ThrowInputError(in.initial_pose_source,
                      std::string(kJointNames[j]) + " = " + FormatDouble(a * kRadToDeg) +
                          " degrees is outside the model's limits [" + FormatDouble(limits[j].lower * kRadToDeg) +
                          ", " + FormatDouble(limits[j].upper * kRadToDeg) + "] (" + request.model.string() + ")",
                      "Give a first pose inside the joint limits (or widen the limits in the model file)");
    }
  }
}

}  // namespace

MatchedFrame TrackInputs::Match(size_t k) const {
  if (match_index[k] >= 0) return session->matches()[match_index[k]];
  MatchedFrame none;
  none.tick = ticks[k];
  const SessionConfig& config = session->config();
  none.time = config.start_time + (ticks[k] - config.first_frame) / config.frame_rate;
  return none;
}

void ParseFrameRange(const std::string& text, const std::string& where, int* first, int* last) {
  if (text.empty()) return;
  const size_t colon = text.find(':');
  auto bad = [&] {
    ThrowInputError(where + " " + text, "is not a frame range", "Write A:B (inclusive session frame numbers), A: or :B");
  };
  if (colon == std::string::npos) bad();
  const std::string a = text.substr(0, colon), b = text.substr(colon + 1);
  int value = 0;
  if (!a.empty()) {
    if (!ParseInt(a, &value) || value < 0) bad();
    *first = value;
  }
  if (!b.empty()) {
    if (!ParseInt(b, &value) || value < 0) bad();
    *last = value;
  }
  if (*last < *first) ThrowInputError(where + " " + text, "ends before it starts", "Write A:B with A <= B");
}

LegModel ReadSubjectModelWithMesh(const std::filesystem::path& path) {
  LegModel model = ReadLegModel(path);
  if (model.num_triangles() == 0) {
    ThrowInputError(path.string(), "the subject model has no surface mesh",
                    "The tracker matches the model's silhouette: give a model with its mesh (legtrack-model, "
                    "or simulate's truth/subject.yaml)");
  }
  return model;
}

void OpenSessionCameras(const std::filesystem::path& session, const std::filesystem::path& rig,
                        const std::vector<std::string>& cameras, TrackInputs* in) {
  const Rig full_rig = ReadRig(rig);
  in->session = std::make_unique<ImageSession>(OpenImageSession(session));
  for (const std::string& w : in->session->summary().warnings) in->warnings.push_back(w);
  SelectCameras(session, rig, cameras, full_rig, in);
}

TrackInputs ReadTrackInputs(const TrackRequest& request) {
  request.Validate();
  TrackInputs in;
  OpenSessionCameras(request.session, request.rig, request.cameras, &in);
  SelectTicks(request, &in);
  CheckImageSizes(in);
  ReadModelAndPrior(request, &in);
  const int first_tick = in.ticks.front();
  const std::string ext = request.init.extension().string();
  if (ext == ".mot" || ext == ".sto") {
    InitialPoseFromMot(request, in.Match(0).time, &in);
  } else if (ext == ".yaml" || ext == ".yml") {
    const PoseFile pose = ReadPoseYaml(request.init);
    in.initial_pose = pose.pose;
    in.initial_pose_source = request.init.string();
  } else {
    InitialPoseFromCsv(request, first_tick, &in);
  }
  CheckInitialPose(request, in);
  return in;
}

}  // namespace legtrack
