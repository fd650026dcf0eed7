// The pose update of section 2.3 and the prior rows of section 3, in one least-squares system
// (DESIGN.md "Method notes": "Correspondences" and "Prior in the solver").
//
// Each correspondence pairs a point of the model's surface (on a mesh edge: the model vertices a, b
// and the parameter t, X = (1 - t) X_a + t X_b, posed by the current pose) with the projection ray of
// the image point it was matched to, a world-frame Pluecker line (d, m). The point lies on the line
// when X x d - m = 0: three equations of rank 2. Linearised through the twists (model/kinematics.h,
// RootJacobian::kWorldTwist: X(delta) ~ X + J delta, J the 3 x 18 Jacobian), the rows are
//
//   -[d]x J delta = m - X x d                           (metres; |X x d - m| is the distance to the line)
//
// and, with the prior, one row per prior joint j (prior/parzen_prior.h ComputePriorRows):
//
//   w delta_theta_j = w * step * (m_j - theta_j),      w = prior_weight * sqrt(number of correspondences)
//
// and, with the prior and a pelvis reference (SetPelvisReference), a row holding the pelvis's tilt
// (the forward lean of its up axis against the world's, about its own heading) to the reference's,
// and optionally one for its list (the sideways lean), Gaussian terms of their own:
//
//   w_t (a_tilt . omega) = w_t (tilt_ref - tilt),   w_t = pelvis_weight * sqrt(n),
//   w_l (a_list . omega) = w_l (list_ref - list),   w_l = pelvis_list_weight * sqrt(n)
//
// a the exact derivative by the world twist's rotation omega. Why: the joint prior pulls the hips
// toward the training subjects' flexion and the silhouettes hardly tell a tilted pelvis with flexed
// hips from an upright one (the thighs stay where the image has them), so without the tilt row the
// pelvis absorbs the pull as a tilt (docs/VALIDATION.md "Tracking": +1.9 deg of tilt bias on clean
// walking, the hip flexion error); a person's pelvis tilts little about its mean in walking
// (docs/METHODS.md#track-the-tracker-tracktrackerh).
//
// The stacked system is solved in the least-squares sense by column-pivoted Householder QR with a
// complete orthogonal decomposition (Eigen::CompleteOrthogonalDecomposition), which gives the
// minimum-norm solution when the system is rank deficient (a foot no camera sees, without the prior):
// the unseen joints then do not move. The pose is updated (world_from_pelvis <- ExpSE3(dxi)
// world_from_pelvis, angles += dtheta), the system re-linearised at the new pose and solved again:
// the fixed-point scheme, until the update is below the tolerances.
//
// Joint limits are enforced inside the solve, by an active set: a step that would take a joint past
// a limit is solved again with that joint held at the limit (its column fixed to the step that
// reaches the limit, moved to the right-hand side), until no free joint crosses a limit; a held joint
// is freed again at the next linearisation. The result never leaves the limits and is the
// least-squares optimum over the joints left free, not a clamped unconstrained step.
//
// Memory: a PoseSolver keeps its matrices and reuses them; after the first solve with a given number
// of correspondences (or fewer) nothing is allocated.
#pragma once

#include <Eigen/Core>
#include <array>
#include <memory>
#include <span>
#include <string>

#include "core/camera.h"
#include "core/joints.h"
#include "model/kinematics.h"
#include "model/leg_model.h"

