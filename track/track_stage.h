// The track stage (legtrack-track): a session's frames tracked with the subject model, the rig and
// the prior (track/tracker.h), written as DESIGN.md's "Tracking results".
//
// Output folder (written whole or not at all: "<out>.partial" renamed at the end):
//   angles.csv, angles.mot     the tracked motion (model/motion_io.h), one row per tracked frame
//   diagnostics.csv            per frame: rounds, solver iterations, correspondences and outliers per
//                              camera, confidence per camera and overall, segmentation energy and its
//                              ratio to the camera's running level, distrusted cameras, prior weight
//                              and pull, cameras used, lost / swap / swap-corrected flags, seconds per
//                              stage (track/tracker.h says what each flag means)
//   overlays/<camera>/<frame>.png  every overlay_every-th frame: the image with the projected model's
//                              contour (green), the extracted contour (magenta) and a strip below with
//                              the confidence and counts
//   overlays/<camera>.mp4      every frame's overlay as a video (OpenCV VideoWriter, mp4v)
//   warnings.txt               what was left out and why (cameras without a frame or usable contour,
//                              distrusted cameras, lost frames, suspected and corrected leg swaps),
//                              one line each
//   track.yaml                 the resolved request and options, the program version and a summary
//
// Every input is read and checked before the first frame: the rig and the session's cameras, every
// camera's first image against its rig size, the model (with a mesh), the prior (its joints among the
// model's), the initial pose (inside the joint limits), the frame range (at least one frame).
//
// Resume: each tracked frame is appended to "<out>.partial/journal.csv" (flushed); a run with
// `resume` on an interrupted run's staging folder reloads the frames it holds, restarts from the last
// one (pose, velocity and the cameras' running energy levels) and goes on. Its videos then hold the frames tracked after resuming.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "core/progress.h"
#include "track/tracker.h"

namespace legtrack {

class OptionVisitor;

struct TrackRequest {
  std::filesystem::path session;  // session folder (session.yaml)
  std::filesystem::path rig;      // rig.yaml
  std::filesystem::path model;    // subject model YAML (with its mesh)
  std::filesystem::path prior;    // prior YAML; empty only with tracker.use_prior off
  // The first frame's pose: an angles CSV (the row of the first tracked frame, else init_frame /
  // init_time, else the first row), an OpenSim .mot / .sto with the pelvis (legtrack-convert's, or
  // another IK's: the row nearest the first tracked frame's time, else init_frame as a row index /
  // init_time; joints it lacks start at 0, with a warning) or a pose YAML (model/motion_io.h
  // ReadPoseYaml).
  std::filesystem::path init;
  int init_frame = -1;       // angles CSV row by frame number (-1: the first tracked frame's, if present)
  double init_time = -1.0;   // ... or by time, seconds (< 0: unused)
  std::filesystem::path out;  // output folder
  // Session frames "A:B" (inclusive, session frame numbers), "A:" or ":B"; empty: all.
  std::string frames;
  std::vector<std::string> cameras;  // names; empty: every session camera
  bool overwrite = false;    // replace an earlier run's output folder
  bool resume = false;       // continue an interrupted run (see the file comment)
  // Stop after tracking this many frames in this run and leave the run resumable, as an interrupted
  // one (0: to the end). Tracks a long session in parts.
  int stop_after = 0;
  int overlay_every = 10;    // overlay pictures every N-th frame (0: none)
  bool overlay_video = true; // one overlay video per camera
  TrackerOptions tracker;
  ProgressOptions progress;
  void Validate() const;
};
void VisitFields(TrackRequest& request, OptionVisitor& visit);

struct TrackSummary {
  int frames = 0;            // tracked (including resumed ones)
  int resumed_frames = 0;    // taken over from an interrupted run
  bool stopped = false;      // stopped by stop_after: nothing written but the resumable staging folder
  int lost_frames = 0;
  int swap_frames = 0;       // flagged as swapped (corrected or not)
  int swap_corrections = 0;  // of those, tracked again from the exchanged legs and that kept
  int settled_frames = 0;
  double mean_confidence = 0.0;
  double seconds = 0.0;      // wall time of this run's tracking
  double frames_per_second = 0.0;
  FrameTiming mean_timing;   // per frame, this run's frames
  std::vector<std::string> warnings;
  std::filesystem::path out;
  std::string BriefReport() const;
};

// Runs the stage (file comment). InputError for any bad input, before anything is written.
TrackSummary RunTrack(const TrackRequest& request);

}  // namespace legtrack
