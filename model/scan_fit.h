// The subject's model from a 3-D surface scan (the fit stage's scan route, legtrack-fit --scan):
// pose and shape of the leg model fitted together to a point cloud, as an articulated ICP solved
// with Ceres.
// Method (residuals, loss, schedule, defaults): docs/METHODS.md#model-the-subject-fit-from-a-surface-scan-modelscan_fith
//
//   ScanCloud scan = ReadScanCloud("scan.ply");              // model/scan_cloud.h
//   ScanFitResult fit = FitModelToScan(model, scan, options); // no file written
//   LegModel subject = LegModel::FromDefinition(fit.subject);
//
// The fitted parameters: the root (pelvis_tx..rz), the 12 joint angles (within the model's limits)
// and the model's shape parameters (length and girth of every scaled segment, which move the joint
// centres below them; leg_model.h), starting from the model's standing pose placed on the scan and
// its shape scaled to the scan's height.
//
// Frames and units: the scan is read in its own frame; with the default options it must be in
// metres with z up (the floor frame of DESIGN.md). A scan that looks like millimetres or centimetres
// (its extent against the model's height), or whose up axis looks like y or x, is refused with an
// InputError that says what was detected and which option to set (scan_units, scan_up_axis); with
// the option set it is converted (never silently) and the summary says so. The fitted pose is in the
// converted scan frame.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "core/joints.h"
#include "model/leg_model.h"
#include "model/scan_cloud.h"

namespace legtrack {

class OptionVisitor;

// The length unit of a scan file's coordinates.
enum class ScanUnits { kMetre, kCentimetre, kMillimetre };
// "m", "cm", "mm".
std::string ScanUnitsToString(ScanUnits value);
ScanUnits StringToScanUnits(const std::string& value, const std::string& where = "scan_units");
// Metres per unit.
double MetresPerUnit(ScanUnits value);

// The scan file's vertical axis. y up (OpenSim, most scanners' software): world = (x, -z, y), as the
// marker readers turn Y-up files; x up: world = (y, z, x).
enum class ScanUpAxis { kZ, kY, kX };
// "z", "y", "x".
std::string ScanUpAxisToString(ScanUpAxis value);
ScanUpAxis StringToScanUpAxis(const std::string& value, const std::string& where = "scan_up_axis");
// Rotation world_from_file for a file whose up axis is `value`.
Eigen::Matrix3d WorldFromScanAxes(ScanUpAxis value);

struct ScanFitOptions {
  // The scan's unit and up axis (see the file comment). Defaults: metres, z up.
  ScanUnits scan_units = ScanUnits::kMetre;
  ScanUpAxis scan_up_axis = ScanUpAxis::kZ;

  // Schedule (coarse to fine): the heading candidates and the rigid rounds, then the joints, then
  // the shape run on an evenly strided subset of `coarse_points` scan points; the last
  // `full_rounds` use every kept point (at most `max_points`, 0: all). Each round finds the closest
  // model surface point of every scan point and runs at most `solver_iterations` Levenberg-Marquardt
  // iterations on them. A stage ends early when its cost changes by less than 1e-4 relative.
  int coarse_points = 3000;   // >= 100
  int max_points = 0;         // 0 or >= coarse_points
  int heading_candidates = 4; // in [1, 16]: start headings tried, evenly around the vertical
  int rigid_rounds = 6;       // >= 1: root only, per heading candidate
  int pose_rounds = 6;        // >= 0: root and joint angles
  int shape_rounds = 10;      // >= 0: root, joints and shape
  int full_rounds = 3;        // >= 1: everything, on the full scan
  int solver_iterations = 5;  // >= 1

  // Robust loss: Huber on the point-to-plane distance with this scale, m (> 0). About 3 x a body
  // scanner's noise (1 mm): points on the surface count quadratically, farther ones linearly.
  double huber_scale = 0.003;
  // Points farther than this from the model surface (m, > 0) are left out of the round (clothing,
  // other objects, the floor's rest) and counted as outliers at the end.
  double outlier_gate = 0.04;
  // A scan point and a model triangle match only when their normals' lines differ by at most this
  // (degrees, in (0, 90]; the scan normal's sign is not used). 90: off.
  double normal_max_angle = 60.0;

  // Floor: a horizontal plane (PCL SACSegmentation, within 10 degrees of level) among the scan's
  // lowest 15 cm, accepted when at least `min_floor_points` of its points lie more than 12 cm
  // (horizontally) from anything above it; its points within `floor_distance` (m, > 0) and all
  // points below it are cropped.
  bool crop_floor = true;
  double floor_distance = 0.01;
  int min_floor_points = 100;  // >= 1

