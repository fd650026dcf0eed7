// Multi-camera calibration from tag detections: every camera's intrinsics (fx fy cx cy k1 k2 p1 p2 k3)
// and extrinsics in one world frame, plus the target's pose at each time instant, by one bundle
// adjustment. File output (rig.yaml, report, coverage pictures) is in calib/calibration_io.h;
// this header is the library entry point the tests and the command line call.
//
// Frames and units (DESIGN.md):
// - cam_from_world: X_cam = R X_world + t, metres. world_from_target[i]: the target's pose at time
//   instant i, X_world = R X_target + t (target frame of calib/target.h; for the cube its centre).
// - Pixels: OpenCV's convention, pixel centres at integer coordinates (detections are already in it).
// - Time instants: frames are matched across cameras by their frame name (the image file stem), as
//   in the detection files; `frames` is the sorted union of all cameras' frame names.
//
// Targets: a target is a set of identified 3-D points grouped into planar faces. A tag contributes
// its four corners (observed together, so the tag options below count tags); a chessboard or ChArUco
// board (calib/point_target.h) contributes its inner corners, one face. Thresholds stated in tags
// mean 4 x as many points for a point target (min_face_tags 2 = 8 corners of one face).
//
// In steps (calib/calibration.cc): intrinsics per camera from its planar views (cv::calibrateCamera;
// `fixed_intrinsics` kept), the target's pose per view (cv::solvePnP), the cameras chained over a
// maximum spanning tree of the instants they share (a graph that is not connected is an InputError
// naming the camera groups), the target's pose per instant in the world frame (WorldFrameOptions), one
// Ceres bundle adjustment over everything with a Huber loss, outlier rejection and a final solve (the
// world-defining instant's target pose held fixed; scale from the target's geometry), then the
// diagnostics (covariances, pixel uncertainty, wand check, time offsets, coverage, warnings).
// Method: docs/METHODS.md#calib-the-rig-calibration-calibcalibrationh
#pragma once

#include <Eigen/Core>

#include <optional>
#include <string>
#include <vector>

#include "calib/calibration_uncertainty.h"
#include "calib/detections.h"
#include "calib/target.h"
#include "core/rig.h"

