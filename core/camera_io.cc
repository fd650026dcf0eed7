#include "core/camera_io.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <vector>

namespace legtrack {
namespace {

constexpr double kRotationTolerance = 1e-6;
// Plausible focal lengths relative to the image's larger side: 0.01 x (a field of view of ~178
// degrees) .. 1000 x (~0.06 degrees, a long telephoto on a small sensor). Beyond: a slip (units,
// an exponent), not a lens.
constexpr double kMinFocalPerSide = 0.01;
constexpr double kMaxFocalPerSide = 1000.0;
// Image sides up to this many pixels (larger than any camera sensor).
constexpr int kMaxImageSide = 100000;
// The principal point within this many image sizes of the image (a lens's axis meets its sensor; a
// shifted crop of a larger image still lies near it).
constexpr double kPrincipalPointImages = 1.0;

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
  if (size[0] > kMaxImageSide || size[1] > kMaxImageSide) {
    entry.Fail("image_size", "image size [" + std::to_string(size[0]) + ", " + std::to_string(size[1]) +
                                 "] is larger than any camera's (at most " + std::to_string(kMaxImageSide) + " a side)",
               "image_size is [width, height] in pixels");
  }
  camera.width = size[0];
  camera.height = size[1];

  const std::vector<double> K = entry.GetVector("K", 4);
  if (!(K[0] > 0.0) || !(K[1] > 0.0) || !std::isfinite(K[0]) || !std::isfinite(K[1])) {
    entry.Fail("K", "focal lengths fx, fy must be positive, got fx = " + FormatNumber(K[0]) +
                        ", fy = " + FormatNumber(K[1]),
               "K is [fx, fy, cx, cy] in pixels");
  }
  const double side = std::max(size[0], size[1]);
  for (int i = 0; i < 2; ++i) {
    if (K[i] < kMinFocalPerSide * side || K[i] > kMaxFocalPerSide * side) {
      entry.Fail("K", std::string(i == 0 ? "fx" : "fy") + " = " + FormatNumber(K[i]) +
                          " px is implausible for a " + std::to_string(size[0]) + "x" + std::to_string(size[1]) +
                          " image (expected " + FormatNumber(kMinFocalPerSide * side) + " .. " +
                          FormatNumber(kMaxFocalPerSide * side) + " px)",
                 "K is [fx, fy, cx, cy] in pixels (not millimetres, not normalised); check the value's exponent");
    }
  }
  if (!std::isfinite(K[2]) || !std::isfinite(K[3])) entry.Fail("K", "the principal point must be finite");
  if (std::abs(K[2] - 0.5 * size[0]) > (0.5 + kPrincipalPointImages) * size[0] ||
      std::abs(K[3] - 0.5 * size[1]) > (0.5 + kPrincipalPointImages) * size[1]) {
    entry.Fail("K", "principal point (" + FormatNumber(K[2]) + ", " + FormatNumber(K[3]) + ") px lies far outside the " +
                        std::to_string(size[0]) + "x" + std::to_string(size[1]) + " image",
               "K is [fx, fy, cx, cy] in pixels; a lens's principal point lies near the image centre");
  }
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