namespace legtrack {

class OptionVisitor;
class ParzenPrior;

// A model surface point matched to a projection ray.
struct Correspondence {
  int vertex_a = 0, vertex_b = 0;  // model vertices of the mesh edge the point lies on (same segment)
  double edge_parameter = 0.0;     // t in [0, 1]: X = (1 - t) X_a + t X_b
  PlueckerLine line_in_world;      // the image point's viewing ray, world frame
  int camera = 0;                  // index of the camera it came from (for counting only)
  // Weight of its three rows (>= 0; 1 for a plain match, below 1 for a down-weighted one). The prior
  // row weight counts correspondences, not weights.
  double weight = 1.0;
};

struct PoseSolverOptions {
  // Fixed-point iterations (re-linearisations) per call, >= 1. The tracker calls the solver once per
  // round of matching, so a few suffice: the next round re-matches at the new pose anyway.
  int max_iterations = 4;
  // Stop when the update's largest joint angle change is below this (rad) and its root translation
  // change below translation_tolerance (m). > 0.
  double angle_tolerance = 1e-4;
  double translation_tolerance = 1e-5;
  // Scale of the prior rows against the image rows, metres per radian (prior/parzen_prior.h
  // PriorRowOptions::prior_weight): w = prior_weight * sqrt(correspondences). The image rows measure
  // distances to rays in metres, so at 1 a radian of pull weighs like a metre of image residual
  // summed over the correspondences' square root. >= 0.
  // 0.01: measured on 300-frame simulated sessions of a real walk with a prior from three other
  // subjects (docs/VALIDATION.md, "Tracking"): clean images, mean RMSE over the 12 joints 1.45 deg at
  // 0.01 against 3.53 at 0.05 (the prior's pull biases hip rotation and subtalar), 25% noise and 50
  // boxes 2.21 against 3.96, no loss of track at either; on the real footage 0.05 loses the person
  // within 5 frames and 0.01 keeps it.
  double prior_weight = 0.01;
  // tau / sigma^2 of the paper's prior step (0.125), in (0, 1].
  double prior_step = 0.125;
  // Weight of the pelvis tilt / list rows (file comment), metres per radian times sqrt(correspondences),
  // >= 0 (0: off). Used with the prior and a pelvis reference only. 0.01: on 300 frames of clean
  // simulated walking (prior weight 0.01) hip flexion RMSE 1.3 / 1.4 deg and pelvis tilt 1.3 against
  // 2.4 / 2.5 and 2.4 without the rows (docs/VALIDATION.md "Tracking").
  double pelvis_weight = 0.01;
  // The same for the list row (>= 0). 0: the list is left to the images, which see it across the
  // pelvis's width (holding it level biased hip adduction by the subject's own mean list, -2.5 deg).
  double pelvis_list_weight = 0.0;
  // Enforce the model's joint limits inside the solve (the active set in the file comment).
  bool enforce_joint_limits = true;
  // Relative threshold on the QR's diagonal below which a direction counts as unobserved (minimum
  // norm): Eigen's CompleteOrthogonalDecomposition threshold, relative to the largest pivot. In (0, 1).
  double rank_threshold = 1e-7;
  // Largest step per iteration: the angles' change is scaled down to at most this (rad) and the
  // translation to max_translation_step (m), a trust region against a bad linearisation. > 0.
  double max_angle_step = 0.35;
  double max_translation_step = 0.15;
  // Throws InputError naming the field.
  void Validate() const;
};
void VisitFields(PoseSolverOptions& options, OptionVisitor& visit);

// The outcome of one PoseSolver::Solve.
struct PoseSolveSummary {
  int iterations = 0;
  bool converged = false;       // the last update was below the tolerances
  int num_correspondences = 0;
  int rank = 0;                 // rank of the last system (18: every parameter observed)
  double rms_distance = 0.0;    // RMS of the correspondences' distances to their rays at the end, m
  double prior_weight = 0.0;    // row weight w of the prior rows (0 without the prior)
  double prior_log_density = 0.0;  // log p(theta) at the end (0 without the prior)
  // The prior's pull at the end: |step * (m - theta)| over the prior's joints, rad.
  double prior_pull = 0.0;
  // The pelvis's tilt and list against the reference at the end, rad (0 without the rows).
  double pelvis_tilt_offset = 0.0;
  double pelvis_list_offset = 0.0;
  int joints_held_at_limits = 0;   // in the last iteration's active set
  double last_angle_step = 0.0;    // rad, largest |dtheta| of the last update
  double last_translation_step = 0.0;  // m
  std::string BriefReport() const;
};

class PoseSolver {
 public:
  // InputError (options.Validate()) for bad options.
  explicit PoseSolver(const LegModel& model, const PoseSolverOptions& options = {});
  ~PoseSolver();
  PoseSolver(PoseSolver&&) noexcept;
  PoseSolver& operator=(PoseSolver&&) noexcept;

  const PoseSolverOptions& options() const;

  // The pelvis orientation whose tilt and list the pelvis rows hold (file comment); until set, and
  // after ClearPelvisReference, there are no pelvis rows.
  void SetPelvisReference(const Rigid3d& world_from_pelvis);
  void ClearPelvisReference();

  // Iterates the fixed-point scheme from *pose, writing the result back. `prior` may be null (no
  // prior rows). The correspondences' vertices must be model vertices.
  PoseSolveSummary Solve(std::span<const Correspondence> correspondences, const ParzenPrior* prior,
                         LegPose* pose);

  // The linear system of one iteration at `pose` (for tests and diagnostics): A delta = b, rows as in
  // the file comment (image rows first, 3 per correspondence, then the prior rows), columns the 18
  // pose parameters of RootJacobian::kWorldTwist.
  void BuildSystem(std::span<const Correspondence> correspondences, const ParzenPrior* prior, const LegPose& pose,
                   Eigen::MatrixXd* A, Eigen::VectorXd* b);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The pelvis's tilt (its up axis leaning toward its forward axis) and list (toward its left axis)
// against the world's up axis (z), about the pelvis's own heading, rad: (tilt, list).
Eigen::Vector2d PelvisTiltList(const Eigen::Matrix3d& world_from_pelvis_rotation);

// Applies a solver step to a pose: world_from_pelvis <- ExpSE3(delta.head<6>()) world_from_pelvis
// (a world-frame twist (omega, v)), angles += delta.tail<12>().
LegPose ApplyPoseStep(const LegPose& pose, const PoseParameters& delta);

}  // namespace legtrack
