// The subject's segment lengths and girths refined from the images alone (legtrack-fit
// --refine-shape): the tracker's silhouette energy, now over the shape parameters too. From a model that is
// roughly right (the generated model for a height, or the static route's) and a pose per frame (the
// first pose search's, track/first_pose.h), per round:
//
//   per frame and camera (every camera with an image), in parallel:
//     draw the model at the frame's pose and the current shape (track/model_view.h)
//     evolve that view's Phi by eq. (6) toward the model's silhouette (track/segmentation.h)
//     match the model's occluding contour to Phi's zero level (track/contour_matching.h)
//   solve one least-squares system over every frame's 18 pose parameters and the one shared shape:
//     the point-to-ray rows of track/pose_solver.h, with shape columns from the shape Jacobians of
//     the contour point (the two mesh-edge vertices' Jacobians interpolated, model/kinematics.h),
//     plus rows holding each shape parameter to its start (relative change, start_weight), the
//     lengths' and the girths' proportions to the start's (proportion_weight, girth_proportion_weight)
//     and each right/left pair equal (symmetry_weight), all times sqrt(correspondences)
//   (a view the image does not support, or with too few matches, is left out of the round)
//   the step limited (max_shape_step, the pose solver's angle and translation steps), the shape kept
//   within max_relative_change of the start, the joint angles within the model's limits
//   until the shape and poses settle or max_rounds.
//
// What the images do not see (the pelvis under the waist cut and beside the arms, where along the
// leg the knee is) stays near the start through those rows: the fit takes the start's length
// proportions and fits the size unless proportion_weight is lowered; the girths, which the
// silhouettes' widths show, are held less. The method, its figures and why these weights:
// docs/METHODS.md#track-the-shape-from-the-images-trackshape_fith.
//
// Use: the fitted model is DefinitionWithShape(model, summary.shape) (model/shaped_model.h), and the
// frames' fitted poses are summary.poses.
#pragma once

#include <Eigen/Core>
#include <span>
#include <string>
#include <vector>

#include "core/image.h"
#include "core/joints.h"
#include "core/rig.h"
#include "model/leg_model.h"
#include "track/contour_matching.h"
#include "track/model_view.h"
#include "track/segmentation.h"

