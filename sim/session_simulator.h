// Whole synthetic lab sessions (legtrack-simulate): everything the other stages read, with the
// ground truth beside it.
//
// Session folder (DESIGN.md contracts; frame files named by session.yaml's pattern, {frame:06d}.png):
//
//   scenario.yaml                 the resolved scenario and the program version (ScenarioToYaml)
//   simulation.yaml               what was written: counts, dropped frames, warnings, file encodings
//   session.yaml                  frame rate, pattern, num_frames, per-camera time offsets and dropped frames
//   rig.yaml                      the ground-truth rig (world frame: floor, z up)
//   preview.png                   contact sheet: the middle frame of every camera (disturbed), tiled
//   <camera>/<frame>.png          the images: 8-bit RGB PNG (lossless), disturbances applied
//   truth/subject.yaml + .ply     the subject's leg model (model/model_io.h), finer than the template
//   truth/angles.csv, angles.mot  the true motion at the session ticks (model/motion_io.h)
//   truth/segments.yaml           segment id -> name table of the id buffers (leg model first)
//   truth/scan.ply                surface scan of the subject standing (sim/scan.h)
//   truth/<camera>/<frame>_leg_mask.png   8-bit, 255 where the pixel centre sees the leg model
//   truth/<camera>/<frame>_body_mask.png  8-bit, 255 where it sees any of the subject (legs, trunk, arms)
//   truth/<camera>/<frame>_triangle_id.png 16-bit, SubjectBody triangle id + 1 (0: background); ids
//                                 below the subject model's triangle count are its triangles
//   truth/<camera>/<frame>_segment_id.png  16-bit, segment id + 1 (0: background); names in segments.yaml
//   markers/static.trc            static trial, standing, markers.static_duration s (sim/markers.h)
//   markers/motion.trc            the session's motion at markers.frame_rate, same clock as the images
//                                 (marker time 0 = session time 0)
//   calibration/cube.yaml + cube_<face>.png   the calibration cube (calib/ target YAML and face sheets)
//   calibration/cube_poses.yaml   world_from_cube of every calibration view (the last lies on the floor)
//   calibration/<camera>/view_<k, 3 digits>.png  8-bit gray image of cube pose k from that camera
//                                 (render/textured_scene.h: exact area sampling through the distorted
//                                 camera, a checkered floor, sensor noise of disturbances.sensor_noise)
//
// Time: camera c's frame i was exposed at i / frame_rate + time_offset_c (session.yaml), and shows the
// motion at that time (interpolated, sim/body.h PoseAtTime), so offsets are real, not labels. Dropped
// frames are rendered for nothing: their files are absent, as session.yaml says.
//
// Atomicity: everything is validated (scenario, rig, motion file, camera names, the output folder)
// before anything is written; the session is written into "<out>.partial"
// (core/output_transaction.h StagedOutputFolder) and renamed to <out> when complete, so a failure
// never leaves a half-written session under the asked name (the partial folder is removed). An
// existing <out> is replaced only with SimulateRunOptions::overwrite and only when it is a session
// this program wrote (its .legtrack-output marker, or a session of an earlier version:
// simulation.yaml and only the simulator's files); a folder holding a user's files, or a file, is
// never deleted.
//
// Threads and determinism: frames x cameras are rendered by num_threads workers; each view's random
// draws come from generators seeded by (random_seed, camera, frame), so the files are byte-identical
// whatever the thread count and order.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "capture/session.h"
#include "core/image.h"
#include "core/progress.h"
#include "core/rig.h"
#include "model/kinematics.h"
#include "model/leg_model.h"
#include "model/motion.h"
#include "sim/body.h"
#include "sim/disturbances.h"
#include "sim/lab_scene.h"
#include "sim/scenario.h"