namespace legtrack {

// Which intrinsics the bundle adjustment estimates. A fixed parameter keeps its initial value (the
// OpenCV initialisation, or a rig whose intrinsics are held fixed).
struct IntrinsicsModelOptions {
  // Estimate k3. Off by default: over the ~50 degree fields of view of the lab's lenses, r^6 hardly
  // differs from a mix of r^2 and r^4 over the image, so k3 correlates strongly with k1, k2 and
  // mostly absorbs noise (OpenCV's documentation gives the same advice); it stays at 0. Turn on for
  // wide-angle lenses (> ~80 degrees) with good corner coverage up to the image corners.
  bool estimate_k3 = false;
  // Estimate the tangential terms p1, p2. On by default: cheap and real lenses are slightly tilted.
  bool estimate_tangential = true;
  // Estimate k1, k2. On by default.
  bool estimate_radial = true;
  // Estimate cx, cy. On by default; turn off when the views are too few or all central (the
  // principal point then trades off against the camera's rotation).
  bool estimate_principal_point = true;
};

// What the rig's world frame is (DESIGN.md).
struct WorldFrameOptions {
  // Name of a frame (time instant) in which the target stands on the floor. Empty (default): no
  // floor; the world is the target's frame at the first frame (in name order) in which the first
  // camera (in name order) has a pose of it. When set, at that instant the target's lowest plane
  // (for the cube: its bottom face, the "-z" face) lies on the floor: world = target frame shifted
  // along its z so that plane is z = 0 (for the cube, world x, y = the cube's +x, +y there, z up).
  // The frame must exist and have a target pose, else InputError.
  std::string floor_frame;
};

// Checks of every estimated camera's intrinsics after the solve (cameras with fixed intrinsics are not
// checked). Each failed check is a warning saying what to do; those marked "not usable" also make
// CalibrationSummary::IsSolutionUsable() false (`usable: false` in the report, exit code 1), as the
// result cannot be right. Too little motion of the target (e.g. a hand-held board barely moved in
// front of a stereo pair) leaves the focal length and the principal point undetermined: the solver
// then wanders off to e.g. twice the true focal length with the principal point far outside the image.
struct IntrinsicsPlausibilityOptions {
  // Not usable: the principal point outside the image (always checked: a lens's axis meets its
  // sensor).
  // Warning: fx or fy moved from the initialisation (OpenCV's calibrateCamera on the planar views,
  // or CalibrateFrom's start) by more than this fraction of it. > 0; default 0.25: well-posed
  // calibrations start close (the tests' synthetic ring rig and OpenCV's real chessboard and ChArUco
  // sets do not warn); the tests' hand-held stereo case moves by 62 %.
  double max_focal_change = 0.25;
  // Not usable: the standard deviation of fx or fy (covariance of the final solve) above this
  // fraction of it. > 0; default 0.05. Measured: < 0.4 % on the synthetic ring rig's cube calibration
  // (its test: sd < 5 px at f = 1400 px), OpenCV's real chessboard and 4-view ChArUco sets pass; the
  // tests' unobservable hand-held stereo sequence: 56 %.
  double max_focal_sd_fraction = 0.05;
  // Not usable: the standard deviation of cx (cy) above this fraction of the image width (height).
  // > 0; default 0.05 (32 px at 640 wide).
  double max_principal_point_sd_fraction = 0.05;
  // The lens distortion must be invertible (core/camera.h Undistort converges) at every pixel of a
  // check_cols x check_rows grid over the image (borders and corners included; >= 2 each): not
  // usable where a failing pixel lies inside the region the target was seen in (the fitted
  // distortion folds over there), a warning where it lies outside it only (an extrapolation).
  int check_cols = 17;
  int check_rows = 13;
};

struct CalibrationOptions {
  IntrinsicsModelOptions intrinsics;
  IntrinsicsPlausibilityOptions plausibility;
  WorldFrameOptions world;
  // Camera whose frame starts the spanning tree of the initialisation. Empty (default): the first
  // camera in name order. Only the initialisation depends on it.
  std::string reference_camera;

  // Initialisation.
  // Smallest number of tags of one face in one image for that face to count as a planar view for
  // cv::calibrateCamera (4 corners per tag). >= 1; default 2 (8 points: a homography has 8 unknowns,
  // and one tag's 4 corners give an exact, noise-fitting homography).
  int min_face_tags = 2;
  // Smallest number of tags in one image for a PnP pose of the target (and so for an edge of the
  // camera graph and a target pose). >= 1; default 2: one tag's four coplanar corners have a
  // two-fold pose ambiguity at oblique views.
  int min_pnp_tags = 2;
  // A camera needs this many planar views to initialise its intrinsics (unless they are fixed).
  // >= 2 (Zhang needs 2 for fx fy cx cy with zero skew); default 3.
  int min_planar_views = 3;
  // At most this many planar views per camera enter cv::calibrateCamera (0: all). OpenCV 4.6 solves
  // each Levenberg-Marquardt step by an SVD of the dense normal matrix over 9 + 6 x views
  // parameters, so its time grows with the cube of the views (40 views: ~1 s per camera, 100: ~15 s);
  // the bundle adjustment uses every view anyway. The views kept are spread evenly over the camera's
  // list (frames in name order). Default 20 (~0.15 s per camera).
  int max_planar_views = 20;

