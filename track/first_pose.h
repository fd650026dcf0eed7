// The first pose of a session, found from one frame's images with no pose given, so that tracking
// can start from the images alone. Three steps, each scored on the images only (the method, its
// figures and why these choices: docs/METHODS.md#track-the-first-pose-trackfirst_poseh-trackregion_scoreh):
//
//   1. Where the person stands: candidate pelvis positions on a floor grid over the part of the
//      floor every camera sees (the rig's floor frame: world z up, metres), each scored by how much
//      the box a standing person of the model's size would cover in every camera (the projected
//      vertical cylinder from the floor to the hips) stands out from the pixels beside and below
//      it (track/region_score.h: colour histograms from summed-area tables, constant time per
//      box), plus detector_weight times how well the box a standing person of that size would fill
//      agrees with the people OpenCV's HOG detector finds in each camera (track/person_detector.h;
//      the mean over the cameras with a detection of the best box's IoU); the best grid point is
//      refined on a finer grid around it.
//   2. Which way the person faces and how the legs are placed: the posture's templates (standing:
//      the zero pose; walking: the normative gait at several phases of the cycle, both legs forward
//      among them) at `headings` orientations about the vertical (both facing directions), each
//      put on the floor at that position (its lowest foot point at z = 0), drawn in every camera
//      (track/model_view.h) and scored by the same two-region score of its silhouette against the
//      rest of its region of interest.
//   3. The silhouette fit: the best `refine_candidates` of them, each run through the tracker's own
//      rounds on that frame (track/tracker.h: draw, segment, match, solve; `refine_passes` times),
//      with or without the prior as the tracker is configured; the one whose model contour the
//      image supports best (the mean of the cameras' confidence) is the first pose.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "core/image.h"
#include "core/joints.h"
#include "core/rig.h"
#include "model/leg_model.h"
#include "track/person_detector.h"
#include "track/tracker.h"

namespace legtrack {

class OptionVisitor;
class ParzenPrior;

// The posture the subject holds in the frame searched (the templates tried).
enum class Posture {
  kStanding,  // "standing": upright, legs straight, feet together to a wide stance (standing_stances)
  kWalking,   // "walking": anywhere in the gait cycle
};
const char* PostureToString(Posture posture);
// InputError naming `where` and the valid names for another name.
Posture StringToPosture(const std::string& name, const std::string& where = "posture");

struct FirstPoseOptions {
  Posture posture = Posture::kWalking;
  // Floor grid of the position search, m (> 0), and the finer grid around its best point (> 0, at
  // most grid_step), searched over +-grid_step.
  double grid_step = 0.05;
  double fine_step = 0.01;
  // The search covers the square around the cameras' centroid (on the floor) reaching this far
  // beyond the camera farthest from it, m (>= 0); only points every camera sees count.
  double search_margin = 1.0;
  // Radius of the person's cylinder (m, > 0; 0: from the model's standing mesh, the mean of its
  // half width and half depth).
  double cylinder_radius = 0.0;
  // The person detector of the position search, and its weight against the contrast score (>= 0;
  // 0: contrast only). The IoU is in [0, 1], the contrast 0.02-0.3 where it finds a person: at 1 a
  // detection seen by two cameras decides the position, and without detections the contrast does.
  PersonDetectorOptions detector;
  double detector_weight = 1.0;
  // A camera's best box agrees with a floor point when its IoU with the point's person box is at
  // least this ([0, 1]); the detection score counts at a point only where at least two cameras'
  // boxes agree (one camera's box fixes a ray, not a point). Default 0.3.
  double detector_min_iou = 0.3;
  // Orientations about the vertical tried per full turn (>= 2: 12 = every 30 degrees).
  int headings = 12;
  // Phases of the gait cycle tried for walking (>= 1; 8 = every eighth of a stride).
  int walking_phases = 8;
  // Stance widths tried for standing (>= 1): both hips abducted by 0, 1, ..., standing_stances - 1
  // times `stance_step` (rad, in (0, 0.5]): feet together to a wide stance (the jumping jack's start,
  // legs spread 21 degrees each, which the feet-together template met turned by 60 degrees, the
  // spread legs taken for a stride). Defaults 3 and 0.2 (11.5 degrees: 0, 11.5, 23).
  int standing_stances = 3;
  double stance_step = 0.2;
  // Candidates (by the silhouette's region score) refined by the tracker (>= 1), and the tracker
  // calls per candidate (>= 1; each runs up to tracker.max_rounds rounds from the last result).
  int refine_candidates = 8;
  int refine_passes = 3;
  // The chosen candidate is then polished: further tracker calls from its refined pose (>= 0) until
  // one moves it by less than `polish_settle_translation` (m, > 0) and every angle and the pelvis's
  // rotation by less than `polish_settle_angle` (rad, > 0). In noise the candidates' short
  // refinement leaves the best one centimetres and degrees short (boxes50 at 640x480: 5.8 cm and 14
  // degrees after 3 calls, 0.4 cm and 2.9 degrees once polished, in 10 calls). Defaults 16, 2 mm,
  // 0.5 degrees (successive calls on noisy images move the subtalar angles by tenths of a degree).
  int polish_passes = 16;
  double polish_settle_translation = 0.002;
  double polish_settle_angle = 0.0087266462599716478;
  // After each tracker call, level the pelvis: its tilt and obliquity set to 0 (heading and origin
  // kept) and the hips turned so that both thighs stay where they were. The silhouette barely tells
  // the pelvis's tilt from both hips' flexion (docs/METHODS.md#track-the-first-pose-trackfirst_poseh-trackregion_scoreh: the same
  // score at the truth and 12 degrees of tilt), so the first pose takes the pelvis upright.
  bool level_pelvis = true;
  // The refinement's tracker: its defaults but max_rounds 10 (a start off by a few centimetres and
  // up to 15 degrees needs more rounds than a frame-to-frame step) and use_prior off (the stage
  // turns it on when given a prior).
  TrackerOptions tracker = DefaultTrackerOptions();
  // Threads over the candidates (0: core/parallel.h DefaultThreadCount()).
  int num_threads = 0;

