// Multi-camera calibration: OpenCV initialisation, camera graph, Ceres bundle adjustment and the
// diagnostics (calib/calibration.h). Ceres and OpenCV stay inside this file.
#include "calib/calibration.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <numeric>
#include <set>
#include <iomanip>
#include <sstream>

#include "core/csv.h"
#include "core/distortion.h"
#include "core/enum_names.h"
#include "core/error.h"
#include "core/parallel.h"
#include "core/text.h"

namespace legtrack {
namespace {

constexpr double kRadToDeg = 180.0 / M_PI;

// The target as identified 3-D points grouped into planar faces: a tag contributes its four
// corners (id = tag id, corner 0..3), a chessboard / ChArUco board its points (corner -1).
struct TargetPointInfo {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  std::string face;
  int id = 0;
  int corner = -1;
  int plane = 0;  // FindTargetPlanes' group: the planar views of the intrinsics' initialisation
};

// One corner observation of the prepared problem.
struct Observation {
  int camera = 0;
  int instant = 0;
  int point = 0;  // index into Prepared::points
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();
};

struct Prepared {
  std::vector<std::string> frames;
  std::vector<TargetPointInfo> points;  // tags' corners (4 per tag, in tag order), then board points
  std::vector<Observation> observations;
  // points_seen[camera][instant]: number of target points of that camera at that instant. The
  // options count tags; a tag is 4 points, so thresholds compare with 4 x the option.
  std::vector<std::vector<int>> points_seen;
};

std::vector<TargetPointInfo> TargetPoints(const Target& target) {
  const TargetPlanes planes = FindTargetPlanes(target);
  std::vector<TargetPointInfo> points;
  for (size_t i = 0; i < target.tags.size(); ++i) {
    const PrintedTag& tag = target.tags[i];
    for (int k = 0; k < 4; ++k) points.push_back({tag.corners[k], tag.face, tag.id, k, planes.plane_of_tag[i]});
  }
  for (const TargetPoint& point : target.points) points.push_back({point.position, point.face, point.id, -1, 0});
  return points;
}

// "tag 3 corner 1" or "point 17", for messages.
std::string PointLabel(const TargetPointInfo& point) {
  if (point.corner < 0) return "point " + std::to_string(point.id);
  return "tag " + std::to_string(point.id) + " corner " + std::to_string(point.corner);
}

// Indices of the observations by (camera, instant).
std::map<std::pair<int, int>, std::vector<int>> GroupByView(const std::vector<Observation>& observations) {
  std::map<std::pair<int, int>, std::vector<int>> views;
  for (size_t k = 0; k < observations.size(); ++k) {
    views[{observations[k].camera, observations[k].instant}].push_back(static_cast<int>(k));
  }
  return views;
}

// The first `max_names` of `names`, and how many there are in all when that is more.
std::string JoinNames(const std::vector<std::string>& names, size_t max_names = 12) {
  if (names.size() <= max_names) return Join(names);
  return Join({names.begin(), names.begin() + max_names}) + ", ... (" + std::to_string(names.size()) + " in all)";
}

Prepared Prepare(const Target& target, const Detections& detections, std::vector<std::string>* warnings) {
  if (detections.cameras.empty() || (detections.NumTags() == 0 && detections.NumPoints() == 0)) {
    ThrowInputError("detections", "no detections at all (" + CountOf(detections.cameras.size(), "camera") +
                                      ", 0 tags)",
                    "Check that the images show the target and that the target YAML's family (" +
                        std::string(TagFamilyToString(target.family)) + ") matches the printed tags");
  }
  Prepared p;
  p.frames = TimeInstants(detections);
  p.points = TargetPoints(target);
  std::map<int, int> point_of_id;  // board point id -> index into p.points
  for (size_t i = 4 * target.tags.size(); i < p.points.size(); ++i) point_of_id[p.points[i].id] = static_cast<int>(i);
  std::map<std::string, int> instant_of;
  for (size_t i = 0; i < p.frames.size(); ++i) instant_of[p.frames[i]] = static_cast<int>(i);
  int unknown = 0;
  p.points_seen.assign(detections.cameras.size(), std::vector<int>(p.frames.size(), 0));
  std::set<std::string> names;
  for (size_t c = 0; c < detections.cameras.size(); ++c) {
    const CameraDetections& cd = detections.cameras[c];
    if (!names.insert(cd.name).second) ThrowInputError("detections", "camera '" + cd.name + "' listed twice");
    if (cd.image_width <= 0 || cd.image_height <= 0) {
      ThrowInputError("detections, camera '" + cd.name + "'", "image size unknown or not positive");
    }
    int camera_tags = 0;
    for (const FrameDetections& fd : cd.frames) {
      const int instant = instant_of.at(fd.frame);
      std::set<int> ids;
      for (const TagDetection& det : fd.tags) {
        const int tag = target.FindTag(det.id);
        if (tag < 0) {
          ++unknown;
          continue;
        }
        if (!ids.insert(det.id).second) {
          ThrowInputError("detections, camera '" + cd.name + "', frame '" + fd.frame + "'",
                          "tag id " + std::to_string(det.id) + " detected twice in one image",
                          "Two printed tags share an id, or the scene holds another copy of the target");
        }
        p.points_seen[c][instant] += 4;
        ++camera_tags;
        for (int k = 0; k < 4; ++k) p.observations.push_back({static_cast<int>(c), instant, 4 * tag + k, det.corners[k]});
      }
      std::set<int> point_ids;
      for (const PointDetection& det : fd.points) {
        const auto it = point_of_id.find(det.id);
        if (it == point_of_id.end()) {
          ++unknown;
          continue;
        }
        if (!point_ids.insert(det.id).second) {
          ThrowInputError("detections, camera '" + cd.name + "', frame '" + fd.frame + "'",
                          "point id " + std::to_string(det.id) + " detected twice in one image",
                          "Detect again: a detection file lists each board corner once per image");
        }
        ++p.points_seen[c][instant];
        ++camera_tags;
        p.observations.push_back({static_cast<int>(c), instant, it->second, det.pixel});
      }
    }
    if (camera_tags == 0) {
      ThrowInputError("detections, camera '" + cd.name + "'",
                      "no detections of the target's tags in any of its " + CountOf(cd.frames.size(), "frame"),
                      "Every camera of the rig must see the target; check its images, or leave the camera's "
                      "folder out of the run");
    }
  }
  if (unknown > 0 && warnings != nullptr) {
    warnings->push_back(std::to_string(unknown) + " detected tags or points have ids the target does not hold; ignored");
  }
  if (warnings != nullptr) {
    std::vector<std::string> single;
    for (size_t i = 0; i < p.frames.size(); ++i) {
      int n = 0;
      for (size_t c = 0; c < detections.cameras.size(); ++c) n += p.points_seen[c][i] > 0;
      if (n == 1) single.push_back(p.frames[i]);
    }
    if (!single.empty()) {
      warnings->push_back(std::to_string(single.size()) +
                          " time instants are seen by one camera only (they help that camera's intrinsics, "
                          "not the extrinsics): " +
                          JoinNames(single));
    }
  }
  return p;
}

// A plane frame per planar group of the target (FindTargetPlanes: by geometry, not face names), each
// group's corners in 2-D.
struct FacePlane {
  Eigen::Vector3d origin;
  Eigen::Vector3d e1, e2;
};

std::map<int, FacePlane> FacePlanes(const std::vector<TargetPointInfo>& target_points) {
  std::map<int, std::vector<Eigen::Vector3d>> points;
  for (const TargetPointInfo& point : target_points) points[point.plane].push_back(point.position);
  std::map<int, FacePlane> planes;
  for (const auto& [face, pts] : points) {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const auto& x : pts) mean += x;
    mean /= static_cast<double>(pts.size());
    Eigen::MatrixXd a(pts.size(), 3);
    for (size_t i = 0; i < pts.size(); ++i) a.row(i) = (pts[i] - mean).transpose();
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeThinV);
    const Eigen::VectorXd s = svd.singularValues();
    // Not planar (a board's points off their plane): no planar views from this group.
    if (s(2) > 1e-2 * std::max(1e-9, s(0))) continue;
    planes[face] = {mean, svd.matrixV().col(0), svd.matrixV().col(1)};
  }
  return planes;
}