  // Bundle adjustment.
  // Scale of the Huber loss, pixels (> 0): residuals up to it count quadratically, beyond it
  // linearly. 1 px is 5-10x the corner noise of a sharp image (0.1-0.2 px), so inliers see the
  // least-squares cost and gross errors (a wrongly decoded or misplaced corner) lose their grip.
  double huber_scale_px = 1.0;
  // Outlier rejection after the first solve: a corner whose residual norm exceeds outlier_sigmas x
  // the camera's robust sigma (1.4826 x the median absolute deviation of its residual coordinates)
  // and min_outlier_px is removed before the final solve. > 0; default 5: for Gaussian noise a 2-D
  // residual exceeds 5 sigma with probability exp(-12.5) = 4e-6, so almost no inlier is lost.
  double outlier_sigmas = 5.0;
  // Floor of the rejection threshold, pixels (>= 0): with very clean data 5 sigma can be below what
  // is worth rejecting. Default 0.5 px.
  double min_outlier_px = 0.5;
  // Largest number of Levenberg-Marquardt iterations per solve (>= 1).
  int max_iterations = 200;
  // Ceres' relative cost change that ends a solve (> 0).
  double function_tolerance = 1e-12;
  // Ceres' relative step size that ends a solve (> 0).
  double parameter_tolerance = 1e-12;
  // Threads of the solver and the covariance; 0 = all hardware threads.
  int num_threads = 0;

  // Diagnostics.
  // Compute the covariance of every camera's parameters (about as costly as one solve).
  bool compute_covariance = true;
  // The worst observations listed in the report (>= 0).
  int num_worst_observations = 20;
  // Frame rate, frames per second (>= 0), to state time offsets in seconds; 0: frames only.
  double frame_rate = 0.0;
  // Time-offset suspicion: a camera's offset estimate is reported when it differs from zero by more
  // than time_offset_sigmas standard errors and by more than min_time_offset_frames. > 0.
  double time_offset_sigmas = 4.0;
  double min_time_offset_frames = 0.1;
  // Warnings: fewer time instants than this with a target pose seen by a camera (>= 1).
  int min_views_warning = 10;
  // Warnings: corners cover less than this fraction of the image area (convex hull), in [0, 1].
  // Default 0.5, from measured coverages (CameraReport::coverage): the demo session with the cube in
  // the middle of the volume covers 30-34 % of each image and its distortion is 4.4 px off the
  // truth at the image corners (the earlier default 0.3 let it pass), the synthetic ring rig with
  // the same volume 35-36 %, OpenCV's real chessboard stereo set 46 % (its left camera's corners
  // extrapolated: pixel sd 4x the observed region's) and the real ChArUco set 21 %, against 62-76 %
  // for the demo session with the cube carried through the volume and 75-79 % for the synthetic rig
  // likewise, where the distortion is measured to the image borders. A hull fraction cannot tell
  // where the unseen part is; the pixel standard deviation's warning (pixel_uncertainty) can.
  double min_coverage_warning = 0.5;
  // The projected pixel's standard deviation from the intrinsics' covariance, over the image, and
  // its warning (calib/calibration_uncertainty.h). Needs compute_covariance.
  PixelUncertaintyOptions pixel_uncertainty;