  static TrackerOptions DefaultTrackerOptions();
  void Validate() const;
};
void VisitFields(FirstPoseOptions& options, OptionVisitor& visit);

// One candidate start tried (step 2), and what the tracker made of it when refined (step 3).
struct FirstPoseCandidate {
  std::string posture;             // "standing", "walking phase 0.375"
  double heading = 0.0;            // rad, about world z from +x
  LegPose start;                   // on the floor at the found position
  double region_score = 0.0;       // the silhouette's two-region score, mean over the cameras, [0, 1]
  bool refined = false;
  LegPose pose;                    // refined (else the start)
  double fit_score = 0.0;          // refined: mean over the cameras with an image of their confidence
  double edge_support = 0.0;       // refined: the tracker's edge support
};

// The found pose seen by one camera.
struct FirstPoseCamera {
  bool has_image = false;
  bool used = false;               // in the last solve
  double confidence = 0.0;         // the tracker's (track/tracker.h)
  double region_score = 0.0;       // the silhouette's two-region score
  double iou = 0.0;                // the model's silhouette against the segmentation's {Phi > 0}, in its ROI
  int people = 0;                  // boxes the person detector found in this camera
  double person_iou = 0.0;         // the best of them against the box of a person standing at floor_position
  std::string note;                // why it was left out, empty when used
};

struct FirstPoseSummary {
  LegPose pose;                    // the first pose
  int best = -1;                   // its index in candidates
  Eigen::Vector2d floor_position = Eigen::Vector2d::Zero();  // step 1's result (world x, y), m
  double floor_score = 0.0;        // its score, [0, 1]
  int floor_points = 0;            // grid points every camera sees
  std::vector<FirstPoseCandidate> candidates;
  std::vector<FirstPoseCamera> cameras;  // rig order
  double fit_score = 0.0;          // the best candidate's (after polishing)
  int polish_passes = 0;           // tracker calls the polish made
  bool polish_settled = false;     // its last call moved the pose less than the settle limits
  FrameResult refinement;          // the tracker's last call (from which the found pose is levelled)
  std::vector<std::string> warnings;
  std::string BriefReport() const;
};

class FirstPoseFinder {
 public:
  // `rig`: the cameras of the images, in order; `prior` may be null (then options.tracker.use_prior
  // must be off). Model, rig and prior must outlive the finder. InputError for bad options.
  FirstPoseFinder(const LegModel& model, const Rig& rig, const ParzenPrior* prior, const FirstPoseOptions& options);
  ~FirstPoseFinder();

  // The first pose from one frame: images[c] is camera c's image (its rig size, 1 or 3 channels) or
  // null. InputError when fewer than two cameras have an image or no floor point is seen by all of
  // them.
  FirstPoseSummary Find(std::span<const ImageU8* const> images);

  // After Find: the tracker after its last call (Phi and matches, for overlays) and the model drawn
  // at the found pose in camera `camera`.
  const Tracker& tracker() const;
  const ModelView& view(int camera) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace legtrack