cv::Mat CameraMatrix(const Camera& c) {
  return (cv::Mat_<double>(3, 3) << c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
}
cv::Mat DistortionMat(const Camera& c) {
  return (cv::Mat_<double>(1, 5) << c.distortion.k1, c.distortion.k2, c.distortion.p1, c.distortion.p2,
          c.distortion.k3);
}

// Per camera intrinsics from its planar face views (cv::calibrateCamera; `planes`: FacePlanes of the
// target's points). Returns false with *why.
bool InitializeIntrinsics(const Prepared& p, const std::map<int, FacePlane>& planes, int camera,
                          const CalibrationOptions& options, Camera* cam, int* num_views, std::string* why) {
  std::map<std::pair<int, int>, std::vector<int>> groups;  // (instant, plane) -> observations
  for (size_t k = 0; k < p.observations.size(); ++k) {
    const Observation& o = p.observations[k];
    if (o.camera != camera) continue;
    const int plane = p.points[o.point].plane;
    if (planes.count(plane) == 0) continue;
    groups[{o.instant, plane}].push_back(static_cast<int>(k));
  }
  std::vector<std::vector<cv::Point3f>> object_points;
  std::vector<std::vector<cv::Point2f>> image_points;
  for (const auto& [key, indices] : groups) {
    if (static_cast<int>(indices.size()) < 4 * options.min_face_tags) continue;
    const FacePlane& plane = planes.at(key.second);
    std::vector<cv::Point3f> obj;
    std::vector<cv::Point2f> img;
    for (int k : indices) {
      const Observation& o = p.observations[k];
      const Eigen::Vector3d d = p.points[o.point].position - plane.origin;
      obj.emplace_back(static_cast<float>(d.dot(plane.e1)), static_cast<float>(d.dot(plane.e2)), 0.0f);
      img.emplace_back(static_cast<float>(o.pixel.x()), static_cast<float>(o.pixel.y()));
    }
    object_points.push_back(obj);
    image_points.push_back(img);
  }
  *num_views = static_cast<int>(object_points.size());
  if (options.max_planar_views > 0 && *num_views > options.max_planar_views) {
    std::vector<std::vector<cv::Point3f>> obj_kept;
    std::vector<std::vector<cv::Point2f>> img_kept;
    for (int i = 0; i < options.max_planar_views; ++i) {
      const size_t j = static_cast<size_t>(i) * object_points.size() / options.max_planar_views;
      obj_kept.push_back(object_points[j]);
      img_kept.push_back(image_points[j]);
    }
    object_points = std::move(obj_kept);
    image_points = std::move(img_kept);
  }
  if (*num_views < options.min_planar_views) {
    *why = CountOf(*num_views, "planar view") + " (images with >= " + CountOf(options.min_face_tags, "tag") +
           " of one plane of the target), needs >= " + std::to_string(options.min_planar_views);
    return false;
  }
  int flags = 0;
  if (!options.intrinsics.estimate_k3) flags |= cv::CALIB_FIX_K3;
  if (!options.intrinsics.estimate_tangential) flags |= cv::CALIB_ZERO_TANGENT_DIST;
  if (!options.intrinsics.estimate_radial) flags |= cv::CALIB_FIX_K1 | cv::CALIB_FIX_K2;
  if (!options.intrinsics.estimate_principal_point) flags |= cv::CALIB_FIX_PRINCIPAL_POINT;
  cv::Mat k, dist;
  std::vector<cv::Mat> rvecs, tvecs;
  double rms = 0;
  try {
    rms = cv::calibrateCamera(object_points, image_points, cv::Size(cam->width, cam->height), k, dist, rvecs, tvecs,
                              flags);
  } catch (const cv::Exception& e) {
    *why = std::string("cv::calibrateCamera failed: ") + e.what();
    return false;
  }
  if (!std::isfinite(rms) || k.at<double>(0, 0) <= 0 || k.at<double>(1, 1) <= 0) {
    *why = "cv::calibrateCamera gave no usable intrinsics";
    return false;
  }
  cam->fx = k.at<double>(0, 0);
  cam->fy = k.at<double>(1, 1);
  cam->cx = k.at<double>(0, 2);
  cam->cy = k.at<double>(1, 2);
  Vector5d d = Vector5d::Zero();
  for (int i = 0; i < std::min<int>(5, static_cast<int>(dist.total())); ++i) d(i) = dist.at<double>(i);
  cam->distortion = Distortion::FromVector(d);
  return true;
}

Rigid3d FromRvecTvec(const cv::Mat& rvec, const cv::Mat& tvec) {
  const Eigen::Vector3d r(rvec.at<double>(0), rvec.at<double>(1), rvec.at<double>(2));
  const Eigen::Vector3d t(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2));
  return Rigid3d::FromRotationVector(r, t);
}

// cam_from_target from one view's observations; false when PnP fails or fits badly.
bool SolveViewPose(const Prepared& p, const std::vector<Observation>& obs, const std::vector<int>& indices,
                   const Camera& cam, Rigid3d* cam_from_target) {
  std::vector<cv::Point3d> obj;
  std::vector<cv::Point2d> img;
  for (int k : indices) {
    const Eigen::Vector3d& x = p.points[obs[k].point].position;
    obj.emplace_back(x.x(), x.y(), x.z());
    img.emplace_back(obs[k].pixel.x(), obs[k].pixel.y());
  }
  cv::Mat rvec, tvec;
  try {
    // SQPnP: a global solver for planar and non-planar point sets alike; then an LM refinement.
    if (!cv::solvePnP(obj, img, CameraMatrix(cam), DistortionMat(cam), rvec, tvec, false, cv::SOLVEPNP_SQPNP)) {
      return false;
    }
    cv::solvePnPRefineLM(obj, img, CameraMatrix(cam), DistortionMat(cam), rvec, tvec);
  } catch (const cv::Exception&) {
    return false;
  }
  *cam_from_target = FromRvecTvec(rvec, tvec);
  // Sanity: in front and a plausible fit (10 px RMS: far above noise, far below a wrong pose).
  double sum = 0;
  Camera c = cam;
  c.cam_from_world = *cam_from_target;
  for (size_t i = 0; i < obj.size(); ++i) {
    Eigen::Vector2d pixel;
    if (!c.Project(Eigen::Vector3d(obj[i].x, obj[i].y, obj[i].z), &pixel)) return false;
    sum += (pixel - Eigen::Vector2d(img[i].x, img[i].y)).squaredNorm();
  }
  return std::sqrt(sum / static_cast<double>(obj.size())) < 10.0;
}

// Lowest z of the target's points in its own frame: the plane that rests on the floor.
double TargetFloorZ(const Prepared& p) {
  double z = std::numeric_limits<double>::infinity();
  for (const TargetPointInfo& point : p.points) z = std::min(z, point.position.z());
  return z;
}

// Re-expresses `state` in the world frame of `options` and returns the defining instant.
int ApplyWorldFrame(const Prepared& p, const CalibrationOptions& options,
                    CalibrationState* state) {
  int instant = -1;
  Rigid3d world_from_target_there;
  if (!options.world.floor_frame.empty()) {
    const auto it = std::find(state->frames.begin(), state->frames.end(), options.world.floor_frame);
    if (it == state->frames.end()) {
      ThrowInputError("--floor-frame", "frame '" + options.world.floor_frame + "' is in no camera's detections",
                      "Name a frame (image file stem) in which the target lies on the floor");
    }
    instant = static_cast<int>(it - state->frames.begin());
    if (!state->world_from_target[instant]) {
      ThrowInputError("--floor-frame", "frame '" + options.world.floor_frame + "' gives no pose of the target",
                      "No camera sees >= " + CountOf(options.min_pnp_tags, "tag") +
                          " there; choose another floor frame");
    }
    world_from_target_there = Rigid3d(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, -TargetFloorZ(p)));
  } else {
    for (size_t i = 0; i < state->frames.size() && instant < 0; ++i) {
      if (state->world_from_target[i] && p.points_seen[0][i] >= 4 * options.min_pnp_tags) instant = static_cast<int>(i);
    }
    for (size_t i = 0; i < state->frames.size() && instant < 0; ++i) {
      if (state->world_from_target[i]) instant = static_cast<int>(i);
    }
    LEGTRACK_CHECK(instant >= 0) << "no target pose at all";
  }
  const Rigid3d new_from_old = world_from_target_there * state->world_from_target[instant]->Inverse();
  const Rigid3d old_from_new = new_from_old.Inverse();
  for (Camera& c : state->cameras) c.cam_from_world = c.cam_from_world * old_from_new;
  for (auto& pose : state->world_from_target) {
    if (pose) pose = new_from_old * *pose;
  }
  state->world_from_target[instant] = world_from_target_there;  // exactly, not up to rounding
  return instant;
}

// ---------------------------------------------------------------------------------------------------
// Bundle adjustment.

// Reprojection of a target-frame corner: target pose (angle-axis, t) -> world, camera pose
// (angle-axis, t) -> camera, then core/camera.h's pinhole + OpenCV distortion (core/distortion.h,
// the camera model's own formula). Residual: projected minus observed, pixels. Automatic
// derivatives: the functor is the formula itself, so its Jacobian cannot drift from it (Ceres' own
// bundle adjustment examples do the same); it costs ~2 us per corner and iteration, far inside the
// 10 s budget (bench/calibration_bench.cc).
struct ReprojectionError {
  ReprojectionError(const Eigen::Vector3d& point_in_target, const Eigen::Vector2d& observed)
      : point_in_target_(point_in_target), observed_(observed) {}

