// The track stage's inputs, read and checked together before any frame is tracked
// (track/track_stage.h): rig, session, cameras, model, prior, frame range and initial pose.
#pragma once

#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "capture/session.h"
#include "core/rig.h"
#include "model/leg_model.h"
#include "prior/parzen_prior.h"

namespace legtrack {

struct TrackRequest;

struct TrackInputs {
  Rig rig;                           // the tracked cameras only, in session order
  std::vector<std::string> camera_names;
  std::unique_ptr<ImageSession> session;
  std::vector<int> session_camera;   // per tracked camera: its index in the session's cameras
  std::optional<LegModel> model;
  std::optional<ParzenPrior> prior;  // absent without the prior
  LegPose initial_pose;
  std::string initial_pose_source;   // "angles.csv frame 12", for the summary
  std::vector<int> ticks;            // session frame numbers to track, consecutive
  std::vector<int> match_index;      // per tick: its index in session->matches(), -1 when no camera has it
  // The matched frame of ticks[k]; a tick no camera has gives frames empty (and its clock time).
  MatchedFrame Match(size_t k) const;
  std::vector<std::string> warnings; // found while reading (rig cameras the session lacks, ...)
};

// Reads and checks every input of `request` (InputError naming the file and what to do).
TrackInputs ReadTrackInputs(const TrackRequest& request);

// The steps of ReadTrackInputs that another stage reading a session with a rig shares (legtrack-fit):
// the rig and the session opened into *in, the cameras selected (`cameras`: names; empty: every
// session camera), each in the session and the rig (InputError naming the camera and the file);
// every selected camera's first image checked against its rig size; the subject model read with its
// mesh (InputError when it has none).
void OpenSessionCameras(const std::filesystem::path& session, const std::filesystem::path& rig,
                        const std::vector<std::string>& cameras, TrackInputs* in);
void CheckImageSizes(const TrackInputs& in);
LegModel ReadSubjectModelWithMesh(const std::filesystem::path& path);

// "A:B" (inclusive), "A:", ":B" or "" into [first, last] session frame numbers (InputError naming
// `where` otherwise). Missing ends stay at the given defaults.
void ParseFrameRange(const std::string& text, const std::string& where, int* first, int* last);

}  // namespace legtrack
