#include "capture/marker_kinematics.h"

#include "core/error.h"

namespace legtrack {

const std::vector<std::string>& MarkerKinematics::extra_coordinate_names() const {
  static const std::vector<std::string> kNone;
  return kNone;
}

void MarkerKinematics::LinearizeMarkersWithExtra(const PoseParameters& q, std::span<const double> extra,
                                                 std::span<const int> marker_ids, std::span<Eigen::Vector3d> points_in_world,
                                                 std::span<PointPoseJacobian> J_point_pose, std::span<double> J_point_extra) {
  LEGTRACK_CHECK(extra.empty() && J_point_extra.empty()) << Describe() << " has no extra coordinates";
  LinearizeMarkers(q, marker_ids, points_in_world, J_point_pose);
}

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

void LegModelMarkerKinematics::LinearizeJointCentres(const PoseParameters& q, std::span<const int> segments,
                                                     std::span<Eigen::Vector3d> centres_in_world,
                                                     std::span<PointPoseJacobian> J_point_pose) {
  LEGTRACK_CHECK(centres_in_world.empty() || centres_in_world.size() == segments.size());
  LEGTRACK_CHECK(J_point_pose.empty() || J_point_pose.size() == segments.size());
  UpdateKinematics(model_, q, &state_);
  for (size_t i = 0; i < segments.size(); ++i) {
    LEGTRACK_CHECK(segments[i] > 0 && segments[i] < model_.num_segments()) << "segment " << segments[i];
    Eigen::Vector3d p;
    PointPoseJacobian J;
    LinearizeSegmentPoint(model_, state_, segments[i], Eigen::Vector3d::Zero(), RootJacobian::kStoredParameters, &p,
                          J_point_pose.empty() ? nullptr : &J);
    if (!centres_in_world.empty()) centres_in_world[i] = p;
    if (!J_point_pose.empty()) J_point_pose[i] = J;
  }
}

}  // namespace legtrack