  // Shape priors, as metres of point-to-plane residual that every point would carry per unit of
  // relative change (>= 0): left and right lengths and girths pulled together, and every shape
  // parameter pulled towards its start value (weakly: it only matters where the scan sees little).
  double symmetry_weight = 0.002;
  double start_weight = 0.0001;
  // The joint angles pulled towards the standing pose (all zero), metres of residual per point per
  // radian (>= 0): holds a joint the scan does not constrain (a foot missing from the scan).
  double pose_weight = 0.001;

  // Refusals (InputError): after the start alignment at least this fraction (in (0, 1]) of the
  // kept points must lie within outlier_gate of the model; and each leg (thigh, shank and foot of a
  // side) must have at least `min_leg_points` (>= 1) matched scan points at the end.
  double min_near_fraction = 0.5;
  int min_leg_points = 50;

  // Threads of the closest-point search and of Ceres (0: core/parallel.h DefaultThreadCount()).
  int threads = 0;

  // Throws InputError "<where>: ScanFitOptions.<field> = <value>: <rule>" (no "<where>: " when empty)
  // for the first value out of range.
  void Validate(const std::string& where = "") const;
};
void VisitFields(ScanFitOptions& options, OptionVisitor& visit);

// Residuals of one segment at the end: the scan points matched to its surface.
struct ScanSegmentResidual {
  std::string segment;
  int points = 0;
  double mean = 0.0;  // mean point-to-surface distance, m (0 without points)
  double max = 0.0;
};

struct ScanFitSummary {
  std::string scan;          // the scan's name (file) as given
  int scan_points = 0;       // points read
  int floor_points = 0;      // cropped as floor (plane and below)
  int outlier_points = 0;    // farther than outlier_gate from the fitted model
  int unmatched_points = 0;  // within the gate but without a triangle of compatible normal
  int fitted_points = 0;     // matched to the surface at the end (the residuals' points)
  // Conversion done ("" when none): e.g. "mm to m (x 0.001); y up to z up".
  std::string conversion;
  std::string normals;  // where the scan's normals came from: "file", "faces", "estimated", "none"
  double start_scale = 1.0;  // the start shape's scale: scan height / model height
  double heading = 0.0;      // chosen start heading about the vertical, rad
  int headings_tried = 0;
  int rounds = 0;             // closest-point rounds in all
  int solver_iterations = 0;  // Levenberg-Marquardt iterations in all
  double start_cost = 0.0;    // robust cost per point after the start alignment (before the fit), m^2
  double final_cost = 0.0;    // robust cost per point of the last round, m^2
  // Point-to-surface distances of the matched points at the end, m.
  double mean_residual = 0.0;
  double median_residual = 0.0;
  double max_residual = 0.0;
  std::vector<ScanSegmentResidual> segments;  // every segment with a surface, model order
  std::vector<std::string> warnings;

  // A few lines: points read, cropped and fitted, the conversion, cost, residuals, warnings.
  std::string BriefReport() const;
};

struct ScanFitResult {
  // The subject's model: the input model re-based at the fitted shape (model/shaped_model.h), with
  // its mesh; posed at `pose` it lies on the scan.
  LegModelDefinition subject;
  Eigen::VectorXd shape;  // the fitted shape parameters of the input model (its names), m
  LegPose pose;           // the fitted pose, in the (converted) scan frame
  ScanFitSummary summary;
  // The scan as fitted (converted frame, m) with each point's distance to the fitted surface (m;
  // NaN for floor points, +inf for points without a match), for pictures.
  std::vector<Eigen::Vector3d> points;
  std::vector<double> residuals;
};

// Fits `model` to `scan` (file comment; method in docs/METHODS.md). InputError naming scan.source
// for a scan in other units or axes than the options say, a scan with too few points near the
// model after the start alignment, or a leg without scan points; numerical outcomes are in the
// summary. options.Validate() first.
ScanFitResult FitModelToScan(const LegModel& model, const ScanCloud& scan, const ScanFitOptions& options = {});

// What the fit stage calls for `--scan`: ReadScanCloud(scan_path) then FitModelToScan; nothing is
// written.
ScanFitResult FitScanFile(const std::filesystem::path& scan_path, const LegModel& model,
                          const ScanFitOptions& options = {});

}  // namespace legtrack