  // InputError naming the field and the rule for a bad option.
  void Validate() const;
};

// The state the bundle adjustment estimates (also its starting point: CalibrateFrom).
struct CalibrationState {
  std::vector<Camera> cameras;                         // one per detection camera, same order
  std::vector<std::string> frames;                     // time instants (sorted frame names)
  std::vector<std::optional<Rigid3d>> world_from_target;  // per instant; nullopt: no pose
};

// One corner observation and its residual after the final solve.
struct ObservationResidual {
  std::string camera;
  std::string frame;
  int tag_id = 0;                                       // tag id, or the point id of a point target
  int corner = 0;                                       // 0..3, library order; -1 for a point target
  Eigen::Vector2d observed = Eigen::Vector2d::Zero();   // pixels
  Eigen::Vector2d residual = Eigen::Vector2d::Zero();   // projected - observed, pixels
  bool outlier = false;                                 // rejected before the final solve
  double Norm() const { return residual.norm(); }
};

// Standard deviations of one camera's parameters from the covariance of the final solve (in the
// gauge above; zero for fixed parameters).
struct CameraUncertainty {
  std::string camera;
  bool valid = false;          // false: covariance not computed or rank-deficient
  double fx_px = 0, fy_px = 0, cx_px = 0, cy_px = 0;
  Vector5d distortion = Vector5d::Zero();  // k1 k2 p1 p2 k3 (dimensionless)
  Eigen::Vector3d centre_mm = Eigen::Vector3d::Zero();    // camera centre in world, per world axis
  Eigen::Vector3d rotation_deg = Eigen::Vector3d::Zero(); // per axis of cam_from_world's rotation vector
  // The full covariance of the intrinsics (fx fy cx cy k1 k2 p1 p2 k3, Camera::IntrinsicsVector
  // order; pixels^2 and products with the dimensionless coefficients), whose diagonal's square roots
  // are the figures above; zero rows and columns for fixed parameters.
  Matrix9d intrinsics_covariance = Matrix9d::Zero();
};

// Known-distance ("wand") check: every pair of corners on different target faces triangulated at the
// same instant (each from all cameras seeing it, >= 2), their distance against the target's truth.
struct WandCheck {
  // Why the check does not apply (empty when it does): a flat target has no corners on different
  // faces, or no such pair was triangulated.
  std::string not_applicable;
  int num_distances = 0;
  int num_instants = 0;       // instants that contributed
  double mean_abs_error_mm = 0;
  double rms_error_mm = 0;
  double max_abs_error_mm = 0;
  std::string worst;          // "frame F: tag a corner i - tag b corner j, true L mm, measured M mm"
};

// A camera whose single-view target poses disagree with the multi-camera ones along the target's
// velocity: position_single - position_multi ~ velocity x offset (velocity from neighbouring instants,
// per frame). offset > 0: the camera's image was taken later than the others'. The single-view pose
// uses the jointly calibrated camera, whose pose and intrinsics have already absorbed part of the
// offset, so the estimate is biased towards zero (about half the true offset in the tests): treat
// it as a lower bound and a reason to check the synchronisation, not as a correction.
struct TimeOffsetEstimate {
  std::string camera;
  int num_instants = 0;        // instants with a moving target used
  double offset_frames = 0;
  double standard_error_frames = 0;
  double offset_seconds = 0;   // 0 when frame_rate is 0
  bool suspicious = false;     // beyond time_offset_sigmas and min_time_offset_frames
};

struct CameraReport {
  std::string camera;
  int num_views = 0;           // instants with detections of this camera
  int num_posed_views = 0;     // of those, instants with a target pose in the solve
  int num_observations = 0;    // corners in the final solve
  int num_outliers = 0;
  double rms_px = 0;
  double coverage = 0;         // convex hull of the observed corners / image area
  double initial_rms_px = 0;   // RMS of the same corners at the initialisation
};

struct ImageReport {
  std::string camera, frame;
  int num_observations = 0;
  double rms_px = 0;
};

struct TagReport {
  int tag_id = 0;  // or the point id of a point target
  int num_observations = 0;
  double rms_px = 0;
};

enum class CalibrationTermination {
  kConverged,         // Ceres converged
  kNoConvergence,     // iteration limit reached; the solution may still be good (see RMS)
  kFailure,           // Ceres failed; the result is the initialisation
};
const char* CalibrationTerminationToString(CalibrationTermination termination);
// InputError naming `where`, listing the valid names, for another name.
CalibrationTermination StringToCalibrationTermination(const std::string& name,
                                                      const std::string& where = "calibration termination");

struct CalibrationSummary {
  CalibrationTermination termination = CalibrationTermination::kFailure;
  std::string message;          // Ceres' message of the final solve
  int iterations = 0;           // both solves together
  double initial_cost = 0;      // Ceres cost (1/2 sum of robustified squares) before the first solve
  double final_cost = 0;        // after the final solve
  double initial_rms_px = 0;    // RMS reprojection error over the corners at the initialisation
  double rms_px = 0;            // over the final solve's corners
  int num_observations = 0;     // corners in the final solve
  int num_outliers = 0;
  int num_cameras = 0;
  int num_instants = 0;         // instants with a target pose
  double initialization_seconds = 0;  // OpenCV intrinsics, PnP, camera graph (Calibrate only)
  double solve_seconds = 0;           // both bundle adjustment solves
  double covariance_seconds = 0;
  double diagnostics_seconds = 0;     // wand check and time-offset estimates
  double total_seconds = 0;
  // The projected pixel's standard deviation from the intrinsics (CameraPixelUncertainty), largest
  // over the cameras with a covariance: over the whole image, with the camera it is in, and over
  // the observed regions. 0 when no covariance was computed.
  double max_pixel_sigma_px = 0;
  std::string max_pixel_sigma_camera;
  double max_pixel_sigma_observed_px = 0;

