// The prior-constrained multi-view leg tracker, frame by frame (sections 2 and 3 of the paper). Per
// frame, starting from the previous frame's pose (optionally extrapolated at constant velocity):
//
//   repeat (the alternation of contour evolution and pose update, until both settle):
//     per camera, in parallel (core/parallel.h):
//       draw the posed model (track/model_view.h): silhouette, ROI, occluding contour points
//       Phi0 = signed distance of the silhouette; evolve the view's Phi by eq. (6) toward it
//         (track/segmentation.h), starting in the frame's first round from Phi0
//       match the model contour to Phi's zero level along the normals (track/contour_matching.h)
//     solve the pose from every camera's correspondences and the prior rows (track/pose_solver.h)
//   until the pose changed by less than settle_angle / settle_translation, or max_rounds.
//
// Stopping rules, stated: a round whose pose update is below settle_angle (largest joint or pelvis
// rotation change, rad) and settle_translation (pelvis, m) ends the frame ("settled"); otherwise the
// frame ends after max_rounds rounds ("not settled", counted in the diagnostics). The segmentation
// runs SegmentationOptions::iterations steps per round, so Phi settles with the pose.
//
// A camera without an image this frame, or whose view gives fewer than min_matches correspondences,
// is left out of the frame's solve and named in the frame's result; the run goes on.
//
// Confidence (per camera and overall): the share of the model's contour points matched within
// MatchingOptions::fit_tolerance at the final pose, at an edge the image supports (the segmentation's
// data term says object inside and background outside; the contour alone proves nothing, since the
// shape term pulls it to the model); overall over the cameras used. Loss of track: a frame whose overall confidence
// is below lost_confidence (or with no usable camera) is flagged as lost. Left/right swap: each frame
// the pose and the pose with the two legs' angles exchanged are scored by their edge support (the
// share of their model contour points whose edge the image's data term supports, at the model's own
// contour: Phi follows the current pose, so only the image can tell the two apart); a swapped pose
// supported clearly better (swap_margin) is flagged. That check alone misses a swap the pelvis has
// made up for (started with the legs exchanged, the tracker turns and tilts the pelvis until the
// wrong legs fit as well as they can, and the same pelvis with the legs exchanged back fits worse
// still), so the frame is also tracked again from the prediction with the legs exchanged, and (with
// correct_swap; else flagged only) the better supported result kept (the re-tracked one only when
// better by swap_margin, unless the first check flagged the frame): in the first frame after Reset, every swap_recheck_every frames,
// in a flagged frame, and in a frame whose edge support falls below swap_support_drop of its running
// level (the mean over the last energy_window frames; at most every energy_window / 2 frames, so that
// a lost track does not double every frame's work).
//
// Which cameras to distrust: a camera with an image is distrusted in a frame when it was left out of
// the solve, or when its segmentation energy per band pixel (SegmentationSummary: data + length +
// shape, negative where the contour separates object from background) is less than energy_drop of
// its running level, the mean over its trusted frames (the first energy_window of them, then an
// exponential average over energy_window frames). A contour on the person keeps its level; one that
// slid onto the background, or whose inside the image no longer tells from its outside, loses most
// of it. The level is checked from energy_window / 2 trusted frames on. A frame with at least
// lost_cameras distrusted cameras (or all of its cameras with an image, when fewer) is lost too.
//
// Memory: every buffer is sized by the first frames; tracking a frame then allocates the frame
// result's per-camera vector and a few times more (tests/track/tracker_allocation_test.cc counts
// them: 4-6 per frame; OpenCV calls in the loop allocate per call, so the segmentation uses none).
#pragma once

#include <memory>
#include <span>
#include <string>
#include <vector>

#include "core/image.h"
#include "core/joints.h"
#include "core/rig.h"
#include "model/leg_model.h"
#include "track/contour_matching.h"
#include "track/model_view.h"
#include "track/pose_solver.h"
#include "track/segmentation.h"

