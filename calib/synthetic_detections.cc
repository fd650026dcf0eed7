#include "calib/synthetic_detections.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <random>

#include "core/error.h"

namespace legtrack {

Detections MakeSyntheticDetections(const Target& target, const Rig& rig, const std::vector<std::string>& frames,
                                   const std::vector<Rigid3d>& world_from_target,
                                   const SyntheticDetectionOptions& options) {
  LEGTRACK_CHECK(frames.size() == world_from_target.size()) << "one frame name per pose";
  std::mt19937_64 rng(options.random_seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  Detections detections;
  detections.family = target.family;
  detections.detector_key = "synthetic";
  std::vector<const Camera*> cameras;
  for (const Camera& c : rig.cameras) cameras.push_back(&c);
  std::sort(cameras.begin(), cameras.end(), [](const Camera* a, const Camera* b) { return a->name < b->name; });
  for (const Camera* camera : cameras) {
    CameraDetections cd;
    cd.name = camera->name;
    cd.image_width = camera->width;
    cd.image_height = camera->height;
    const Eigen::Vector3d centre = camera->CentreInWorld();
    for (size_t i = 0; i < frames.size(); ++i) {
      FrameDetections fd;
      fd.frame = frames[i];
      fd.image = camera->name + "/" + frames[i] + ".png";
      for (const PrintedTag& tag : target.tags) {
        const Eigen::Vector3d bl = world_from_target[i] * tag.corners[0];
        const Eigen::Vector3d br = world_from_target[i] * tag.corners[1];
        const Eigen::Vector3d tl = world_from_target[i] * tag.corners[3];
        const Eigen::Vector3d normal = (br - bl).cross(tl - bl).normalized();
        const Eigen::Vector3d tag_centre =
            0.25 * (bl + br + tl + world_from_target[i] * tag.corners[2]);
        if (normal.dot((centre - tag_centre).normalized()) <= options.min_facing_cosine) continue;
        TagDetection det;
        det.id = tag.id;
        det.decision_margin = 100;
        bool ok = true;
        for (int k = 0; k < 4 && ok; ++k) {
          Eigen::Vector2d pixel;
          ok = camera->Project(world_from_target[i] * tag.corners[k], &pixel) &&
               camera->InImage(pixel, options.border_margin_px);
          det.corners[k] = pixel;
        }
        if (!ok) continue;
        for (auto& c : det.corners) c += options.noise_sigma_px * Eigen::Vector2d(noise(rng), noise(rng));
        fd.tags.push_back(det);
      }
      if (!fd.tags.empty()) cd.frames.push_back(fd);
    }
    std::sort(cd.frames.begin(), cd.frames.end(),
              [](const FrameDetections& a, const FrameDetections& b) { return a.frame < b.frame; });
    detections.cameras.push_back(cd);
  }
  return detections;
}

std::vector<Rigid3d> RandomTargetPoses(const RandomPosesOptions& options) {
  LEGTRACK_CHECK(options.num_poses >= 1);
  std::mt19937_64 rng(options.random_seed);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<Rigid3d> poses;
  for (int i = 0; i < options.num_poses; ++i) {
    Eigen::Vector3d position;
    for (int k = 0; k < 3; ++k) {
      position[k] = options.min_position[k] + uniform(rng) * (options.max_position[k] - options.min_position[k]);
    }
    Eigen::Quaterniond q(normal(rng), normal(rng), normal(rng), normal(rng));
    q.normalize();
    Eigen::Matrix3d rotation = q.toRotationMatrix();
    if (i == 0 && options.first_on_floor) {
      const double yaw = 2.0 * M_PI * uniform(rng);
      rotation = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      position.z() = options.floor_height;
    }
    poses.emplace_back(rotation, position);
  }
  return poses;
}

}  // namespace legtrack