  // Why the result cannot be right though the solver converged (IntrinsicsPlausibilityOptions), one
  // line each (also among the warnings); empty when none.
  std::vector<std::string> unusable_because;

  // Converged or stopped at the iteration limit, with a finite RMS, and no unusable_because.
  bool IsSolutionUsable() const;
  // One line: termination, iterations, cost, RMS, outliers, pixel standard deviations, time.
  std::string BriefReport() const;
};

struct CalibrationResult {
  Rig rig;                      // cameras in detection order, world, summary per camera
  CalibrationState state;       // final estimate (cameras equal rig.cameras)
  CalibrationState initial;     // the initialisation (OpenCV intrinsics, chained PnP)
  std::string world_frame_instant;  // the frame that defines the world
  std::vector<ObservationResidual> observations;   // all corners, outliers flagged
  std::vector<CameraReport> cameras;
  std::vector<ImageReport> images;
  std::vector<TagReport> tags;
  std::vector<CameraUncertainty> uncertainty;       // per camera (empty when not computed)
  std::vector<CameraPixelUncertainty> pixel_uncertainty;  // per camera (empty when not computed)
  WandCheck wand;
  std::vector<TimeOffsetEstimate> time_offsets;     // per camera
  std::vector<std::string> warnings;                // things a user can act on
  CalibrationSummary summary;
};

// Calibrates from detections: initialisation (steps 1-4 above), bundle adjustment and diagnostics.
// `fixed_intrinsics` (may be null): cameras of that rig, matched by name, keep its intrinsics (image
// size must agree). InputError on: no detections at all, a camera without usable views (named), a
// tag id repeated in one image, too few planar views for a camera's intrinsics (named, with the
// hint to fix them), a camera graph that is not connected (the groups named), a floor frame without
// a target pose. Tag ids the target does not hold are ignored with a warning.
CalibrationResult Calibrate(const Target& target, const Detections& detections, const CalibrationOptions& options,
                            const Rig* fixed_intrinsics = nullptr);

// The initialisation alone (steps 1-4), in the world frame of `options.world`.
CalibrationState InitializeCalibration(const Target& target, const Detections& detections,
                                       const CalibrationOptions& options, const Rig* fixed_intrinsics = nullptr,
                                       std::vector<std::string>* warnings = nullptr);

// The bundle adjustment and diagnostics started from `initial` (e.g. the truth: the test's
// noise-limited optimum). `initial.cameras` must match `detections.cameras` by name and order and
// `initial.frames` the sorted frame names. The world frame is re-expressed per `options.world` from
// the initial poses before the solve. Cameras of `fixed_intrinsics` keep their initial intrinsics.
CalibrationResult CalibrateFrom(const Target& target, const Detections& detections,
                                const CalibrationOptions& options, const CalibrationState& initial,
                                const Rig* fixed_intrinsics = nullptr);

// InputError naming `where` (the target file) when no plane of a tag target holds >= min_face_tags tags
// (calib/target.h FindTargetPlanes): then no image can be a planar view for the intrinsics'
// initialisation, whatever the images show. Calibrate checks it unless every camera's intrinsics are
// fixed.
void CheckTargetPlanes(const Target& target, const std::string& where, int min_face_tags);

// Sorted union of the cameras' frame names.
std::vector<std::string> TimeInstants(const Detections& detections);

// Triangulates a world point from pixels of several cameras (linear least squares on the undistorted
// rays, then Gauss-Newton on the reprojection error). Needs >= 2 cameras; false when undistortion
// fails or the rays are (nearly) parallel.
bool TriangulatePoint(const std::vector<const Camera*>& cameras, const std::vector<Eigen::Vector2d>& pixels,
                      Eigen::Vector3d* point_in_world);

}  // namespace legtrack