namespace legtrack {

class OptionVisitor;
class ParzenPrior;

struct TrackerOptions {
  SegmentationOptions segmentation;
  ModelViewOptions model_view;
  MatchingOptions matching;
  PoseSolverOptions solver;
  // Use the prior's rows (false: the paper's failure case, image rows only).
  bool use_prior = true;
  // Start each frame from the last pose extrapolated at constant velocity (false: from the last pose).
  bool constant_velocity = true;
  // Alternations of segmentation and pose update per frame (>= 1), and the settle thresholds.
  int max_rounds = 6;
  double settle_angle = 0.002;        // rad
  double settle_translation = 0.0005;  // m
  // A camera with fewer correspondences than this is left out of the frame (>= 1).
  int min_matches = 30;
  // Image support of a match: the segmentation's data term clamp(log p1/p2) must exceed
  // support_threshold support_offset px inside the matched edge and fall below -support_threshold as
  // far outside (> 0, px > 0). The offset and the confidence's MatchingOptions::fit_tolerance are px
  // at 480 image rows: images with more rows scale both by rows / 480 (at 1080x1920 the unscaled
  // 2 px left every camera of the real footage unsupported; scaled, all four are used). A camera whose matches the image supports less than min_support of the
  // time is left out of the frame: its contour is the shape term's, not the image's (for example
  // when the person is not in that camera's image). In [0, 1].
  double support_threshold = 0.5;
  double support_offset = 2.0;
  double min_support = 0.3;
  // Overall confidence below this flags the frame as lost, in [0, 1].
  double lost_confidence = 0.3;
  // Check for swapped legs every frame; a swapped pose whose edge support is higher by swap_margin
  // is flagged (not applied).
  bool check_swap = true;
  double swap_margin = 0.1;
  // Keep the re-tracked result from the legs exchanged when the image supports it better (the header
  // says which frames are re-tracked). false: flag only.
  bool correct_swap = true;
  // Frames between two such re-tracks (>= 0; 0: only in the frames the header names), and the drop
  // of the edge support below its running level that asks for one (in [0, 1]).
  int swap_recheck_every = 30;
  double swap_support_drop = 0.8;
  // A camera whose energy per band pixel is less than this share of its running level is distrusted
  // (in [0, 1); 0: the energy check is off). Default 0.5: on the 300-frame boxes50 session without the
  // prior it finds the loss at frame 90 (the knee first more than 15 deg off at 82, the confidence
  // alone at 119) and flags no frame of the runs with the prior (docs/VALIDATION.md).
  double energy_drop = 0.5;
  // Frames in the running level (>= 2; see the header).
  int energy_window = 10;
  // A frame with at least this many distrusted cameras is lost (>= 1; all of them when fewer have an
  // image). Default 2 of the 4: one camera may lose the person (occluded, out of view) and the others
  // carry the frame.
  int lost_cameras = 2;
  // The solver's pelvis rows (track/pose_solver.h, with the prior) hold the pelvis level: tilt and
  // list 0, the population's mean (the converted walking trials of the shared recordings: mean tilt
  // -0.6 to 2.5 deg, list -2.5 to 0.1). false: at the first pose's tilt and list, which is only as
  // good as that pose (a walk's first frame is up to 2 deg from its mean tilt).
  bool pelvis_level = true;
  // Threads over the cameras (0: core/parallel.h DefaultThreadCount()).
  int num_threads = 0;
  void Validate() const;
};
void VisitFields(TrackerOptions& options, OptionVisitor& visit);

// What happened in one camera in one frame.
struct CameraFrameResult {
  bool has_image = false;
  bool used = false;           // contributed to the final solve
  MatchingSummary matching;    // of the last round
  double confidence = 0.0;     // at the final pose (see the header)
  double segmentation_energy = 0.0;
  double segmentation_update = 0.0;  // mean |dPhi| per step of the last round, px
  int band_pixels = 0;               // of the last round's segmentation
  // The energy per band pixel over the camera's running level before this frame (the header; 1 until
  // the level is checked).
  double energy_ratio = 1.0;
  bool distrusted = false;     // left out, or its energy well below its level (the header)
  std::string note;            // why it was left out or is distrusted, empty otherwise
};

struct FrameTiming {  // seconds, summed over the frame's rounds (wall time of the parallel parts)
  double render = 0.0, segmentation = 0.0, matching = 0.0, solve = 0.0, total = 0.0;
};

struct FrameResult {
  LegPose pose;
  int rounds = 0;
  bool settled = false;
  int solver_iterations = 0;
  int correspondences = 0;
  int cameras_used = 0;
  double confidence = 0.0;  // over the cameras used, at the final pose
  bool lost = false;
  int distrusted_cameras = 0;      // of those with an image (the header)
  bool swap_suspected = false;
  bool swap_rechecked = false;     // the frame was tracked again from the legs exchanged (the header)
  bool swap_corrected = false;     // ... and that result kept
  double edge_support = 0.0;       // the pose's edge support (see the header), over cameras with an image
  double swap_edge_support = 0.0;  // the same for the legs exchanged (when checked)
  PoseSolveSummary solve;        // of the last round
  std::vector<CameraFrameResult> cameras;  // rig order
  FrameTiming timing;
};

class Tracker {
 public:
  // `rig`: the cameras to track with (their order is the images' order). `prior` may be null
  // (then use_prior must be false). The model, rig and prior must outlive the tracker.
  // InputError for bad options or a prior-less tracker asked to use a prior.
  Tracker(const LegModel& model, const Rig& rig, const ParzenPrior* prior, const TrackerOptions& options);
  ~Tracker();

  // Starts a sequence at `pose` (no velocity) and sets the pelvis reference from it.
  void Reset(const LegPose& pose);
  // The pose whose pelvis tilt and list the solver's pelvis rows hold (track/pose_solver.h), unless
  // options.pelvis_level (then level, whatever the pose).
  void SetPelvisReference(const LegPose& pose);
  // Goes on after the frames `previous` and `last` (their difference is the velocity).
  void Continue(const LegPose& previous, const LegPose& last);
  // The state the failure checks carry from frame to frame (the running levels, the frames since the
  // last swap re-track), as numbers with their names, so that a run stopped after a frame resumes
  // exactly as if it had gone on: after Continue, RestoreCheckState(the CheckState() after that
  // frame). Reset clears it. InputError for a state of another size.
  std::vector<double> CheckState() const;
  std::vector<std::string> CheckStateNames() const;
  void RestoreCheckState(std::span<const double> state);
  // Tracks one frame. images[c] is camera c's image (the camera's size, 1 or 3 channels) or null
  // when the camera has none this frame.
  FrameResult Track(std::span<const ImageU8* const> images);

  // Per camera, after Track: the last model view and Phi (overlays).
  const ModelView& view(int camera) const;
  const ImageF& phi(int camera) const;
  const std::vector<Eigen::Vector2d>& matched_pixels(int camera) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The pose with the right and left legs' joint angles exchanged (same pelvis).
LegPose SwapLegs(const LegPose& pose);

}  // namespace legtrack
