#include "capture/marker_kinematics.h"

namespace legtrack {

LegModelMarkerKinematics::LegModelMarkerKinematics(const LegModel& model) : model_(model), state_(model) {}

std::unique_ptr<MarkerKinematics> LegModelMarkerKinematics::Clone() const {
  return std::make_unique<LegModelMarkerKinematics>(model_);
}

int LegModelMarkerKinematics::num_markers() const { return model_.num_markers(); }

std::string LegModelMarkerKinematics::Describe() const { return "leg model twist chain (" + model_.name() + ")"; }

void LegModelMarkerKinematics::LinearizeMarkers(const PoseParameters& q, std::span<const int> marker_ids,
                                                std::span<Eigen::Vector3d> points_in_world,
                                                std::span<PointPoseJacobian> J_point_pose) {
  UpdateKinematics(model_, q, &state_);
  legtrack::LinearizeMarkers(model_, state_, marker_ids, RootJacobian::kStoredParameters, points_in_world,
                             J_point_pose);
}

}  // namespace legtrack