namespace legtrack {

class OptionVisitor;

struct ShapeFitOptions {
  // The tracker's segmentation, view and matching (their defaults).
  SegmentationOptions segmentation;
  ModelViewOptions model_view;
  MatchingOptions matching;
  // Alternations of segmentation and least-squares update (>= 1). The segmentation moves the contour
  // a few pixels per round toward the image, so a start 6-7% off needs 40-50 rounds (at 30 the girths
  // were still 1.2% off, at 50 0.8%: docs/VALIDATION.md "Shape from the images").
  int max_rounds = 50;
  // Gauss-Newton iterations per round on the round's correspondences (>= 1).
  int iterations_per_round = 2;
  // Settled: a round whose largest shape change is below settle_shape (m) and whose largest pose
  // change below settle_angle (rad) and settle_translation (m).
  double settle_shape = 2e-4;
  double settle_angle = 0.002;
  double settle_translation = 0.0005;
  // Weight of the rows holding each shape parameter to its start, metres of image residual per unit
  // relative change, times sqrt(correspondences) (>= 0). 0.002: a 5% change costs as much as about
  // 0.1 mm of mean contour distance, so the seen parameters follow the images and the unseen stay.
  double start_weight = 0.002;
  // The same for the pelvis's parameters (>= 0): its silhouette is the waist cut above (the person
  // goes on as the trunk) and the arms beside it, so the images say little about it that can be
  // trusted.
  double pelvis_start_weight = 0.02;
  // Weight of the rows holding the lengths' proportions (>= 0): each length's relative change to the
  // mean relative change of the lengths, so that what the images tell apart least (where along the
  // leg the knee is) keeps the start's proportions while the overall size follows the images.
  // 0.1: from a start scaled 6% long and 7% thin, the lengths end 0.1% (mean) from the truth's,
  // against 0.9% at 0.03 (docs/VALIDATION.md).
  double proportion_weight = 0.1;
  // The same for the leg's girths (>= 0): each girth's relative change to the girths' mean. The
  // silhouettes show each segment's width, so their proportions need less holding: 0.02. (The
  // pelvis's girth, whose silhouette is the trunk's and the arms', keeps proportion_weight.) At 0.1
  // the generated model for the simulated subject's height and mass (thighs 10% and pelvis 9% thin,
  // shanks right) kept its proportions, every girth grew by 5% and the silhouette's IoU against the
  // truth stayed at 0.94 in two cameras; at 0.02 it reaches 0.96 in every camera, and the starts
  // below (6% long and 7% thin, the truth) stay within their figures (docs/VALIDATION.md "Silhouette
  // overlap after each route").
  double girth_proportion_weight = 0.02;
  // Weight of the rows holding a right parameter equal to its left one (relative difference, same
  // units, >= 0; 0: each side on its own). 0.1: with the girths held less by their proportions, at
  // 0.01 a right model's left thigh grew 1.2% and its right one 0.6%.
  double symmetry_weight = 0.1;
  // Largest relative change of a parameter from its start (in (0, 1)): the fit's bounds.
  double max_relative_change = 0.25;
  // Largest change of any shape parameter per iteration, m (> 0), and of the poses (the pose
  // solver's trust region, rad and m, > 0).
  double max_shape_step = 0.01;
  double max_angle_step = 0.2;
  double max_translation_step = 0.05;
  // A camera view with fewer correspondences than this is left out of the round (>= 1).
  int min_matches = 30;
  // A camera view whose matches the image supports less than min_support of the time is left out of
  // the round (in [0, 1]): its contour is the shape term's, not the image's (the person is not in
  // that camera's image). Support as the tracker's (track/tracker.h TrackerOptions: the data term
  // above support_threshold support_offset px inside the matched edge and below minus it outside;
  // > 0, px at 480 rows > 0).
  double min_support = 0.3;
  double support_threshold = 0.5;
  double support_offset = 2.0;
  // Threads over the views (0: core/parallel.h DefaultThreadCount()).
  int num_threads = 0;
  // Throws InputError naming the field ("ShapeFitOptions.<field> = <value>: <rule>").
  void Validate() const;
};
void VisitFields(ShapeFitOptions& options, OptionVisitor& visit);

// One frame of the fit: its starting pose and its images in rig order (null: no image from that
// camera). The images must outlive the call.
struct ShapeFitFrame {
  LegPose pose;
  std::vector<const ImageU8*> images;
};

struct ShapeFitSummary {
  std::vector<std::string> parameter_names;  // the model's shape_parameter_names()
  Eigen::VectorXd start_shape;               // the model's reference shape, m
  Eigen::VectorXd shape;                     // the fitted shape, m
  std::vector<LegPose> poses;                // per frame, at the fitted shape
  int rounds = 0;
  bool settled = false;
  // Per round: the RMS distance of the correspondences to their rays at the round's linearisation
  // (m), and their count.
  std::vector<double> round_rms;
  std::vector<int> round_correspondences;
  // Per camera (rig order), at the first frame: the model silhouette's IoU against the segmentation's
  // {Phi > 0} in the view's region of interest, with the start shape and pose after the first
  // round's segmentation, and at the end (0 for a camera without an image).
  std::vector<double> iou_before, iou_after;
  int parameters_at_bounds = 0;  // shape parameters held at max_relative_change at the end
  // Per camera (rig order): the frames whose view was left out of the last round (too few matches,
  // or the image does not support them); named in warnings too.
  std::vector<int> frames_left_out;
  std::vector<std::string> warnings;
  // "shape fit: 24 rounds (settled), rms 3.1 -> 1.2 mm, IoU min 0.91 -> 0.96, largest change
  // thigh_r.length +6.2%".
  std::string BriefReport() const;
  // One line per parameter: name, start, fitted, change (m and %).
  std::string ShapeTable() const;
};

// Fits the shape (and the frames' poses) of `model` to `frames`' images (see the file comment).
// InputError (naming the field or frame) for bad options, no frames, a frame whose image count is not
// the rig's camera count, an image of the wrong size, a model without shape parameters, or a first
// round where no camera of any frame gives min_matches correspondences. Numerical outcomes (not
// settled, parameters at their bounds) are in the summary.
ShapeFitSummary FitShapeToImages(const LegModel& model, const Rig& rig, std::span<const ShapeFitFrame> frames,
                                 const ShapeFitOptions& options = {});

}  // namespace legtrack
