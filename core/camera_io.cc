#include "core/camera_io.h"

#include <cmath>
#include <sstream>
#include <vector>

namespace legtrack {
namespace {

constexpr double kRotationTolerance = 1e-6;

std::string FormatNumber(double value) { return YamlNumber(value); }

}  // namespace

Camera ReadCamera(const YamlMap& entry) {
  Camera camera;
  camera.name = entry.Get<std::string>("name");
  if (camera.name.empty()) entry.Fail("name", "the camera name is empty", "Name every camera, e.g. 'left'");
  if (camera.name.find('/') != std::string::npos) {
    entry.Fail("name", "camera name '" + camera.name + "' contains '/'",
               "Camera names are folder names in image sessions; use letters, digits, '_' or '-'");
  }

  const std::vector<int> size = entry.Get<std::vector<int>>("image_size");
  if (size.size() != 2) {
    entry.Fail("image_size", "expected [width, height], found " + std::to_string(size.size()) + " numbers");
  }
  if (size[0] <= 0 || size[1] <= 0) {
    entry.Fail("image_size", "image size must be positive, got [" + std::to_string(size[0]) + ", " +
                                 std::to_string(size[1]) + "]");
  }
  camera.width = size[0];
  camera.height = size[1];

  const std::vector<double> K = entry.GetVector("K", 4);
  if (!(K[0] > 0.0) || !(K[1] > 0.0) || !std::isfinite(K[0]) || !std::isfinite(K[1])) {
    entry.Fail("K", "focal lengths fx, fy must be positive, got fx = " + FormatNumber(K[0]) +
                        ", fy = " + FormatNumber(K[1]),
               "K is [fx, fy, cx, cy] in pixels");
  }
  if (!std::isfinite(K[2]) || !std::isfinite(K[3])) entry.Fail("K", "the principal point must be finite");
  camera.fx = K[0];
  camera.fy = K[1];
  camera.cx = K[2];
  camera.cy = K[3];

  const std::vector<double> dist = entry.GetVector("dist", 5);
  for (double v : dist) {
    if (!std::isfinite(v)) entry.Fail("dist", "distortion coefficients must be finite");
  }
  camera.distortion = Distortion{dist[0], dist[1], dist[2], dist[3], dist[4]};

  const std::vector<double> r = entry.GetVector("R", 9);
  Eigen::Matrix3d R;
  R << r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8];
  if (!R.allFinite()) entry.Fail("R", "R must be finite");
  const double orthogonality = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  const double det = R.determinant();
  if (orthogonality > kRotationTolerance || std::abs(det - 1.0) > kRotationTolerance) {
    std::ostringstream problem;
    problem << "R is not a rotation: max |R^T R - I| = " << orthogonality << ", det R = " << det
            << " (allowed deviation " << kRotationTolerance << ")";
    entry.Fail("R", problem.str(),
               "R is the row-major 3x3 rotation of cam_from_world; write it with at least 7 significant digits");
  }
  const std::vector<double> t = entry.GetVector("t", 3);
  const Eigen::Vector3d translation(t[0], t[1], t[2]);
  if (!translation.allFinite()) entry.Fail("t", "t must be finite");
  camera.cam_from_world = Rigid3d(R, translation);

  entry.Finish();
  return camera;
}

void EmitCamera(YAML::Emitter& out, const Camera& camera) {
  const Eigen::Matrix3d& R = camera.cam_from_world.rotation;
  const Eigen::Vector3d& t = camera.cam_from_world.translation;
  const Distortion& d = camera.distortion;
  out << YAML::BeginMap;
  out << YAML::Key << "name" << YAML::Value << camera.name;
  out << YAML::Key << "image_size" << YAML::Value << YAML::Flow << YAML::BeginSeq << camera.width
      << camera.height << YAML::EndSeq;
  out << YAML::Key << "K" << YAML::Value;
  EmitNumberList(out, {camera.fx, camera.fy, camera.cx, camera.cy});
  out << YAML::Key << "dist" << YAML::Value;
  EmitNumberList(out, {d.k1, d.k2, d.p1, d.p2, d.k3});
  out << YAML::Key << "R" << YAML::Value;
  EmitNumberList(out, {R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0), R(2, 1), R(2, 2)});
  out << YAML::Key << "t" << YAML::Value;
  EmitNumberList(out, {t.x(), t.y(), t.z()});
  out << YAML::EndMap;
}

}  // namespace legtrack
