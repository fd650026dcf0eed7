// Pose2Sim's triangulated keypoints (the TRC of ../shared/data/video/pose2sim_balancing) as the bench
// programs of the real-footage run read them (pose2sim_keypoints, pose2sim_reference_support), and
// the points of our leg model fitted to them: one copy for both.
#pragma once

#include <Eigen/Core>

#include <cctype>
#include <string>
#include <vector>

#include "capture/trc.h"
#include "core/error.h"
#include "model/leg_model.h"

namespace legtrack {

// The keypoints in the rig's world frame (z up): world (X, Y, Z) = TRC (Z, X, Y) (SOURCES.md).
struct Keypoints {
  MarkerRecording recording;
  Eigen::Vector3d At(int frame, const std::string& name) const {
    const Eigen::Vector3d& p = recording.Position(frame, recording.RequireMarker(name));
    return Eigen::Vector3d(p.z(), p.x(), p.y());
  }
};

inline Keypoints ReadKeypoints(const std::string& path) {
  TrcReadOptions options;
  options.up_axis = UpAxis::kZ;  // read unrotated; At() applies Pose2Sim's axes
  return Keypoints{ReadTrc(path, options)};
}

// One fitted point: a point in a segment's frame against a keypoint, with a weight.
struct KeypointTarget {
  int segment;
  Eigen::Vector3d point_in_segment;
  std::string keypoint;
  double weight;
};

// Hip (weight 0.3), knee and ankle centres (1), the heel and toe markers (0.5), both sides.
inline std::vector<KeypointTarget> KeypointTargets(const LegModel& model) {
  std::vector<KeypointTarget> targets;
  for (const char side : {'r', 'l'}) {
    const std::string s(1, side), up(1, static_cast<char>(std::toupper(side)));
    auto seg = [&](const std::string& name) {
      const int i = model.SegmentIndex(name + "_" + s);
      if (i < 0) ThrowInputError(model.name(), "no segment " + name + "_" + s, "use a legtrack-model model");
      return i;
    };
    auto marker = [&](const std::string& name) {
      const int i = model.MarkerIndex(up + name);
      if (i < 0) ThrowInputError(model.name(), "no marker " + up + name, "use a legtrack-model model");
      return model.marker(i).offset;
    };
    targets.push_back({seg("thigh"), Eigen::Vector3d::Zero(), up + "Hip", 0.3});
    targets.push_back({seg("shank"), Eigen::Vector3d::Zero(), up + "Knee", 1.0});
    targets.push_back({seg("talus"), Eigen::Vector3d::Zero(), up + "Ankle", 1.0});
    targets.push_back({seg("foot"), marker("HEE"), up + "Heel", 0.5});
    targets.push_back({seg("foot"), marker("TOE"), up + "BigToe", 0.5});
  }
  return targets;
}

}  // namespace legtrack
