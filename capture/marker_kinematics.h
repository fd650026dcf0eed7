// The kinematics the marker IK solves over: marker world positions and their 3 x 18 Jacobians for the
// 18 pose parameters (core/joints.h PoseParameters: pelvis_tx..tz, the rotation vector pelvis_rx..rz,
// then the 12 joint angles in kJointNames order), RootJacobian::kStoredParameters root columns.
//
// Two implementations:
// - LegModelMarkerKinematics: the LegModel's revolute twist chain (model/kinematics.h
//   LinearizeMarkers), what the tracker uses.
// - OsimChainKinematics (capture/osim_model.h): the exact OpenSim kinematics of an .osim (each
//   CustomJoint's SpatialTransform evaluated as OpenSim does, splines and all), with the same pelvis
//   frame, angle signs and marker indices as the LegModel read from the same file, so that IK on an
//   OpenSim model can be compared like with like with OpenSim's own IK.
//
// Marker indices are the LegModel's (model.marker(i)); both implementations of one model agree on
// them. A MarkerKinematics object holds per-pose buffers: not thread-safe, Clone() one per thread.
// Units: metres, radians.
#pragma once

#include <memory>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/joints.h"
#include "model/kinematics.h"
#include "model/leg_model.h"

namespace legtrack {

class MarkerKinematics {
 public:
  virtual ~MarkerKinematics() = default;
  // A fresh object with its own buffers (same model).
  virtual std::unique_ptr<MarkerKinematics> Clone() const = 0;
  // Number of markers (marker indices are 0..num_markers()-1, the LegModel's).
  virtual int num_markers() const = 0;
  // A short description for summaries ("leg model twist chain", "OpenSim chain of FILE").
  virtual std::string Describe() const = 0;
  // World positions of markers `marker_ids` at pose `q`, and (when `J_point_pose` is not empty) their
  // 3 x 18 Jacobians with kStoredParameters root columns. Output spans have ids.size() entries.
  virtual void LinearizeMarkers(const PoseParameters& q, std::span<const int> marker_ids,
                                std::span<Eigen::Vector3d> points_in_world,
                                std::span<PointPoseJacobian> J_point_pose) = 0;
  // The same for joint centres: the centre of the joint between each segment of `segments` (LegModel
  // segment indices, not the pelvis) and its parent, i.e. the origin of the joint's child frame, the
  // point a functional joint centre estimates (for OpenSim's walker knee, the knee frame origin that
  // moves with its coupled translations).
  virtual void LinearizeJointCentres(const PoseParameters& q, std::span<const int> segments,
                                     std::span<Eigen::Vector3d> centres_in_world,
                                     std::span<PointPoseJacobian> J_point_pose) = 0;

  // Extra coordinates: coordinates of the kinematics beyond the 18 pose parameters, nuisance
  // parameters of a conversion's IK (e.g. an .osim's lumbar joint carrying the trunk markers,
  // capture/osim_model.h OsimReadOptions::extra_coordinates); never part of a pose. None by default;
  // LinearizeMarkers and LinearizeJointCentres hold them at 0.
  virtual int num_extra_coordinates() const { return 0; }
  virtual const std::vector<std::string>& extra_coordinate_names() const;
  virtual std::vector<JointLimit> extra_coordinate_limits() const { return {}; }
  // True when marker `marker` moves with an extra coordinate (a trunk or arm marker): its LegModel
  // segment carries it at the extra coordinates' zero only, so the IK neither counts it for the gap
  // flags nor uses it for the starting pelvis pose.
  virtual bool MarkerMovesWithExtra(int marker) const {
    (void)marker;
    return false;
  }
  // LinearizeMarkers with the extra coordinates at `extra` (num_extra_coordinates() values), and
  // (when `J_point_extra` is not empty) their Jacobian: marker i's 3 x num_extra_coordinates() block
  // row-major from J_point_extra[3 i num_extra_coordinates()]. The default (no extra coordinates)
  // checks that `extra` is empty and calls LinearizeMarkers.
  virtual void LinearizeMarkersWithExtra(const PoseParameters& q, std::span<const double> extra,
                                         std::span<const int> marker_ids, std::span<Eigen::Vector3d> points_in_world,
                                         std::span<PointPoseJacobian> J_point_pose, std::span<double> J_point_extra);
};

// The LegModel's twist chain (reference shape). Keeps a reference to `model`: it must outlive this.
class LegModelMarkerKinematics final : public MarkerKinematics {
 public:
  explicit LegModelMarkerKinematics(const LegModel& model);
  std::unique_ptr<MarkerKinematics> Clone() const override;
  int num_markers() const override;
  std::string Describe() const override;
  void LinearizeMarkers(const PoseParameters& q, std::span<const int> marker_ids,
                        std::span<Eigen::Vector3d> points_in_world,
                        std::span<PointPoseJacobian> J_point_pose) override;
  // The segment frame origins (the LegModel puts each segment's origin at its proximal joint centre;
  // for a knee read from an .osim and approximated by a fixed axis, a point of that axis, not
  // OpenSim's knee frame origin).
  void LinearizeJointCentres(const PoseParameters& q, std::span<const int> segments,
                             std::span<Eigen::Vector3d> centres_in_world,
                             std::span<PointPoseJacobian> J_point_pose) override;

 private:
  const LegModel& model_;
  LegState state_;
};

}  // namespace legtrack