  template <typename T>
  bool operator()(const T* intrinsics, const T* cam_from_world, const T* world_from_target, T* residual) const {
    const T x_target[3] = {T(point_in_target_.x()), T(point_in_target_.y()), T(point_in_target_.z())};
    T x_world[3], x_cam[3];
    ceres::AngleAxisRotatePoint(world_from_target, x_target, x_world);
    for (int i = 0; i < 3; ++i) x_world[i] += world_from_target[3 + i];
    ceres::AngleAxisRotatePoint(cam_from_world, x_world, x_cam);
    for (int i = 0; i < 3; ++i) x_cam[i] += cam_from_world[3 + i];
    const T x = x_cam[0] / x_cam[2], y = x_cam[1] / x_cam[2];
    T xd, yd;
    DistortNormalized(intrinsics + 4, x, y, &xd, &yd);  // (k1, k2, p1, p2, k3): IntrinsicsVector's order
    residual[0] = intrinsics[0] * xd + intrinsics[2] - T(observed_.x());
    residual[1] = intrinsics[1] * yd + intrinsics[3] - T(observed_.y());
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector3d& point_in_target, const Eigen::Vector2d& observed) {
    return new ceres::AutoDiffCostFunction<ReprojectionError, 2, 9, 6, 6>(
        new ReprojectionError(point_in_target, observed));
  }

  Eigen::Vector3d point_in_target_;
  Eigen::Vector2d observed_;
};

using Block9 = std::array<double, 9>;
using Block6 = std::array<double, 6>;

Block6 PoseBlock(const Rigid3d& pose) {
  const Eigen::Vector3d r = pose.RotationVector();
  return {r.x(), r.y(), r.z(), pose.translation.x(), pose.translation.y(), pose.translation.z()};
}
Rigid3d PoseFromBlock(const Block6& b) {
  return Rigid3d::FromRotationVector(Eigen::Vector3d(b[0], b[1], b[2]), Eigen::Vector3d(b[3], b[4], b[5]));
}

struct Parameters {
  std::vector<Block9> intrinsics;
  std::vector<Block6> cam_from_world;
  std::vector<Block6> world_from_target;
  std::vector<bool> has_pose;

  explicit Parameters(const CalibrationState& s) {
    for (const Camera& c : s.cameras) {
      const Vector9d v = c.IntrinsicsVector();
      Block9 b;
      for (int i = 0; i < 9; ++i) b[i] = v(i);
      intrinsics.push_back(b);
      cam_from_world.push_back(PoseBlock(c.cam_from_world));
    }
    for (const auto& pose : s.world_from_target) {
      world_from_target.push_back(pose ? PoseBlock(*pose) : Block6{});
      has_pose.push_back(pose.has_value());
    }
  }
  void WriteTo(CalibrationState* s) const {
    for (size_t c = 0; c < s->cameras.size(); ++c) {
      Vector9d v;
      for (int i = 0; i < 9; ++i) v(i) = intrinsics[c][i];
      s->cameras[c].SetIntrinsicsVector(v);
      s->cameras[c].cam_from_world = PoseFromBlock(cam_from_world[c]);
    }
    for (size_t i = 0; i < world_from_target.size(); ++i) {
      if (has_pose[i]) s->world_from_target[i] = PoseFromBlock(world_from_target[i]);
    }
  }
};

// Indices into the 9-vector that stay constant under `options` (for a camera not fully fixed).
std::vector<int> ConstantIntrinsics(const IntrinsicsModelOptions& o) {
  // A mask, not vector::insert of initializer lists (GCC 12 warns falsely on those).
  const bool estimate[9] = {true, true, o.estimate_principal_point, o.estimate_principal_point, o.estimate_radial,
                            o.estimate_radial, o.estimate_tangential, o.estimate_tangential, o.estimate_k3};
  std::vector<int> constant;
  for (int i = 0; i < 9; ++i)
    if (!estimate[i]) constant.push_back(i);
  return constant;
}

int NumThreads(int n) { return n > 0 ? n : DefaultThreadCount(); }

Eigen::Vector2d Residual(const Prepared& p, const Observation& o, const Parameters& params) {
  const ReprojectionError f(p.points[o.point].position, o.pixel);
  Eigen::Vector2d r;
  f(params.intrinsics[o.camera].data(), params.cam_from_world[o.camera].data(),
    params.world_from_target[o.instant].data(), r.data());
  return r;
}

class BundleAdjuster {
 public:
  BundleAdjuster(const Target& target, const Prepared& prepared, const CalibrationOptions& options,
                 std::vector<bool> fixed_intrinsics, int world_instant)
      : target_(target),
        p_(prepared),
        options_(options),
        fixed_intrinsics_(std::move(fixed_intrinsics)),
        world_instant_(world_instant),
        loss_(options.huber_scale_px) {}

  // Builds the problem over the observations with use[k] (and a pose at their instant).
  std::unique_ptr<ceres::Problem> Build(Parameters* params, const std::vector<bool>& use) {
    ceres::Problem::Options po;
    po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;  // one shared Huber loss, owned here
    auto problem = std::make_unique<ceres::Problem>(po);
    for (size_t k = 0; k < p_.observations.size(); ++k) {
      const Observation& o = p_.observations[k];
      if (!use[k] || !params->has_pose[o.instant]) continue;
      problem->AddResidualBlock(ReprojectionError::Create(p_.points[o.point].position, o.pixel), &loss_,
                                params->intrinsics[o.camera].data(), params->cam_from_world[o.camera].data(),
                                params->world_from_target[o.instant].data());
    }
    const std::vector<int> constant = ConstantIntrinsics(options_.intrinsics);
    for (size_t c = 0; c < params->intrinsics.size(); ++c) {
      double* block = params->intrinsics[c].data();
      if (!problem->HasParameterBlock(block)) continue;
      if (fixed_intrinsics_[c] || constant.size() == 9) {
        problem->SetParameterBlockConstant(block);
      } else if (!constant.empty()) {
        problem->SetManifold(block, new ceres::SubsetManifold(9, constant));
      }
    }
    // The gauge: the world-defining target pose is the world frame itself.
    double* world_block = params->world_from_target[world_instant_].data();
    if (problem->HasParameterBlock(world_block)) problem->SetParameterBlockConstant(world_block);
    return problem;
  }

  ceres::Solver::Summary Solve(ceres::Problem* problem, Parameters* params) {
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::DENSE_SCHUR;
    // Target poses first: eliminated by the Schur complement, leaving the cameras' 15 x N system.
    auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
    for (size_t i = 0; i < params->world_from_target.size(); ++i) {
      double* b = params->world_from_target[i].data();
      if (problem->HasParameterBlock(b)) ordering->AddElementToGroup(b, 0);
    }
    for (size_t c = 0; c < params->intrinsics.size(); ++c) {
      for (double* b : {params->intrinsics[c].data(), params->cam_from_world[c].data()}) {
        if (problem->HasParameterBlock(b)) ordering->AddElementToGroup(b, 1);
      }
    }
    so.linear_solver_ordering = ordering;
    so.max_num_iterations = options_.max_iterations;
    so.function_tolerance = options_.function_tolerance;
    so.parameter_tolerance = options_.parameter_tolerance;
    so.gradient_tolerance = 1e-14;
    so.num_threads = NumThreads(options_.num_threads);
    so.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(so, problem, &summary);
    return summary;
  }

 private:
  const Target& target_;
  const Prepared& p_;
  const CalibrationOptions& options_;
  std::vector<bool> fixed_intrinsics_;
  int world_instant_;
  ceres::HuberLoss loss_;
};

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  const size_t n = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + n, v.end());
  return v[n];
}

// Per camera robust sigma of the residual coordinates: 1.4826 MAD.
std::vector<double> RobustSigmas(const Prepared& p, const Parameters& params,
                                 const std::vector<bool>& use, int num_cameras) {
  std::vector<std::vector<double>> coords(num_cameras);
  for (size_t k = 0; k < p.observations.size(); ++k) {
    const Observation& o = p.observations[k];
    if (!use[k] || !params.has_pose[o.instant]) continue;
    const Eigen::Vector2d r = Residual(p, o, params);
    coords[o.camera].push_back(r.x());
    coords[o.camera].push_back(r.y());
  }
  std::vector<double> sigmas(num_cameras, 0.0);
  for (int c = 0; c < num_cameras; ++c) {
    const double m = Median(coords[c]);
    std::vector<double> dev;
    for (double x : coords[c]) dev.push_back(std::abs(x - m));
    sigmas[c] = 1.4826 * Median(dev);
  }
  return sigmas;
}

