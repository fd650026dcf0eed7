// The steps of model/scan_fit.h's fit, for scan_fit*.cc only (no PCL or Ceres types here).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/joints.h"
#include "model/kinematics.h"
#include "model/leg_model.h"
#include "model/scan_fit.h"

namespace legtrack::internal {

// The scan in the floor frame (metres, z up) with the floor cropped.
struct PreparedScan {
  std::vector<Eigen::Vector3d> points;   // every point read, converted
  std::vector<Eigen::Vector3d> normals;  // converted (rotated), one per point
  std::vector<int> kept;                 // indices of the points that are not floor
  std::vector<bool> floor;               // per point
  std::string conversion;                // "" when none
  int floor_points = 0;
};

// The model's zero-pose extent at the reference shape (pelvis frame): lowest and highest vertex z.
double ModelHeight(const LegModel& model);

// Units and axes checked (InputError naming scan.source when they disagree with the options, with
// what was detected and which option to set), converted, and the floor cropped.
PreparedScan PrepareScan(const LegModel& model, const ScanCloud& scan, const ScanFitOptions& options);

// The model surface point closest to a scan point.
struct SurfaceMatch {
  int scan_index = -1;
  int segment = -1;
  Eigen::Vector3d point_in_segment = Eigen::Vector3d::Zero();  // reference shape, segment frame
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();           // of the posed triangle, world, unit
  double distance = 0.0;                                       // point to surface, m
};

// Counts of a matching pass beside its matches.
struct MatchCounts {
  int far = 0;        // nearest surface farther than the gate
  int unmatched = 0;  // within the gate, but no triangle of compatible normal
};

// Closest points on the posed model surface (pcl::KdTreeFLANN over the posed vertices, then the
// triangles around the nearest vertices).
class SurfaceMatcher {
 public:
  explicit SurfaceMatcher(const LegModel& model);
  ~SurfaceMatcher();
  SurfaceMatcher(const SurfaceMatcher&) = delete;
  SurfaceMatcher& operator=(const SurfaceMatcher&) = delete;

  // Poses the surface at the state's pose and shape (UpdateKinematics done by the caller).
  void Update(const LegState& state);
  // Matches scan points `ids` within `gate` (m); normals compatible when |n_scan . n_tri| >=
  // cos_max (a zero scan normal is compatible with any triangle). Matches in ids order.
  MatchCounts Match(const PreparedScan& scan, const std::vector<int>& ids, double gate, double cos_max,
                    int threads, std::vector<SurfaceMatch>* matches) const;

 private:
  struct Impl;
  Impl* impl_;
};

// The fitted parameters.
struct FitState {
  PoseParameters pose = PoseParameters::Zero();  // kStoredParameters root, then the joints
  Eigen::VectorXd shape;
  Eigen::VectorXd start_shape;  // the start prior's target
};

enum class FitStage { kRigid, kPose, kShape };

struct RoundOutcome {
  double cost = 0.0;  // Ceres' final cost (1/2 sum of the loss), m^2
  int iterations = 0;
};

// One round's Levenberg-Marquardt solve on fixed matches (Ceres; point-to-plane, Huber loss, the
// shape priors, the joint limits and shape bounds).
RoundOutcome SolveRound(const LegModel& model, const PreparedScan& scan, const std::vector<SurfaceMatch>& matches,
                        FitStage stage, const ScanFitOptions& options, int threads, FitState* state);

// Huber loss rho(d^2) of a distance d at `scale` (Ceres' HuberLoss).
double HuberRho(double distance, double scale);

}  // namespace legtrack::internal