namespace legtrack {

// The most views (frames x cameras) a session renders.
inline constexpr double kMaxSessionViews = 1e6;

// A resolved scenario ready to render: rig, subject, motion, offsets, drops and backgrounds. No file is
// written. Thread-safe for RenderView with one Workspace per thread.
class SessionScene {
 public:
  // Resolves and validates everything. InputError for: a scenario that fails Validate, an unreadable
  // rig or motion file (e.g. an angles CSV missing joint columns: ReadMotionCsv names them), a camera
  // named in timing or dropout that the rig lacks (naming it and listing the rig's), a subject mesh
  // with more triangles than 16-bit ids hold, more than kMaxSessionViews views (saying what they would
  // cost). Cameras that see nothing of the subject are warnings().
  // Renders the lab background of every camera (num_threads in parallel).
  explicit SessionScene(const ScenarioOptions& scenario);
  ~SessionScene();

  // The scenario with the rig's names filled in (dropout "@first" resolved).
  const ScenarioOptions& scenario() const { return scenario_; }
  const Rig& rig() const { return rig_; }
  const LegModel& subject() const { return *subject_; }
  const SubjectBody& body() const { return *body_; }
  // The motion on its own clock (generated or read), and the time on that clock of session time 0.
  const Motion& motion() const { return motion_; }
  double motion_time_zero() const { return motion_time_zero_; }
  // The true motion at the session ticks (frame f at f / frame_rate), as truth/angles.csv holds it.
  Motion TruthMotion() const;
  // session.yaml's content: offsets and dropped frames.
  const SessionConfig& session() const { return session_; }
  bool IsDropped(int camera, int frame) const;
  // Global lighting factor at session time t (ScenarioOptions::scene).
  double LightingGain(double t) const;
  // Human-readable problems that do not stop the simulation (cameras that see nothing of the subject,
  // a motion file shorter than the session).
  const std::vector<std::string>& warnings() const { return warnings_; }
  int num_threads() const { return num_threads_; }

  struct Workspace;
  std::unique_ptr<Workspace> NewWorkspace() const;
  // Renders camera `camera` (rig index) at session frame `frame`: the clean view (with masks and ids)
  // and the disturbed 8-bit BGR image.
  void RenderView(int camera, int frame, Workspace* workspace, RenderedView* view, ImageU8* disturbed,
                  DisturbanceReport* report) const;

 private:
  ScenarioOptions scenario_;
  Rig rig_;
  std::unique_ptr<LegModel> subject_;
  std::unique_ptr<SubjectBody> body_;
  Motion motion_;
  double motion_time_zero_ = 0.0;
  SessionConfig session_;
  std::vector<std::vector<uint8_t>> dropped_;  // [camera][frame]
  std::vector<ImageF> backgrounds_;
  std::vector<std::string> warnings_;
  double lighting_phase_ = 0.0;
  int num_threads_ = 1;
};

// Per-thread buffers of SessionScene::RenderView.
struct SessionScene::Workspace {
  Workspace(const SubjectBody& body, int supersample) : state(body.model()), renderer(body, supersample) {}
  LegState state;
  ViewRenderer renderer;
  std::vector<Eigen::Vector3d> vertices;
  ImageU8 person_mask;
};

struct SimulateRunOptions {
  // Replace an existing session folder this program wrote (otherwise that is an InputError). A folder
  // holding anything else, or a file, is an InputError either way.
  bool overwrite = false;
  ProgressOptions progress;
};

struct SimulationSummary {
  std::filesystem::path folder;
  int num_frames = 0;
  int num_cameras = 0;
  int images_written = 0;
  int dropped_frames = 0;
  std::vector<std::string> warnings;
  double seconds = 0.0;            // wall time of the rendering (not written to the session)
  double views_per_second = 0.0;   // rendered views (camera frames) per second

  std::string BriefReport() const;
};

// Writes the session of `scenario` into `out_dir` (layout in the file comment).
SimulationSummary SimulateSession(const ScenarioOptions& scenario, const std::filesystem::path& out_dir,
                                  const SimulateRunOptions& run = {});

}  // namespace legtrack