// Covariance of each camera's parameters, scaled by the estimated residual variance.
std::vector<CameraUncertainty> ComputeUncertainty(ceres::Problem* problem, Parameters* params,
                                                  const std::vector<std::string>& names, double variance,
                                                  int num_threads) {
  std::vector<CameraUncertainty> out(names.size());
  ceres::Covariance::Options co;
  co.num_threads = num_threads;
  // The gauge is fixed (a constant target pose), so the Jacobian has full column rank; SPARSE_QR
  // handles the block-sparse structure of hundreds of target poses cheaply.
  co.algorithm_type = ceres::SPARSE_QR;
  ceres::Covariance covariance(co);
  std::vector<std::pair<const double*, const double*>> blocks;
  for (size_t c = 0; c < names.size(); ++c) {
    out[c].camera = names[c];
    const double* a = params->intrinsics[c].data();
    const double* b = params->cam_from_world[c].data();
    if (problem->HasParameterBlock(a)) blocks.emplace_back(a, a);
    if (problem->HasParameterBlock(b)) blocks.emplace_back(b, b);
  }
  if (!covariance.Compute(blocks, problem)) return out;
  for (size_t c = 0; c < names.size(); ++c) {
    const double* a = params->intrinsics[c].data();
    const double* b = params->cam_from_world[c].data();
    if (!problem->HasParameterBlock(a) || !problem->HasParameterBlock(b)) continue;
    Eigen::Matrix<double, 9, 9, Eigen::RowMajor> ci;
    Eigen::Matrix<double, 6, 6, Eigen::RowMajor> cp;
    if (!covariance.GetCovarianceBlock(a, a, ci.data()) || !covariance.GetCovarianceBlock(b, b, cp.data())) continue;
    ci *= variance;
    cp *= variance;
    CameraUncertainty& u = out[c];
    u.valid = true;
    u.intrinsics_covariance = ci;
    u.fx_px = std::sqrt(std::max(0.0, ci(0, 0)));
    u.fy_px = std::sqrt(std::max(0.0, ci(1, 1)));
    u.cx_px = std::sqrt(std::max(0.0, ci(2, 2)));
    u.cy_px = std::sqrt(std::max(0.0, ci(3, 3)));
    for (int i = 0; i < 5; ++i) u.distortion(i) = std::sqrt(std::max(0.0, ci(4 + i, 4 + i)));
    for (int i = 0; i < 3; ++i) u.rotation_deg(i) = std::sqrt(std::max(0.0, cp(i, i))) * kRadToDeg;
    // Camera centre C = -R(r)^T t: its Jacobian by central differences (smooth, 6 columns).
    Eigen::Matrix<double, 3, 6> J;
    const Block6& pose = params->cam_from_world[c];
    for (int j = 0; j < 6; ++j) {
      Block6 plus = pose, minus = pose;
      const double h = 1e-6;
      plus[j] += h;
      minus[j] -= h;
      const Rigid3d tp = PoseFromBlock(plus), tm = PoseFromBlock(minus);
      const Eigen::Vector3d cp_plus = -(tp.rotation.transpose() * tp.translation);
      const Eigen::Vector3d cp_minus = -(tm.rotation.transpose() * tm.translation);
      J.col(j) = (cp_plus - cp_minus) / (2 * h);
    }
    const Eigen::Matrix3d cc = J * cp * J.transpose();
    for (int i = 0; i < 3; ++i) u.centre_mm(i) = std::sqrt(std::max(0.0, cc(i, i))) * 1000.0;
  }
  return out;
}

double ConvexHullCoverage(const std::vector<cv::Point2f>& points, int width, int height) {
  if (points.size() < 3) return 0;
  std::vector<cv::Point2f> hull;
  cv::convexHull(points, hull);
  return cv::contourArea(hull) / (static_cast<double>(width) * height);
}

WandCheck RunWandCheck(const Prepared& p, const CalibrationState& state,
                       const std::vector<bool>& use) {
  WandCheck wand;
  // (instant, target point) -> observations.
  std::map<std::pair<int, int>, std::vector<int>> by_corner;
  for (size_t k = 0; k < p.observations.size(); ++k) {
    if (!use[k]) continue;
    const Observation& o = p.observations[k];
    by_corner[{o.instant, o.point}].push_back(static_cast<int>(k));
  }
  struct Point {
    int point;
    Eigen::Vector3d x;
  };
  std::map<int, std::vector<Point>> per_instant;
  for (const auto& [key, indices] : by_corner) {
    std::set<int> cams;
    for (int k : indices) cams.insert(p.observations[k].camera);
    if (cams.size() < 2 || cams.size() != indices.size()) continue;
    std::vector<const Camera*> cameras;
    std::vector<Eigen::Vector2d> pixels;
    for (int k : indices) {
      cameras.push_back(&state.cameras[p.observations[k].camera]);
      pixels.push_back(p.observations[k].pixel);
    }
    Eigen::Vector3d x;
    if (TriangulatePoint(cameras, pixels, &x)) per_instant[key.first].push_back({key.second, x});
  }
  double sum = 0, sum2 = 0;
  for (const auto& [instant, points] : per_instant) {
    bool used = false;
    for (size_t a = 0; a < points.size(); ++a) {
      for (size_t b = a + 1; b < points.size(); ++b) {
        const TargetPointInfo& ta = p.points[points[a].point];
        const TargetPointInfo& tb = p.points[points[b].point];
        if (ta.plane == tb.plane) continue;  // different planes of the target, as for its faces
        const double truth = (ta.position - tb.position).norm();
        const double measured = (points[a].x - points[b].x).norm();
        const double e = (measured - truth) * 1000.0;
        ++wand.num_distances;
        used = true;
        sum += std::abs(e);
        sum2 += e * e;
        if (std::abs(e) > wand.max_abs_error_mm) {
          wand.max_abs_error_mm = std::abs(e);
          std::ostringstream s;
          s << "frame " << p.frames[instant] << ": " << PointLabel(ta) << " - " << PointLabel(tb) << ", true " << FormatDouble(truth * 1000) << " mm, measured "
            << FormatDouble(measured * 1000) << " mm";
          wand.worst = s.str();
        }
      }
    }
    wand.num_instants += used;
  }
  if (wand.num_distances > 0) {
    wand.mean_abs_error_mm = sum / wand.num_distances;
    wand.rms_error_mm = std::sqrt(sum2 / wand.num_distances);
  } else {
    std::set<int> planes;
    for (const TargetPointInfo& point : p.points) planes.insert(point.plane);
    wand.not_applicable = planes.size() <= 1
                              ? "the target is flat: the check measures distances between corners on different "
                                "planes of the target (the faces of a cube)"
                              : "no two corners on different planes of the target were triangulated at one instant "
                                "(each needs >= 2 cameras seeing it)";
  }
  return wand;
}

// The target's pose at one instant from a subset of cameras (cameras fixed), started at `pose`.
bool FitTargetPose(const Prepared& p, const std::vector<int>& indices, Parameters* params,
                   Block6* pose) {
  ceres::Problem::Options po;
  ceres::Problem problem(po);
  for (int k : indices) {
    const Observation& o = p.observations[k];
    problem.AddResidualBlock(ReprojectionError::Create(p.points[o.point].position, o.pixel), nullptr,
                             params->intrinsics[o.camera].data(), params->cam_from_world[o.camera].data(),
                             pose->data());
    problem.SetParameterBlockConstant(params->intrinsics[o.camera].data());
    problem.SetParameterBlockConstant(params->cam_from_world[o.camera].data());
  }
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = 50;
  so.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  return summary.IsSolutionUsable();
}

std::vector<TimeOffsetEstimate> EstimateTimeOffsets(const Prepared& p,
                                                    const CalibrationOptions& options, Parameters* params,
                                                    const std::vector<bool>& use,
                                                    const std::vector<std::string>& names) {
  const auto views = GroupByView(p.observations);
  const int num_instants = static_cast<int>(p.frames.size());
  std::vector<TimeOffsetEstimate> out;
  for (size_t c = 0; c < names.size(); ++c) {
    TimeOffsetEstimate est;
    est.camera = names[c];
    double sum_dv = 0, sum_vv = 0;
    std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> samples;  // (d, v)
    for (int i = 1; i + 1 < num_instants; ++i) {
      if (!params->has_pose[i - 1] || !params->has_pose[i + 1] || !params->has_pose[i]) continue;
      if (p.points_seen[c][i] < 4 * options.min_pnp_tags) continue;
      std::vector<int> mine, others;
      std::set<int> other_cameras;
      for (size_t o = 0; o < names.size(); ++o) {
        const auto it = views.find({static_cast<int>(o), i});
        if (it == views.end()) continue;
        for (int k : it->second) {
          if (!use[k]) continue;
          if (o == c) {
            mine.push_back(k);
          } else {
            others.push_back(k);
            other_cameras.insert(static_cast<int>(o));
          }
        }
      }
      if (mine.size() < 4u * options.min_pnp_tags || others.size() < 4u * options.min_pnp_tags) continue;
      Block6 alone = params->world_from_target[i], rest = params->world_from_target[i];
      if (!FitTargetPose(p, mine, params, &alone) || !FitTargetPose(p, others, params, &rest)) continue;
      const Eigen::Vector3d d = Eigen::Vector3d(alone[3], alone[4], alone[5]) - Eigen::Vector3d(rest[3], rest[4], rest[5]);
      const Eigen::Vector3d v = 0.5 * (Eigen::Vector3d(params->world_from_target[i + 1][3], params->world_from_target[i + 1][4],
                                                       params->world_from_target[i + 1][5]) -
                                       Eigen::Vector3d(params->world_from_target[i - 1][3], params->world_from_target[i - 1][4],
                                                       params->world_from_target[i - 1][5]));
      samples.emplace_back(d, v);
      sum_dv += d.dot(v);
      sum_vv += v.dot(v);
    }
    est.num_instants = static_cast<int>(samples.size());
    if (samples.size() >= 5 && sum_vv > 0) {
      est.offset_frames = sum_dv / sum_vv;
      double sum_e2 = 0;
      for (const auto& [d, v] : samples) sum_e2 += (d - v * est.offset_frames).squaredNorm();
      const double sigma2 = sum_e2 / (3.0 * samples.size() - 1.0);
      est.standard_error_frames = std::sqrt(sigma2 / sum_vv);
      est.offset_seconds = options.frame_rate > 0 ? est.offset_frames / options.frame_rate : 0.0;
      est.suspicious = std::abs(est.offset_frames) > options.time_offset_sigmas * est.standard_error_frames &&
                       std::abs(est.offset_frames) > options.min_time_offset_frames;
    }
    out.push_back(est);
  }
  return out;
}

std::string Fixed(double x, int digits) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << x;
  return s.str();
}

// IntrinsicsPlausibilityOptions' checks of one estimated camera: warnings, and the reasons it cannot be
// right (*unusable).
void CheckPlausibility(const Camera& cam, const Camera& initial, const CameraUncertainty* u,
                       const std::vector<cv::Point2f>& observed, const IntrinsicsPlausibilityOptions& o,
                       std::vector<std::string>* warnings, std::vector<std::string>* unusable) {
  const std::string name = "camera " + cam.name;
  const std::string size = std::to_string(cam.width) + "x" + std::to_string(cam.height);
  const std::string fix_hint =
      "add views (the target at several distances and tilts, over the whole image, and moved about far "
      "more), or keep the principal point of the initialisation (--fix-principal-point) or the "
      "intrinsics from another calibration (--fixed-intrinsics RIG.yaml)";
  auto not_usable = [&](const std::string& w) {
    warnings->push_back(w);
    unusable->push_back(w);
  };
  if (!(cam.cx >= -0.5 && cam.cx <= cam.width - 0.5 && cam.cy >= -0.5 && cam.cy <= cam.height - 0.5)) {
    not_usable(name + ": its principal point (" + Fixed(cam.cx, 1) + ", " + Fixed(cam.cy, 1) +
               ") px lies outside its " + size + " image: these views do not determine its intrinsics; " + fix_hint);
  }
  const double fx_change = cam.fx / initial.fx - 1, fy_change = cam.fy / initial.fy - 1;
  if (std::abs(fx_change) > o.max_focal_change || std::abs(fy_change) > o.max_focal_change) {
    warnings->push_back(name + ": its focal length moved from (" + Fixed(initial.fx, 1) + ", " + Fixed(initial.fy, 1) +
                        ") px at the initialisation to (" + Fixed(cam.fx, 1) + ", " + Fixed(cam.fy, 1) + ") px (" +
                        Fixed(100 * fx_change, 0) + " %, " + Fixed(100 * fy_change, 0) + " %; warning beyond " +
                        Fixed(100 * o.max_focal_change, 0) + " %): the views may not determine it; " + fix_hint);
  }
  if (u != nullptr && u->valid) {
    const double f_sd = std::max(u->fx_px / cam.fx, u->fy_px / cam.fy);
    if (f_sd > o.max_focal_sd_fraction) {
      not_usable(name + ": its focal length is undetermined: standard deviation " + Fixed(u->fx_px, 1) + ", " +
                 Fixed(u->fy_px, 1) + " px = " + Fixed(100 * f_sd, 1) + " % of it (limit " +
                 Fixed(100 * o.max_focal_sd_fraction, 1) + " %); " + fix_hint);
    }
    const double c_sd = std::max(u->cx_px / cam.width, u->cy_px / cam.height);
    if (c_sd > o.max_principal_point_sd_fraction) {
      not_usable(name + ": its principal point is undetermined: standard deviation " + Fixed(u->cx_px, 1) + ", " +
                 Fixed(u->cy_px, 1) + " px = " + Fixed(100 * c_sd, 1) + " % of the image size (limit " +
                 Fixed(100 * o.max_principal_point_sd_fraction, 1) + " %); " + fix_hint);
    }
  }
  // The distortion's inverse over the image.
  std::vector<cv::Point2f> hull;
  if (observed.size() >= 3) cv::convexHull(observed, hull);
  int inside = 0, outside = 0, checked = 0;
  Eigen::Vector2d first_inside, first_outside;
  for (int row = 0; row < o.check_rows; ++row) {
    for (int col = 0; col < o.check_cols; ++col) {
      const Eigen::Vector2d p(col * (cam.width - 1.0) / (o.check_cols - 1), row * (cam.height - 1.0) / (o.check_rows - 1));
      ++checked;
      if (cam.PixelToNormalized(p).IsUsable()) continue;
      const bool in = hull.size() >= 3 && cv::pointPolygonTest(hull, cv::Point2f(static_cast<float>(p.x()),
                                                                                  static_cast<float>(p.y())), false) >= 0;
      if (in && inside++ == 0) first_inside = p;
      if (!in && outside++ == 0) first_outside = p;
    }
  }
  auto at = [&](const Eigen::Vector2d& p) {
    return "pixel (" + Fixed(p.x(), 0) + ", " + Fixed(p.y(), 0) + "), " + ImageRegionName(p, cam.width, cam.height);
  };
  if (inside > 0) {
    not_usable(name + ": its lens distortion cannot be inverted at " + std::to_string(inside) + " of " +
               CountOf(checked, "pixel") + " checked inside the region the target was seen in (e.g. " + at(first_inside) +
               "): the fitted distortion folds over; calibrate without k3 (no --estimate-k3), " + fix_hint);
  }
  if (outside > 0) {
    warnings->push_back(name + ": its lens distortion cannot be inverted at " + std::to_string(outside) + " of " +
                        CountOf(checked, "pixel") + " checked outside the region the target was seen in (e.g. " +
                        at(first_outside) + "): no ray can be traced from there; move the target into that part of "
                        "the image and calibrate again, or calibrate without k3 (no --estimate-k3)");
  }
}

}  // namespace

namespace {
constexpr EnumName<CalibrationTermination> kCalibrationTerminationNames[] = {
    {CalibrationTermination::kConverged, "converged"},
    {CalibrationTermination::kNoConvergence, "no_convergence"},
    {CalibrationTermination::kFailure, "failure"}};
}  // namespace

const char* CalibrationTerminationToString(CalibrationTermination termination) {
  return EnumToName(kCalibrationTerminationNames, termination);
}

CalibrationTermination StringToCalibrationTermination(const std::string& name, const std::string& where) {
  return EnumFromName(kCalibrationTerminationNames, name, where, "calibration termination");
}

bool CalibrationSummary::IsSolutionUsable() const {
  return termination != CalibrationTermination::kFailure && std::isfinite(rms_px) && num_observations > 0 &&
         unusable_because.empty();
}

std::string CalibrationSummary::BriefReport() const {
  // Costs and RMS to 4 significant digits on the terminal (the report YAML keeps every digit).
  auto significant = [](double x) {
    std::ostringstream t;
    t << std::setprecision(4) << x;
    return t.str();
  };
  std::ostringstream s;
  s << "calibration: " << CalibrationTerminationToString(termination) << ", " << CountOf(iterations, "iteration") << ", cost "
    << significant(initial_cost) << " -> " << significant(final_cost) << ", RMS " << significant(initial_rms_px)
    << " -> " << significant(rms_px) << " px over " << CountOf(num_observations, "corner") << ", "
    << CountOf(num_outliers, "outlier") << " rejected, " << CountOf(num_cameras, "camera") << ", "
    << CountOf(num_instants, "instant") << ", ";
  if (!max_pixel_sigma_camera.empty()) {
    s << "pixel sd from the intrinsics up to " << FormatDouble(std::round(max_pixel_sigma_px * 1000) / 1000)
      << " px over the whole image (" << max_pixel_sigma_camera << "), "
      << FormatDouble(std::round(max_pixel_sigma_observed_px * 1000) / 1000) << " px over the observed regions, ";
  }
  s << "solve "
    << FormatDouble(std::round(solve_seconds * 1000) / 1000) << " s (initialisation "
    << FormatDouble(std::round(initialization_seconds * 1000) / 1000) << " s, covariance "
    << FormatDouble(std::round(covariance_seconds * 1000) / 1000) << " s, diagnostics "
    << FormatDouble(std::round(diagnostics_seconds * 1000) / 1000) << " s)";
  return s.str();
}

void CalibrationOptions::Validate() const {
  const CalibrationOptions& o = *this;
  auto fail = [](const std::string& field, const std::string& rule) {
    ThrowInputError("calibration option '" + field + "'", rule);
  };
  if (o.min_face_tags < 1) fail("min_face_tags", "must be >= 1");
  if (o.min_pnp_tags < 1) fail("min_pnp_tags", "must be >= 1");
  if (o.min_planar_views < 2) fail("min_planar_views", "must be >= 2");
  if (o.max_planar_views < 0) fail("max_planar_views", "must be >= 0 (0: all)");
  if (o.max_planar_views > 0 && o.max_planar_views < o.min_planar_views) {
    fail("max_planar_views", "must be 0 or >= min_planar_views");
  }
  if (!(o.huber_scale_px > 0)) fail("huber_scale_px", "must be > 0");
  if (!(o.outlier_sigmas > 0)) fail("outlier_sigmas", "must be > 0");
  if (!(o.min_outlier_px >= 0)) fail("min_outlier_px", "must be >= 0");
  if (o.max_iterations < 1) fail("max_iterations", "must be >= 1");
  if (!(o.function_tolerance > 0)) fail("function_tolerance", "must be > 0");
  if (!(o.parameter_tolerance > 0)) fail("parameter_tolerance", "must be > 0");
  if (o.num_threads < 0) fail("num_threads", "must be >= 0");
  if (o.num_worst_observations < 0) fail("num_worst_observations", "must be >= 0");
  if (!(o.frame_rate >= 0)) fail("frame_rate", "must be >= 0");
  if (!(o.time_offset_sigmas > 0)) fail("time_offset_sigmas", "must be > 0");
  if (!(o.min_time_offset_frames > 0)) fail("min_time_offset_frames", "must be > 0");
  if (o.min_views_warning < 1) fail("min_views_warning", "must be >= 1");
  if (!(o.min_coverage_warning >= 0 && o.min_coverage_warning <= 1)) fail("min_coverage_warning", "must be in [0, 1]");
  if (!(o.plausibility.max_focal_change > 0)) fail("plausibility.max_focal_change", "must be > 0");
  if (!(o.plausibility.max_focal_sd_fraction > 0)) fail("plausibility.max_focal_sd_fraction", "must be > 0");
  if (!(o.plausibility.max_principal_point_sd_fraction > 0)) {
    fail("plausibility.max_principal_point_sd_fraction", "must be > 0");
  }
  if (o.plausibility.check_cols < 2 || o.plausibility.check_rows < 2) {
    fail("plausibility.check_cols/check_rows", "must be >= 2");
  }
  o.pixel_uncertainty.Validate();
}

void CheckTargetPlanes(const Target& target, const std::string& where, int min_face_tags) {
  if (target.IsPointTarget()) return;  // one flat board
  const TargetPlanes planes = FindTargetPlanes(target);
  const int largest = planes.tags_in_plane.empty()
                          ? 0
                          : *std::max_element(planes.tags_in_plane.begin(), planes.tags_in_plane.end());
  if (largest >= min_face_tags) return;
  ThrowInputError(where,
                  "no plane of the target holds >= " + CountOf(min_face_tags, "tag") + ": its " +
                      CountOf(target.tags.size(), "tag") + " lie in " + CountOf(planes.num_planes, "plane") +
                      " (at most " + CountOf(largest, "tag") + " in one), so no view of it is a planar view for the "
                      "intrinsics' initialisation",
                  "Check the tags' corners in the target file (tags of one flat face share a plane), use a target "
                  "with flat faces of several tags (a cube, a board), or give every camera's intrinsics with "
                  "--fixed-intrinsics RIG.yaml");
}

std::vector<std::string> TimeInstants(const Detections& detections) {
  std::set<std::string> names;
  for (const auto& c : detections.cameras)
    for (const auto& f : c.frames) names.insert(f.frame);
  return {names.begin(), names.end()};
}

bool TriangulatePoint(const std::vector<const Camera*>& cameras, const std::vector<Eigen::Vector2d>& pixels,
                      Eigen::Vector3d* point_in_world) {
  if (cameras.size() < 2 || cameras.size() != pixels.size()) return false;
  // Linear: x (r3 . X + t3) - (r1 . X + t1) = 0 per undistorted normalised coordinate.
  Eigen::MatrixXd a(2 * cameras.size(), 4);
  for (size_t i = 0; i < cameras.size(); ++i) {
    const UndistortResult n = cameras[i]->PixelToNormalized(pixels[i]);
    if (!n.IsUsable()) return false;
    Eigen::Matrix<double, 3, 4> P;
    P << cameras[i]->cam_from_world.rotation, cameras[i]->cam_from_world.translation;
    a.row(2 * i) = n.normalized.x() * P.row(2) - P.row(0);
    a.row(2 * i + 1) = n.normalized.y() * P.row(2) - P.row(1);
  }
  for (int r = 0; r < a.rows(); ++r) a.row(r).normalize();
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeFullV);
  const Eigen::Vector4d h = svd.matrixV().col(3);
  if (std::abs(h(3)) < 1e-12) return false;
  Eigen::Vector3d x = h.head<3>() / h(3);
  // Gauss-Newton on the reprojection error (the linear solution weighs cameras by depth).
  for (int iter = 0; iter < 10; ++iter) {
    Eigen::Matrix3d jtj = Eigen::Matrix3d::Zero();
    Eigen::Vector3d jtr = Eigen::Vector3d::Zero();
    for (size_t i = 0; i < cameras.size(); ++i) {
      Eigen::Vector2d pixel;
      Matrix23d J;
      if (!cameras[i]->Project(x, &pixel, &J)) return false;
      const Eigen::Vector2d r = pixel - pixels[i];
      jtj += J.transpose() * J;
      jtr += J.transpose() * r;
    }
    const Eigen::Vector3d step = jtj.ldlt().solve(-jtr);
    x += step;
    if (step.norm() < 1e-12) break;
  }
  // Nearly parallel rays: the triangulation is meaningless.
  if (svd.singularValues()(2) < 1e-9 || !x.allFinite()) return false;
  *point_in_world = x;
  return true;
}

CalibrationState InitializeCalibration(const Target& target, const Detections& detections,
                                       const CalibrationOptions& options, const Rig* fixed_intrinsics,
                                       std::vector<std::string>* warnings) {
  options.Validate();
  const Prepared p = Prepare(target, detections, warnings);
  const int num_cameras = static_cast<int>(detections.cameras.size());
  const int num_instants = static_cast<int>(p.frames.size());
  CalibrationState state;
  state.frames = p.frames;
  state.world_from_target.assign(num_instants, std::nullopt);

  // 1. Intrinsics.
  bool all_fixed = true;
  for (const CameraDetections& cd : detections.cameras) {
    all_fixed = all_fixed && fixed_intrinsics != nullptr && fixed_intrinsics->Find(cd.name) != nullptr;
  }
  if (!all_fixed) CheckTargetPlanes(target, "target", options.min_face_tags);
  const std::map<int, FacePlane> planes = FacePlanes(p.points);
  for (int c = 0; c < num_cameras; ++c) {
    const CameraDetections& cd = detections.cameras[c];
    Camera cam;
    cam.name = cd.name;
    cam.width = cd.image_width;
    cam.height = cd.image_height;
    const Camera* given = fixed_intrinsics != nullptr ? fixed_intrinsics->Find(cd.name) : nullptr;
    if (given != nullptr) {
      if (given->width != cam.width || given->height != cam.height) {
        ThrowInputError("--fixed-intrinsics, camera '" + cd.name + "'",
                        "image size " + std::to_string(given->width) + "x" + std::to_string(given->height) +
                            " differs from the detections' " + std::to_string(cam.width) + "x" +
                            std::to_string(cam.height));
      }
      cam.SetIntrinsicsVector(given->IntrinsicsVector());
    } else {
      int views = 0;
      std::string why;
      if (!InitializeIntrinsics(p, planes, c, options, &cam, &views, &why)) {
        ThrowInputError("camera '" + cd.name + "'", "cannot initialise its intrinsics: " + why,
                        "Add views in which this camera sees a face of the target (>= " +
                            CountOf(options.min_face_tags, "tag") + " of one plane) head-on, or give its "
                            "intrinsics with --fixed-intrinsics RIG.yaml");
      }
    }
    state.cameras.push_back(cam);
  }

  // 2. Per view PnP.
  const auto views = GroupByView(p.observations);
  std::vector<std::vector<std::optional<Rigid3d>>> cam_from_target(num_cameras,
                                                                   std::vector<std::optional<Rigid3d>>(num_instants));
  int failed = 0;
  for (const auto& [key, indices] : views) {
    if (p.points_seen[key.first][key.second] < 4 * options.min_pnp_tags) continue;
    Rigid3d pose;
    if (SolveViewPose(p, p.observations, indices, state.cameras[key.first], &pose)) {
      cam_from_target[key.first][key.second] = pose;
    } else {
      ++failed;
    }
  }
  if (failed > 0 && warnings != nullptr) {
    warnings->push_back(CountOf(failed, "view") + " gave no plausible PnP pose (left out of the initialisation)");
  }

  // 3. Camera graph and spanning tree.
  int reference = 0;
  if (!options.reference_camera.empty()) {
    reference = -1;
    for (int c = 0; c < num_cameras; ++c)
      if (detections.cameras[c].name == options.reference_camera) reference = c;
    if (reference < 0) ThrowInputError("--reference-camera", "no camera '" + options.reference_camera + "' in the detections");
  }
  struct Edge {
    int a, b, shared;
  };
  std::vector<Edge> edges;
  for (int a = 0; a < num_cameras; ++a) {
    for (int b = a + 1; b < num_cameras; ++b) {
      int shared = 0;
      for (int i = 0; i < num_instants; ++i) shared += cam_from_target[a][i] && cam_from_target[b][i];
      if (shared > 0) edges.push_back({a, b, shared});
    }
  }
  std::stable_sort(edges.begin(), edges.end(), [](const Edge& x, const Edge& y) { return x.shared > y.shared; });
  std::vector<int> parent(num_cameras);
  std::iota(parent.begin(), parent.end(), 0);
  std::function<int(int)> find = [&](int x) { return parent[x] == x ? x : parent[x] = find(parent[x]); };
  std::vector<std::vector<int>> tree(num_cameras);
  for (const Edge& e : edges) {
    const int ra = find(e.a), rb = find(e.b);
    if (ra == rb) continue;
    parent[ra] = rb;
    tree[e.a].push_back(e.b);
    tree[e.b].push_back(e.a);
  }
  std::map<int, std::vector<std::string>> groups;
  for (int c = 0; c < num_cameras; ++c) groups[find(c)].push_back(detections.cameras[c].name);
  if (groups.size() > 1) {
    std::string list;
    for (const auto& [root, names] : groups) list += (list.empty() ? "{" : " | {") + JoinNames(names) + "}";
    ThrowInputError("camera graph",
                    "the cameras form " + std::to_string(groups.size()) +
                        " groups that share no time instant with a target pose: " + list,
                    "Add views in which the target is seen by cameras of different groups at the same time "
                    "(each camera needs >= " + CountOf(options.min_pnp_tags, "tag") + " of it)");
  }
  // Breadth-first from the reference: cam_from_world with world = the reference camera's frame.
  std::vector<bool> done(num_cameras, false);
  std::vector<int> queue = {reference};
  done[reference] = true;
  state.cameras[reference].cam_from_world = Rigid3d::Identity();
  for (size_t q = 0; q < queue.size(); ++q) {
    const int a = queue[q];
    for (int b : tree[a]) {
      if (done[b]) continue;
      // cam_b_from_cam_a averaged over the shared instants (chordal mean rotation).
      Eigen::Matrix3d rsum = Eigen::Matrix3d::Zero();
      Eigen::Vector3d tsum = Eigen::Vector3d::Zero();
      int n = 0;
      for (int i = 0; i < num_instants; ++i) {
        if (!cam_from_target[a][i] || !cam_from_target[b][i]) continue;
        const Rigid3d b_from_a = *cam_from_target[b][i] * cam_from_target[a][i]->Inverse();
        rsum += b_from_a.rotation;
        tsum += b_from_a.translation;
        ++n;
      }
      const Rigid3d b_from_a(NearestRotation(rsum), tsum / n);
      state.cameras[b].cam_from_world = b_from_a * state.cameras[a].cam_from_world;
      done[b] = true;
      queue.push_back(b);
    }
  }

  // 4. Target poses from the best-seen view of each instant.
  int unposed = 0;
  for (int i = 0; i < num_instants; ++i) {
    int best = -1;
    for (int c = 0; c < num_cameras; ++c) {
      if (cam_from_target[c][i] && (best < 0 || p.points_seen[c][i] > p.points_seen[best][i])) best = c;
    }
    if (best < 0) {
      ++unposed;
      continue;
    }
    state.world_from_target[i] = state.cameras[best].cam_from_world.Inverse() * *cam_from_target[best][i];
  }
  if (unposed > 0 && warnings != nullptr) {
    warnings->push_back(CountOf(unposed, "time instant") + (unposed == 1 ? " has" : " have") +
                        " no target pose (no camera sees >= " + CountOf(options.min_pnp_tags, "tag") + " there): their corners are not used");
  }
  ApplyWorldFrame(p, options, &state);
  return state;
}

CalibrationResult CalibrateFrom(const Target& target, const Detections& detections, const CalibrationOptions& options,
                                const CalibrationState& initial, const Rig* fixed_intrinsics) {
  const auto start = std::chrono::steady_clock::now();
  options.Validate();
  CalibrationResult result;
  const Prepared p = Prepare(target, detections, &result.warnings);
  const int num_cameras = static_cast<int>(detections.cameras.size());
  LEGTRACK_CHECK(static_cast<int>(initial.cameras.size()) == num_cameras) << "one initial camera per detection camera";
  LEGTRACK_CHECK(initial.frames == p.frames) << "initial frames must be TimeInstants(detections)";
  std::vector<std::string> names;
  std::vector<bool> fixed(num_cameras, false);
  CalibrationState state = initial;
  for (int c = 0; c < num_cameras; ++c) {
    names.push_back(detections.cameras[c].name);
    LEGTRACK_CHECK(initial.cameras[c].name == names[c]) << "initial camera order must match the detections";
    const Camera* given = fixed_intrinsics != nullptr ? fixed_intrinsics->Find(names[c]) : nullptr;
    if (given != nullptr) {
      fixed[c] = true;
      state.cameras[c].SetIntrinsicsVector(given->IntrinsicsVector());
    }
  }
  const int world_instant = ApplyWorldFrame(p, options, &state);
  result.world_frame_instant = p.frames[world_instant];
  result.initial = state;

  Parameters params(state);
  std::vector<bool> use(p.observations.size(), true);
  BundleAdjuster adjuster(target, p, options, fixed, world_instant);
  auto rms_of = [&](const Parameters& prm, int camera) {
    double sum = 0;
    int n = 0;
    for (size_t k = 0; k < p.observations.size(); ++k) {
      const Observation& o = p.observations[k];
      if (!use[k] || !prm.has_pose[o.instant] || (camera >= 0 && o.camera != camera)) continue;
      sum += Residual(p, o, prm).squaredNorm();
      ++n;
    }
    return n > 0 ? std::sqrt(sum / n) : 0.0;
  };
  result.summary.initial_rms_px = rms_of(params, -1);
  std::vector<double> initial_camera_rms;
  for (int c = 0; c < num_cameras; ++c) initial_camera_rms.push_back(rms_of(params, c));

  const auto solve_start = std::chrono::steady_clock::now();
  auto problem = adjuster.Build(&params, use);
  ceres::Solver::Summary first = adjuster.Solve(problem.get(), &params);
  result.summary.initial_cost = first.initial_cost;
  // Outlier rejection (per camera robust sigma), then the final solve.
  const std::vector<double> sigmas = RobustSigmas(p, params, use, num_cameras);
  for (size_t k = 0; k < p.observations.size(); ++k) {
    const Observation& o = p.observations[k];
    if (!params.has_pose[o.instant]) continue;
    const double threshold = std::max(options.outlier_sigmas * sigmas[o.camera], options.min_outlier_px);
    if (Residual(p, o, params).norm() > threshold) use[k] = false;
  }
  problem = adjuster.Build(&params, use);
  ceres::Solver::Summary final_summary = adjuster.Solve(problem.get(), &params);
  result.summary.solve_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - solve_start).count();
  result.summary.iterations = static_cast<int>(first.iterations.size() + final_summary.iterations.size());
  result.summary.final_cost = final_summary.final_cost;
  result.summary.message = final_summary.message;
  result.summary.termination = final_summary.termination_type == ceres::CONVERGENCE
                                   ? CalibrationTermination::kConverged
                                   : final_summary.termination_type == ceres::NO_CONVERGENCE
                                         ? CalibrationTermination::kNoConvergence
                                         : CalibrationTermination::kFailure;
  if (result.summary.termination != CalibrationTermination::kFailure) params.WriteTo(&state);
  result.state = state;

  // Residuals and reports.
  std::vector<double> sum_cam(num_cameras, 0);
  std::vector<int> n_cam(num_cameras, 0), out_cam(num_cameras, 0);
  std::map<std::pair<int, int>, std::pair<double, int>> per_image;
  std::map<int, std::pair<double, int>> per_tag;
  std::vector<std::vector<cv::Point2f>> points(num_cameras);
  std::vector<std::vector<Eigen::Vector2d>> pixels(num_cameras);
  double sum_all = 0;
  for (size_t k = 0; k < p.observations.size(); ++k) {
    const Observation& o = p.observations[k];
    points[o.camera].emplace_back(static_cast<float>(o.pixel.x()), static_cast<float>(o.pixel.y()));
    pixels[o.camera].push_back(o.pixel);
    if (!params.has_pose[o.instant]) continue;
    ObservationResidual r;
    r.camera = names[o.camera];
    r.frame = p.frames[o.instant];
    r.tag_id = p.points[o.point].id;
    r.corner = p.points[o.point].corner;
    r.observed = o.pixel;
    r.residual = Residual(p, o, params);
    r.outlier = !use[k];
    result.observations.push_back(r);
    if (r.outlier) {
      ++out_cam[o.camera];
      continue;
    }
    const double e2 = r.residual.squaredNorm();
    sum_cam[o.camera] += e2;
    ++n_cam[o.camera];
    sum_all += e2;
    auto& img = per_image[{o.camera, o.instant}];
    img.first += e2;
    ++img.second;
    auto& tg = per_tag[r.tag_id];
    tg.first += e2;
    ++tg.second;
  }
  int total = 0, total_out = 0;
  for (int c = 0; c < num_cameras; ++c) {
    CameraReport cr;
    cr.camera = names[c];
    for (int i = 0; i < static_cast<int>(p.frames.size()); ++i) {
      cr.num_views += p.points_seen[c][i] > 0;
      cr.num_posed_views += p.points_seen[c][i] > 0 && params.has_pose[i];
    }
    cr.num_observations = n_cam[c];
    cr.num_outliers = out_cam[c];
    cr.rms_px = n_cam[c] > 0 ? std::sqrt(sum_cam[c] / n_cam[c]) : 0.0;
    cr.initial_rms_px = initial_camera_rms[c];
    cr.coverage = ConvexHullCoverage(points[c], state.cameras[c].width, state.cameras[c].height);
    total += n_cam[c];
    total_out += out_cam[c];
    result.cameras.push_back(cr);
    if (cr.num_posed_views == 1) {
      result.warnings.push_back("camera " + cr.camera +
                                " saw the target only once: its pose rests on one view; add views");
    } else if (cr.num_posed_views < options.min_views_warning) {
      result.warnings.push_back("camera " + cr.camera + ": only " + CountOf(cr.num_posed_views, "view") +
                                " with a target pose (want >= " + std::to_string(options.min_views_warning) +
                                "): add views");
    }
    const bool distortion_estimated =
        !fixed[c] && (options.intrinsics.estimate_radial || options.intrinsics.estimate_tangential ||
                      options.intrinsics.estimate_k3);
    if (cr.coverage < options.min_coverage_warning) {
      result.warnings.push_back(
          "camera " + cr.camera + ": corners cover only " + FormatDouble(std::round(cr.coverage * 1000) / 10) +
          "% of the image (convex hull): " +
          (distortion_estimated ? std::string("move the target towards the image's edges and corners, where the "
                                              "distortion is otherwise guessed")
                                : std::string("its distortion is not estimated here (") +
                                      (fixed[c] ? "fixed intrinsics" : "fixed by the options") +
                                      "), so only its pose rests on these views; fine if that distortion was "
                                      "measured over the whole image"));
    }
  }
  for (const auto& [key, v] : per_image) {
    result.images.push_back({names[key.first], p.frames[key.second], v.second, std::sqrt(v.first / v.second)});
  }
  for (const auto& [id, v] : per_tag) result.tags.push_back({id, v.second, std::sqrt(v.first / v.second)});
  result.summary.rms_px = total > 0 ? std::sqrt(sum_all / total) : 0.0;
  result.summary.num_observations = total;
  result.summary.num_outliers = total_out;
  result.summary.num_cameras = num_cameras;
  for (bool b : params.has_pose) result.summary.num_instants += b;
  if (total_out > 0) {
    result.warnings.push_back(CountOf(total_out, "corner") + " rejected as outliers (listed in the report)");
  }

  // Uncertainty: residual variance from the fit (sum r^2 / (m - n)), as Ceres assumes unit variance.
  auto seconds_since = [](std::chrono::steady_clock::time_point t) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
  };
  const auto covariance_start = std::chrono::steady_clock::now();
  if (options.compute_covariance && result.summary.termination != CalibrationTermination::kFailure) {
    const int m = problem->NumResiduals();
    const int n = problem->NumParameters();  // an upper bound on the free parameters
    const double variance = m > n ? 2.0 * final_summary.final_cost / (m - n) : 1.0;
    result.uncertainty =
        ComputeUncertainty(problem.get(), &params, names, variance, NumThreads(options.num_threads));
    for (int c = 0; c < num_cameras; ++c) {
      const CameraUncertainty& u = result.uncertainty[c];
      CameraPixelUncertainty pu =
          u.valid ? ComputePixelUncertainty(state.cameras[c], u.intrinsics_covariance, pixels[c], options.pixel_uncertainty)
                  : CameraPixelUncertainty{};
      pu.camera = names[c];
      const std::string warning = PixelUncertaintyWarning(pu, options.pixel_uncertainty);
      if (!warning.empty()) result.warnings.push_back(warning);
      if (pu.valid && pu.max_image_px > result.summary.max_pixel_sigma_px) {
        result.summary.max_pixel_sigma_px = pu.max_image_px;
        result.summary.max_pixel_sigma_camera = pu.camera;
      }
      if (pu.valid) {
        result.summary.max_pixel_sigma_observed_px = std::max(result.summary.max_pixel_sigma_observed_px, pu.max_observed_px);
      }
      result.pixel_uncertainty.push_back(std::move(pu));
    }
  }
  result.summary.covariance_seconds = seconds_since(covariance_start);
  if (result.summary.termination != CalibrationTermination::kFailure) {
    for (int c = 0; c < num_cameras; ++c) {
      if (fixed[c]) continue;
      const CameraUncertainty* u = c < static_cast<int>(result.uncertainty.size()) ? &result.uncertainty[c] : nullptr;
      CheckPlausibility(state.cameras[c], result.initial.cameras[c], u, points[c], options.plausibility,
                        &result.warnings, &result.summary.unusable_because);
    }
  }
  const auto diagnostics_start = std::chrono::steady_clock::now();
  result.wand = RunWandCheck(p, state, use);
  result.time_offsets = EstimateTimeOffsets(p, options, &params, use, names);
  for (const TimeOffsetEstimate& t : result.time_offsets) {
    if (!t.suspicious) continue;
    std::string w = "camera " + t.camera + ": likely time offset of " + FormatDouble(std::round(t.offset_frames * 100) / 100) +
                    " frames (+- " + FormatDouble(std::round(t.standard_error_frames * 100) / 100) + ")";
    if (options.frame_rate > 0) w += " = " + FormatDouble(std::round(t.offset_seconds * 1e5) / 1e5) + " s";
    result.warnings.push_back(w + ": its single-view target poses lag the others' along the target's motion; "
                                  "check the synchronisation");
  }

  result.summary.diagnostics_seconds = seconds_since(diagnostics_start);

  result.rig.cameras = state.cameras;
  if (options.world.floor_frame.empty()) {
    result.rig.world.kind = WorldFrameKind::kTarget;
    result.rig.world.description = "the target's frame in frame '" + result.world_frame_instant + "', the first in "
                                   "which camera '" + names[0] + "' sees it";
  } else {
    result.rig.world.kind = WorldFrameKind::kFloor;
    result.rig.world.description = "the floor: the target stands on it in frame '" + result.world_frame_instant +
                                   "'; x, y along the target's x, y there, z up, origin below the target's origin";
  }
  for (const CameraReport& cr : result.cameras) result.rig.summary.push_back({cr.camera, cr.rms_px, cr.num_observations});
  result.summary.total_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

CalibrationResult Calibrate(const Target& target, const Detections& detections, const CalibrationOptions& options,
                            const Rig* fixed_intrinsics) {
  const auto start = std::chrono::steady_clock::now();
  std::vector<std::string> warnings;
  const CalibrationState initial = InitializeCalibration(target, detections, options, fixed_intrinsics, &warnings);
  const double init_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  CalibrationResult result = CalibrateFrom(target, detections, options, initial, fixed_intrinsics);
  result.summary.initialization_seconds = init_seconds;
  // CalibrateFrom repeats Prepare's warnings; keep the initialisation's (a superset) first.
  std::vector<std::string> merged = warnings;
  for (const std::string& w : result.warnings)
    if (std::find(merged.begin(), merged.end(), w) == merged.end()) merged.push_back(w);
  result.warnings = merged;
  result.summary.total_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace legtrack
