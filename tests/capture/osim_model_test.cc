// The .osim reader against an independent forward kinematics written here from OpenSim's definitions
// (Simbody's FunctionBased mobilizer: X_FM = [R(a1,f1) R(a2,f2) R(a3,f3) | sum f_i a_i], offset
// frames by body-fixed XYZ Euler angles), on the shared models and on small synthetic files.
#include "capture/osim_model.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <map>
#include <pugixml.hpp>
#include <random>
#include <sstream>
#include <string>

#include "capture/marker_kinematics.h"
#include "capture/marker_set.h"
#include "core/atomic_file.h"
#include "core/hash.h"
#include "core/joints.h"
#include "model/kinematics.h"
#include "tests/jacobian_check.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;
using test::ErrorOf;
using test::ExpectJacobianNear;
using test::NumericJacobian;
using test::TempDir;
using test::WriteBytes;

constexpr double kDeg = M_PI / 180.0;

// ---------------------------------------------------------------------------------------------
// Independent forward kinematics of an OpenSim 4.x file (the layout of the shared models), pelvis
// body frame. Only the splines come from the library (OsimSpline, tested on its own below).

Vector3d ParseVec(const pugi::xml_node& n) {
  std::istringstream in(n.child_value());
  Vector3d v = Vector3d::Zero();
  in >> v.x() >> v.y() >> v.z();
  return v;
}

std::vector<double> ParseList(const pugi::xml_node& n) {
  std::istringstream in(n.child_value());
  std::vector<double> v;
  double x;
  while (in >> x) v.push_back(x);
  return v;
}

std::string Last(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  std::string s = slash == std::string::npos ? path : path.substr(slash + 1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.pop_back();
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.erase(s.begin());
  return s;
}

Matrix3d Euler(const Vector3d& e) {
  return (Eigen::AngleAxisd(e.x(), Vector3d::UnitX()) * Eigen::AngleAxisd(e.y(), Vector3d::UnitY()) *
          Eigen::AngleAxisd(e.z(), Vector3d::UnitZ()))
      .toRotationMatrix();
}

class ReferenceFk {
 public:
  // `nimble`: PolynomialFunction coefficients lowest power first, as Nimble's math::PolynomialFunction
  // evaluates what its OpenSim parser reads (capture/osim_model.h OsimFunctionReading::kNimble).
  explicit ReferenceFk(const std::filesystem::path& path, bool nimble = false) : nimble_(nimble) {
    EXPECT_TRUE(doc_.load_file(path.c_str()));
    const pugi::xml_node model = doc_.child("OpenSimDocument").child("Model");
    for (pugi::xml_node j : model.child("JointSet").child("objects").children()) {
      std::string child_body;
      Rigid3d offset;
      Frame(j, "socket_child_frame", &child_body, &offset);
      joints_[child_body] = j;
    }
    for (pugi::xml_node m : model.child("MarkerSet").child("objects").children("Marker")) {
      markers_[m.attribute("name").value()] = {Last(m.child_value("socket_parent_frame")), ParseVec(m.child("location"))};
    }
  }

  // pelvis_from_body at the coordinates q (others 0).
  Rigid3d PelvisFromBody(const std::string& body, const std::map<std::string, double>& q) const {
    if (body == "pelvis") return Rigid3d();
    const auto it = joints_.find(body);
    EXPECT_NE(it, joints_.end()) << body;
    const pugi::xml_node j = it->second;
    std::string parent, child;
    Rigid3d parent_offset, child_offset;
    Frame(j, "socket_parent_frame", &parent, &parent_offset);
    Frame(j, "socket_child_frame", &child, &child_offset);
    Rigid3d motion;
    const std::string type = j.name();
    if (type == "PinJoint") {
      const std::string c = j.child("coordinates").child("Coordinate").attribute("name").value();
      motion.rotation = Eigen::AngleAxisd(Value(q, c), Vector3d::UnitZ()).toRotationMatrix();
    } else if (type == "CustomJoint") {
      for (pugi::xml_node ta : j.child("SpatialTransform").children("TransformAxis")) {
        const std::string name = ta.attribute("name").value();
        const Vector3d axis = ParseVec(ta.child("axis")).normalized();
        const std::string c = Last(ta.child_value("coordinates"));
        pugi::xml_node f;
        for (pugi::xml_node n : ta.children()) {
          const std::string nn = n.name();
          if (nn != "coordinates" && nn != "axis" && n.type() == pugi::node_element) f = n;
        }
        const double v = Evaluate(f, c.empty() ? 0.0 : Value(q, c));
        if (name.rfind("rotation", 0) == 0) {
          motion.rotation = motion.rotation * Eigen::AngleAxisd(v, axis).toRotationMatrix();
        } else {
          motion.translation += v * axis;
        }
      }
    } else {
      EXPECT_EQ(type, "WeldJoint");
    }
    return PelvisFromBody(parent, q) * parent_offset * motion * child_offset.Inverse();
  }

  // A marker in the OpenSim pelvis body frame.
  Vector3d MarkerInPelvis(const std::string& name, const std::map<std::string, double>& q) const {
    const auto& [body, location] = markers_.at(name);
    return PelvisFromBody(body, q) * location;
  }
  // A joint's child frame origin (its centre) in the OpenSim pelvis body frame.
  Vector3d JointCentre(const std::string& child_body, const std::map<std::string, double>& q) const {
    std::string child;
    Rigid3d offset;
    Frame(joints_.at(child_body), "socket_child_frame", &child, &offset);
    return PelvisFromBody(child_body, q) * offset.translation;
  }
  const std::map<std::string, std::pair<std::string, Vector3d>>& markers() const { return markers_; }

 private:
  static double Value(const std::map<std::string, double>& q, const std::string& c) {
    const auto it = q.find(c);
    return it == q.end() ? 0.0 : it->second;
  }
  double Evaluate(const pugi::xml_node& f, double x) const {
    const std::string type = f.name();
    if (type == "Constant") return ParseList(f.child("value"))[0];
    if (type == "LinearFunction") {
      const auto c = ParseList(f.child("coefficients"));
      return c[0] * x + c[1];
    }
    if (type == "PolynomialFunction") {
      const auto c = ParseList(f.child("coefficients"));
      double y = 0;
      for (size_t i = 0; i < c.size(); ++i) {
        y += c[i] * std::pow(x, static_cast<double>(nimble_ ? i : c.size() - 1 - i));
      }
      return y;
    }
    if (type == "SimmSpline" || type == "NaturalCubicSpline") {
      return OsimSpline(ParseList(f.child("x")), ParseList(f.child("y"))).Value(x);
    }
    if (type == "MultiplierFunction") {
      const double scale = ParseList(f.child("scale"))[0];
      pugi::xml_node inner = f.child("function").first_child();
      return scale * Evaluate(inner, x);
    }
    ADD_FAILURE() << "function " << type;
    return 0;
  }
  static void Frame(const pugi::xml_node& j, const char* socket, std::string* body, Rigid3d* body_from_frame) {
    const std::string name = Last(j.child_value(socket));
    pugi::xml_node f = j.child("frames").find_child_by_attribute("name", name.c_str());
    if (!f) {
      *body = name;
      *body_from_frame = Rigid3d();
      return;
    }
    *body = Last(f.child_value("socket_parent"));
    *body_from_frame = Rigid3d(Euler(ParseVec(f.child("orientation"))), ParseVec(f.child("translation")));
  }

  bool nimble_ = false;
  pugi::xml_document doc_;
  std::map<std::string, pugi::xml_node> joints_;
  std::map<std::string, std::pair<std::string, Vector3d>> markers_;
};

// Our joint angles -> OpenSim coordinates, through a sign table written here.
std::map<std::string, double> OpenSimCoordinates(const JointAngles& angles, const std::map<std::string, int>& signs) {
  std::map<std::string, double> q;
  for (int j = 0; j < kNumJoints; ++j) {
    const std::string name(kJointNames[j]);
    const auto it = signs.find(name);
    q[name] = (it == signs.end() ? 1 : it->second) * angles[j];
  }
  return q;
}

struct SharedModel {
  const char* path;        // under mocap/
  std::map<std::string, int> signs;  // expected: our angle = sign x OpenSim's
};

const SharedModel kSharedModels[] = {
    {"opensim_subject01_walk/model/subject01_simbody.osim", {{"knee_angle_r", -1}, {"knee_angle_l", -1}}},
    {"addbio_opencap_subject4/Models/optimized_scale_and_markers.osim", {}},
    {"addbio_opencap_subject4/Models/manually_scaled.osim", {}},
};

JointAngles RandomAngles(std::mt19937* rng, bool knee_flexed) {
  std::uniform_real_distribution<double> u(-1.0, 1.0), pos(0.0, 1.0);
  JointAngles a;
  for (int side = 0; side < 2; ++side) {
    const int o = side * 6;
    a[o + 0] = 30 * kDeg * u(*rng);
    a[o + 1] = 15 * kDeg * u(*rng);
    a[o + 2] = 20 * kDeg * u(*rng);
    a[o + 3] = knee_flexed ? 70 * kDeg * pos(*rng) : 0.0;
    a[o + 4] = 20 * kDeg * u(*rng);
    a[o + 5] = 15 * kDeg * u(*rng);
  }
  return a;
}

// The markers' stacked 3N x 18 Jacobian of a kinematics at q, and the same by central differences.
Eigen::MatrixXd StackedMarkerJacobian(MarkerKinematics& kinematics, const PoseParameters& q, const std::vector<int>& ids) {
  std::vector<Vector3d> points(ids.size());
  std::vector<PointPoseJacobian> J(ids.size());
  kinematics.LinearizeMarkers(q, ids, points, J);
  Eigen::MatrixXd out(3 * ids.size(), kNumPoseParameters);
  for (size_t i = 0; i < ids.size(); ++i) out.middleRows<3>(3 * i) = J[i];
  return out;
}

Eigen::MatrixXd NumericMarkerJacobian(MarkerKinematics& kinematics, const PoseParameters& q, const std::vector<int>& ids) {
  const auto markers = [&](const Eigen::VectorXd& x) {
    std::vector<Vector3d> points(ids.size());
    kinematics.LinearizeMarkers(x, ids, points, {});
    Eigen::VectorXd out(3 * ids.size());
    for (size_t i = 0; i < ids.size(); ++i) out.segment<3>(3 * i) = points[i];
    return out;
  };
  return NumericJacobian(markers, q, Eigen::VectorXd::Constant(kNumPoseParameters, 1e-6));
}

class SharedOsim : public ::testing::TestWithParam<int> {};

TEST_P(SharedOsim, MarkersAndJointCentresMatchOpenSimKinematics) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  const SharedModel& sm = kSharedModels[GetParam()];
  const std::filesystem::path path = mocap / sm.path;
  OsimReadSummary summary;
  const LegModel model = ReadOsimLegModel(path, {}, &summary);
  std::printf("%s", summary.BriefReport().c_str());
  const ReferenceFk fk(path);
  const Rigid3d& pelvis_from_osim = summary.pelvis_from_opensim_pelvis;

  // Signs as expected for the family.
  for (const auto& rep : summary.joints) {
    const auto it = sm.signs.find(rep.joint);
    EXPECT_EQ(rep.sign, it == sm.signs.end() ? 1 : it->second) << rep.joint;
    EXPECT_EQ(rep.exact, rep.joint.rfind("knee", 0) != 0) << rep.joint;
  }
  ASSERT_EQ(summary.approximations.size(), 2u);
  double knee_bound = 0;
  for (const auto& a : summary.approximations) {
    knee_bound = std::max({knee_bound, a.max_proximal_deviation, a.max_distal_deviation, a.max_further_deviation});
    // gait2354's knee moves in a plane (about 1 mm off a fixed axis); the walker knee of Lai-Arnold
    // also rotates the tibia about its long axis with flexion, which no fixed axis follows.
    EXPECT_LT(a.max_proximal_deviation, 0.008) << a.joint;
    EXPECT_LT(a.max_distal_deviation, 0.008) << a.joint;
    EXPECT_LT(a.max_further_deviation, 0.015) << a.joint;
  }
  // Every lower-body marker kept, the others listed.
  EXPECT_EQ(summary.markers_kept.size() + summary.markers_dropped.size(), fk.markers().size());
  for (const auto& [name, body] : summary.markers_dropped) {
    EXPECT_TRUE(body == "torso" || body.rfind("humerus", 0) == 0 || body.rfind("radius", 0) == 0 ||
                body.rfind("ulna", 0) == 0 || body.rfind("hand", 0) == 0)
        << name << " on " << body;
  }
  EXPECT_EQ(model.num_markers(), static_cast<int>(summary.markers_kept.size()));

  LegState state(model);
  std::mt19937 rng(7);
  auto worst = [&](const JointAngles& angles, double* marker_error, double* centre_error) {
    LegPose pose;
    pose.angles = angles;
    UpdateKinematics(model, pose, &state);
    const auto q = OpenSimCoordinates(angles, sm.signs);
    *marker_error = 0;
    for (int i = 0; i < model.num_markers(); ++i) {
      const Vector3d ours = MarkerInWorld(model, state, i);
      const Vector3d theirs = pelvis_from_osim * fk.MarkerInPelvis(model.marker(i).name, q);
      *marker_error = std::max(*marker_error, (ours - theirs).norm());
    }
    // Joint centres: hips, ankles, subtalar (exact centres in both), in the pelvis frame.
    *centre_error = 0;
    for (const char* side : {"_r", "_l"}) {
      const std::pair<std::string, std::string> pairs[] = {
          {"thigh", "femur"}, {"talus", "talus"}, {"foot", "calcn"}};
      for (const auto& [segment, body] : pairs) {
        const int k = model.SegmentIndex(segment + side);
        const Vector3d ours = state.joint_centre_in_world(k);
        const Vector3d theirs = pelvis_from_osim * fk.JointCentre(body + side, q);
        *centre_error = std::max(*centre_error, (ours - theirs).norm());
      }
    }
  };
  double marker_error = 0, centre_error = 0;
  worst(JointAngles::Zero(), &marker_error, &centre_error);
  EXPECT_LT(marker_error, 1e-9) << "zero pose";
  EXPECT_LT(centre_error, 1e-9) << "zero pose";
  double straight_marker = 0, straight_centre = 0, flexed_marker = 0, flexed_centre = 0;
  for (int trial = 0; trial < 20; ++trial) {
    worst(RandomAngles(&rng, false), &marker_error, &centre_error);
    straight_marker = std::max(straight_marker, marker_error);
    straight_centre = std::max(straight_centre, centre_error);
    worst(RandomAngles(&rng, true), &marker_error, &centre_error);
    flexed_marker = std::max(flexed_marker, marker_error);
    flexed_centre = std::max(flexed_centre, centre_error);
  }
  std::printf("  FK agreement: knees straight: markers %.2e m, centres %.2e m; knees 0-70 deg: markers %.2f mm, "
              "centres %.2f mm (knee fit bound %.2f mm)\n",
              straight_marker, straight_centre, 1e3 * flexed_marker, 1e3 * flexed_centre, 1e3 * knee_bound);
  EXPECT_LT(straight_marker, 1e-9);
  EXPECT_LT(straight_centre, 1e-9);
  // With the knee flexed the deviation is the knee approximation's (the subtalar centre and the
  // foot markers move with the ankle angle too, hence the margin).
  EXPECT_LT(flexed_centre, 1.2 * knee_bound + 5e-4);
  EXPECT_LT(flexed_marker, 1.5 * knee_bound + 5e-4);
}

// The exact chain (OsimChainKinematics): OpenSim's kinematics to rounding at any knee angle, the
// fixed-axis LegModel's with the knees straight, Jacobians equal to central differences.
TEST_P(SharedOsim, ExactChainMatchesOpenSimAtAnyKneeAngle) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  const SharedModel& sm = kSharedModels[GetParam()];
  const std::filesystem::path path = mocap / sm.path;
  OsimReadSummary summary;
  OsimLegModelAndChain read = ReadOsimLegModelAndChain(path, {}, &summary);
  const LegModel& model = read.model;
  OsimChainKinematics& chain = read.chain;
  ASSERT_EQ(chain.num_markers(), model.num_markers());
  const ReferenceFk fk(path);
  const Rigid3d& pelvis_from_osim = summary.pelvis_from_opensim_pelvis;
  LegState state(model);
  std::mt19937 rng(11);
  double flexed_vs_opensim = 0, straight_vs_legmodel = 0, flexed_vs_legmodel = 0;
  for (int trial = 0; trial < 20; ++trial) {
    for (bool flexed : {false, true}) {
      LegPose pose;
      pose.angles = RandomAngles(&rng, flexed);
      pose.world_from_pelvis = Rigid3d(ExpSO3(Vector3d(0.3, -0.2, 2.5)), Vector3d(1.0, -0.5, 0.9));
      const std::vector<Vector3d> exact = chain.MarkersInWorld(pose);
      UpdateKinematics(model, pose, &state);
      const auto q = OpenSimCoordinates(pose.angles, sm.signs);
      for (int i = 0; i < model.num_markers(); ++i) {
        const Vector3d theirs = pose.world_from_pelvis * (pelvis_from_osim * fk.MarkerInPelvis(model.marker(i).name, q));
        const double legmodel = (MarkerInWorld(model, state, i) - exact[i]).norm();
        if (flexed) {
          flexed_vs_opensim = std::max(flexed_vs_opensim, (exact[i] - theirs).norm());
          flexed_vs_legmodel = std::max(flexed_vs_legmodel, legmodel);
        } else {
          straight_vs_legmodel = std::max(straight_vs_legmodel, legmodel);
        }
      }
    }
  }
  std::printf("  exact chain: vs OpenSim FK %.2e m (knees 0-70 deg); vs fixed-axis LegModel %.2e m (straight), "
              "%.2f mm (flexed)\n",
              flexed_vs_opensim, straight_vs_legmodel, 1e3 * flexed_vs_legmodel);
  EXPECT_LT(flexed_vs_opensim, 1e-9);
  EXPECT_LT(straight_vs_legmodel, 1e-9);
  // The fixed axis is an approximation: the chains differ with the knee flexed (by about the fit's
  // deviations), which is what the exact chain is for.
  EXPECT_GT(flexed_vs_legmodel, 1e-4);

  // Jacobians against central differences of the stored parameters.
  std::vector<int> ids(model.num_markers());
  for (int i = 0; i < model.num_markers(); ++i) ids[i] = i;
  double worst = 0;
  for (int trial = 0; trial < 5; ++trial) {
    LegPose pose;
    pose.angles = RandomAngles(&rng, true);
    pose.world_from_pelvis = Rigid3d(ExpSO3(Vector3d(0.1, 0.4, -1.0)), Vector3d(0.2, 0.3, 1.0));
    const Eigen::MatrixXd J = StackedMarkerJacobian(chain, pose.ToParameters(), ids);
    const Eigen::MatrixXd numeric = NumericMarkerJacobian(chain, pose.ToParameters(), ids);
    ExpectJacobianNear(J, numeric, "exact chain markers");
    worst = std::max(worst, (J - numeric).cwiseAbs().maxCoeff());
  }
  std::printf("  exact chain Jacobian vs central differences: largest entry difference %.2e\n", worst);

  // Joint centres (the joint child frame origins) and their Jacobians, on the exact chain and on the
  // LegModel's twist chain: against central differences, and the two agree with the knees straight
  // at the exact joints (hips, ankles, subtalar joints).
  std::vector<int> segments;
  for (int s = 1; s < model.num_segments(); ++s) segments.push_back(s);
  LegModelMarkerKinematics twist(model);
  double worst_centre[2] = {0, 0}, straight_gap = 0;
  for (int trial = 0; trial < 5; ++trial) {
    LegPose pose;
    pose.angles = RandomAngles(&rng, true);
    if (trial == 0) pose.angles[kKneeAngleR] = pose.angles[kKneeAngleL] = 0.0;
    pose.world_from_pelvis = Rigid3d(ExpSO3(Vector3d(-0.3, 0.2, 2.0)), Vector3d(-0.4, 0.1, 0.9));
    const PoseParameters q0 = pose.ToParameters();
    for (int k = 0; k < 2; ++k) {
      MarkerKinematics& kin = k == 0 ? static_cast<MarkerKinematics&>(chain) : twist;
      std::vector<Vector3d> c(segments.size());
      std::vector<PointPoseJacobian> Jc(segments.size());
      kin.LinearizeJointCentres(q0, segments, c, Jc);
      if (trial == 0 && k == 1) {
        std::vector<Vector3d> exact(segments.size());
        chain.LinearizeJointCentres(q0, segments, exact, {});
        for (size_t i = 0; i < segments.size(); ++i) {
          // The LegModel's shank origin is a point of its fitted knee axis, not the OpenSim knee frame's.
          if (model.segment_name(segments[i]).rfind("shank", 0) == 0) continue;
          straight_gap = std::max(straight_gap, (exact[i] - c[i]).norm());
        }
      }
      Eigen::MatrixXd J(3 * segments.size(), kNumPoseParameters);
      for (size_t i = 0; i < segments.size(); ++i) J.middleRows<3>(3 * i) = Jc[i];
      const auto centres = [&](const Eigen::VectorXd& x) {
        std::vector<Vector3d> points(segments.size());
        kin.LinearizeJointCentres(x, segments, points, {});
        Eigen::VectorXd out(3 * segments.size());
        for (size_t i = 0; i < segments.size(); ++i) out.segment<3>(3 * i) = points[i];
        return out;
      };
      const Eigen::MatrixXd numeric = NumericJacobian(centres, q0, Eigen::VectorXd::Constant(kNumPoseParameters, 1e-6));
      ExpectJacobianNear(J, numeric, k == 0 ? "exact chain joint centres" : "twist chain joint centres");
      worst_centre[k] = std::max(worst_centre[k], (J - numeric).cwiseAbs().maxCoeff());
    }
  }
  std::printf("  joint centre Jacobians vs central differences, largest entry difference: exact chain %.2e, twist "
              "chain %.2e; the two chains' "
              "hip/ankle/subtalar centres with the knees straight differ by %.2e m\n",
              worst_centre[0], worst_centre[1], straight_gap);
  EXPECT_LT(straight_gap, 1e-9);
}

// With a free lumbar joint (WithFreeLumbar; WithFreeArms where the model has arms): the trunk and
// arm markers move with the extra coordinates as OpenSim's kinematics moves them (nested bodies:
// torso, humerus, ulna, radius), the leg model is the legs-only one plus those markers on the
// pelvis, and the extra coordinates' Jacobian columns (and the 18 others) equal central differences.
TEST_P(SharedOsim, FreeLumbarMovesTheTrunkAsOpenSimDoes) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  const SharedModel& sm = kSharedModels[GetParam()];
  const std::filesystem::path path = mocap / sm.path;
  OsimReadSummary summary;
  // gait2354 has no arms: the lumbar only; the Lai-Arnold models: the arms too (13 extra coordinates).
  const bool arms = GetParam() != 0;
  OsimLegModelAndChain read = ReadOsimLegModelAndChain(path, arms ? WithFreeArms({}) : WithFreeLumbar({}), &summary);
  OsimChainKinematics& chain = read.chain;
  const int ne = chain.num_extra_coordinates();
  ASSERT_EQ(ne, arms ? 13 : 3);
  EXPECT_EQ(std::vector<std::string>(chain.extra_coordinate_names().begin(), chain.extra_coordinate_names().begin() + 3),
            (std::vector<std::string>{"lumbar_extension", "lumbar_bending", "lumbar_rotation"}));
  ASSERT_FALSE(summary.markers_on_extra_bodies.empty());
  const LegModel legs_only = ReadOsimLegModel(path);
  EXPECT_EQ(read.model.num_markers(), legs_only.num_markers() + static_cast<int>(summary.markers_on_extra_bodies.size()));
  const ReferenceFk fk(path);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<int> ids(read.model.num_markers());
  for (int i = 0; i < read.model.num_markers(); ++i) ids[i] = i;
  double worst_position = 0, worst_jacobian = 0;
  for (int trial = 0; trial < 5; ++trial) {
    LegPose pose;
    pose.angles = RandomAngles(&rng, true);
    pose.world_from_pelvis = Rigid3d(ExpSO3(Vector3d(0.1, 0.4, -1.0)), Vector3d(0.2, 0.3, 1.0));
    std::vector<double> lumbar(ne);  // the lumbar +-15-20 deg, the arms 0.2-0.8 rad (within every range)
    for (int e = 0; e < ne; ++e) lumbar[e] = e < 3 ? (e ? 15 : 20) * kDeg * u(rng) : 0.5 + 0.3 * u(rng);
    auto q = OpenSimCoordinates(pose.angles, sm.signs);
    for (int e = 0; e < ne; ++e) q[chain.extra_coordinate_names()[e]] = lumbar[e];
    const std::vector<Vector3d> ours = chain.MarkersInWorld(pose, lumbar);
    for (int i = 0; i < read.model.num_markers(); ++i) {
      const Vector3d theirs =
          pose.world_from_pelvis * (summary.pelvis_from_opensim_pelvis * fk.MarkerInPelvis(read.model.marker(i).name, q));
      worst_position = std::max(worst_position, (ours[i] - theirs).norm());
    }
    // Jacobians over the 18 pose parameters and the 3 extra coordinates together.
    std::vector<Vector3d> points(ids.size());
    std::vector<PointPoseJacobian> J(ids.size());
    std::vector<double> J_extra(3 * ne * ids.size());
    chain.LinearizeMarkersWithExtra(pose.ToParameters(), lumbar, ids, points, J, J_extra);
    Eigen::MatrixXd analytic(3 * ids.size(), kNumPoseParameters + ne);
    for (size_t i = 0; i < ids.size(); ++i) {
      analytic.block<3, kNumPoseParameters>(3 * i, 0) = J[i];
      analytic.block(3 * i, kNumPoseParameters, 3, ne) =
          Eigen::Map<const Eigen::Matrix<double, 3, Eigen::Dynamic, Eigen::RowMajor>>(J_extra.data() + 3 * ne * i, 3, ne);
    }
    const auto markers = [&](const Eigen::VectorXd& x) {
      std::vector<Vector3d> p(ids.size());
      const std::vector<double> extra(x.data() + kNumPoseParameters, x.data() + kNumPoseParameters + ne);
      chain.LinearizeMarkersWithExtra(x.head<kNumPoseParameters>(), extra, ids, p, {}, {});
      Eigen::VectorXd out(3 * ids.size());
      for (size_t i = 0; i < ids.size(); ++i) out.segment<3>(3 * i) = p[i];
      return out;
    };
    Eigen::VectorXd x(kNumPoseParameters + ne);
    x.head<kNumPoseParameters>() = pose.ToParameters();
    for (int e = 0; e < ne; ++e) x[kNumPoseParameters + e] = lumbar[e];
    const Eigen::MatrixXd numeric = NumericJacobian(markers, x, Eigen::VectorXd::Constant(x.size(), 1e-6));
    ExpectJacobianNear(analytic, numeric, "exact chain markers with the lumbar free");
    worst_jacobian = std::max(worst_jacobian, (analytic - numeric).cwiseAbs().maxCoeff());
    // The trunk markers do move with the lumbar coordinates.
    const std::vector<Vector3d> straight = chain.MarkersInWorld(pose);
    const int c7 = read.model.MarkerIndex(summary.markers_on_extra_bodies.front());
    EXPECT_GT((ours[c7] - straight[c7]).norm(), 1e-3);
  }
  std::printf("  free lumbar: markers vs OpenSim FK %.2e m, Jacobian vs central differences %.2e\n", worst_position,
              worst_jacobian);
  EXPECT_LT(worst_position, 1e-9);
}

// The chain poses itself once per parameter vector (OsimChainKinematics::Update remembers the
// last): interleaved calls at the same and at other parameters, with and without the extra
// coordinates, give exactly what a chain fresh for each call gives.
TEST_P(SharedOsim, RememberedPoseServesOnlyTheSameParameters) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  const std::filesystem::path path = mocap / kSharedModels[GetParam()].path;
  const OsimLegModelAndChain read = ReadOsimLegModelAndChain(path, WithFreeLumbar({}));
  OsimChainKinematics chain = read.chain;
  const int ne = chain.num_extra_coordinates();
  std::vector<int> ids(read.model.num_markers());
  for (int i = 0; i < read.model.num_markers(); ++i) ids[i] = i;
  const int segments[] = {read.model.SegmentIndex("thigh_r"), read.model.SegmentIndex("shank_l")};
  std::mt19937 rng(5);
  LegPose a, b;
  a.angles = RandomAngles(&rng, true);
  b.angles = RandomAngles(&rng, true);
  a.world_from_pelvis = Rigid3d(ExpSO3(Vector3d(0.1, 0.2, -0.5)), Vector3d(0.2, 0.3, 1.0));
  b.world_from_pelvis = a.world_from_pelvis;
  const std::vector<double> bent(ne, 0.2), straight(ne, 0.0);
  auto markers = [&](OsimChainKinematics& k, const LegPose& pose, const std::vector<double>& extra) {
    std::vector<Vector3d> p(ids.size());
    std::vector<PointPoseJacobian> J(ids.size());
    k.LinearizeMarkersWithExtra(pose.ToParameters(), extra, ids, p, J, {});
    return std::make_pair(p, J);
  };
  auto centres = [&](OsimChainKinematics& k, const LegPose& pose) {
    std::vector<Vector3d> c(2);
    std::vector<PointPoseJacobian> J(2);
    k.LinearizeJointCentres(pose.ToParameters(), segments, c, J);
    return std::make_pair(c, J);
  };
  auto fresh = [&] { return read.chain; };  // a copy that has posed nothing since it was read
  // Markers with the trunk bent, then joint centres and a body at the same pose, then the markers
  // with the trunk straight and at another pose, then back.
  EXPECT_EQ(markers(chain, a, bent), ([&] { auto k = fresh(); return markers(k, a, bent); })());
  EXPECT_EQ(centres(chain, a), ([&] { auto k = fresh(); return centres(k, a); })());
  const Rigid3d thigh = chain.WorldFromBody(a.ToParameters(), segments[0]);
  OsimChainKinematics k0 = fresh();
  const Rigid3d thigh_fresh = k0.WorldFromBody(a.ToParameters(), segments[0]);
  EXPECT_EQ(thigh.rotation, thigh_fresh.rotation);
  EXPECT_EQ(thigh.translation, thigh_fresh.translation);
  EXPECT_EQ(markers(chain, a, straight), ([&] { auto k = fresh(); return markers(k, a, straight); })());
  EXPECT_EQ(markers(chain, b, bent), ([&] { auto k = fresh(); return markers(k, b, bent); })());
  EXPECT_EQ(centres(chain, a), ([&] { auto k = fresh(); return centres(k, a); })());
  EXPECT_EQ(markers(chain, a, bent), ([&] { auto k = fresh(); return markers(k, a, bent); })());
  EXPECT_NE(markers(chain, a, bent).first, markers(chain, a, straight).first);  // the trunk markers moved
}

INSTANTIATE_TEST_SUITE_P(Models, SharedOsim, ::testing::Values(0, 1, 2));

// An extra coordinate that no welded body's joint has is an error naming it (the torso not welded;
// or no such coordinate, as gait2354's arms).
TEST(OsimBadInput, ExtraCoordinateOfNoWeldedBodyIsAnError) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  OsimReadOptions options;
  options.extra_coordinates = {"lumbar_extension"};
  const auto path = mocap / "addbio_opencap_subject4/Models/optimized_scale_and_markers.osim";
  const std::string error = ErrorOf([&] { ReadOsimLegModelAndChain(path, options); });
  EXPECT_NE(error.find("extra coordinate 'lumbar_extension'"), std::string::npos) << error;
  EXPECT_NE(error.find("optimized_scale_and_markers.osim"), std::string::npos) << error;
  const std::string gait = ErrorOf([&] { ReadOsimLegModelAndChain(mocap / kSharedModels[0].path, WithFreeArms({})); });
  EXPECT_NE(gait.find("extra coordinate 'arm_flex_r'"), std::string::npos) << gait;  // gait2354 has no arms
}

// Nimble's reading of the same file (OsimFunctionReading::kNimble): the exact chain follows the
// reference kinematics with lowest-power-first polynomials to rounding, with its Jacobians; it moves
// the shank (and what hangs from it) but nothing above the knee; the summary names the joints.
// legtrack-convert --addbio-ik reads the .osim's text once and builds it with the lumbar locked and
// free: each build from the text is the path's (markers, chain, summary), names the path, and the
// chain's SHA-256 is the file's; a malformed text names the path and line.
TEST(OsimRead, TextReadOnceBuildsWhatThePathBuilds) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  const std::filesystem::path path = mocap / "addbio_opencap_subject4/Models/optimized_scale_and_markers.osim";
  const std::string text = ReadFileToString(path);
  for (const bool free : {false, true}) {
    const OsimReadOptions options = free ? WithFreeLumbar({}) : OsimReadOptions{};
    OsimReadSummary from_path_summary, from_text_summary;
    OsimLegModelAndChain from_path = ReadOsimLegModelAndChain(path, options, &from_path_summary);
    OsimLegModelAndChain from_text = ReadOsimLegModelAndChain(path, text, options, &from_text_summary);
    EXPECT_EQ(from_text_summary.BriefReport(), from_path_summary.BriefReport());
    EXPECT_EQ(from_text_summary.markers_on_extra_bodies, from_path_summary.markers_on_extra_bodies);
    EXPECT_EQ(from_text.chain.file(), path.string());
    EXPECT_EQ(from_text.chain.sha256(), Sha256OfFile(path));
    EXPECT_EQ(from_path.chain.sha256(), Sha256OfFile(path));
    EXPECT_EQ(from_text.chain.Describe(), from_path.chain.Describe());
    EXPECT_EQ(from_text.chain.extra_coordinate_names(), from_path.chain.extra_coordinate_names());
    ASSERT_EQ(from_text.model.num_markers(), from_path.model.num_markers());
    std::mt19937 rng(5);
    LegPose pose;
    pose.angles = RandomAngles(&rng, true);
    const std::vector<double> extra(from_text.chain.num_extra_coordinates(), 0.1);
    const std::vector<Vector3d> a = from_text.chain.MarkersInWorld(pose, extra);
    const std::vector<Vector3d> b = from_path.chain.MarkersInWorld(pose, extra);
    for (int m = 0; m < from_path.model.num_markers(); ++m) {
      EXPECT_EQ(from_text.model.marker(m).name, from_path.model.marker(m).name);
      EXPECT_EQ(a[m], b[m]) << from_path.model.marker(m).name;
    }
  }
  const std::string error = test::ErrorOf([&] { ReadOsimLegModelAndChain(path, "<OpenSimDocument>\n<Model"); });
  EXPECT_NE(error.find(path.string() + ":2"), std::string::npos) << error;
}

TEST(OsimNimbleReading, ExactChainMatchesLowestPowerFirstPolynomials) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  const std::filesystem::path path = mocap / "addbio_opencap_subject4/Models/optimized_scale_and_markers.osim";
  OsimReadOptions options;
  options.function_reading = OsimFunctionReading::kNimble;
  OsimReadSummary summary;
  OsimLegModelAndChain nimble = ReadOsimLegModelAndChain(path, options, &summary);
  OsimLegModelAndChain opensim = ReadOsimLegModelAndChain(path);
  bool noted = false;
  for (const std::string& n : summary.notes) {
    noted |= n.find("Nimble") != std::string::npos && n.find("walker_knee_r (5)") != std::string::npos &&
             n.find("walker_knee_l (5)") != std::string::npos;
  }
  EXPECT_TRUE(noted) << summary.BriefReport();
  EXPECT_NE(nimble.chain.Describe().find("Nimble"), std::string::npos);
  EXPECT_EQ(opensim.chain.Describe().find("Nimble"), std::string::npos);
  const ReferenceFk fk(path, /*nimble=*/true), fk_opensim(path);
  std::mt19937 rng(5);
  double vs_reference = 0, thigh_moved = 0, shank_moved_straight = 0;
  for (int trial = 0; trial < 20; ++trial) {
    for (bool flexed : {false, true}) {
      LegPose pose;
      pose.angles = RandomAngles(&rng, flexed);
      pose.world_from_pelvis = Rigid3d(ExpSO3(Vector3d(0.3, -0.2, 2.5)), Vector3d(1.0, -0.5, 0.9));
      const std::vector<Vector3d> exact = nimble.chain.MarkersInWorld(pose);
      const std::vector<Vector3d> other = opensim.chain.MarkersInWorld(pose);
      const auto q = OpenSimCoordinates(pose.angles, {});
      for (int i = 0; i < nimble.model.num_markers(); ++i) {
        const std::string& name = nimble.model.marker(i).name;
        const Vector3d theirs = pose.world_from_pelvis * (summary.pelvis_from_opensim_pelvis * fk.MarkerInPelvis(name, q));
        vs_reference = std::max(vs_reference, (exact[i] - theirs).norm());
        const std::string& body = fk.markers().at(name).first;
        const double moved = (exact[i] - other[i]).norm();
        if (body == "pelvis" || body.rfind("femur", 0) == 0) thigh_moved = std::max(thigh_moved, moved);
        if (body.rfind("tibia", 0) == 0 && !flexed) shank_moved_straight = std::max(shank_moved_straight, moved);
      }
    }
  }
  std::printf("  Nimble's reading: vs lowest-power-first reference FK %.2e m; pelvis and thigh markers moved %.1e m, "
              "shank markers with the knee straight up to %.1f mm\n",
              vs_reference, thigh_moved, 1e3 * shank_moved_straight);
  EXPECT_LT(vs_reference, 1e-9);
  EXPECT_LT(thigh_moved, 1e-12);
  // rotation2 = 0.0108 rad, rotation3 = 0.0252 rad at zero flexion: millimetres at the shank markers
  // (measured up to 3.8 mm).
  EXPECT_GT(shank_moved_straight, 0.003);
  // The two references differ there too (r_sh3 by 1.8 mm at the zero pose).
  const auto q0 = OpenSimCoordinates(JointAngles::Zero(), {});
  EXPECT_GT((fk.MarkerInPelvis("r_sh3", q0) - fk_opensim.MarkerInPelvis("r_sh3", q0)).norm(), 0.001);

  // Jacobians against central differences.
  std::vector<int> ids(nimble.model.num_markers());
  for (int i = 0; i < nimble.model.num_markers(); ++i) ids[i] = i;
  for (int trial = 0; trial < 3; ++trial) {
    LegPose pose;
    pose.angles = RandomAngles(&rng, true);
    const PoseParameters q = pose.ToParameters();
    ExpectJacobianNear(StackedMarkerJacobian(nimble.chain, q, ids), NumericMarkerJacobian(nimble.chain, q, ids),
                       "Nimble reading's chain markers");
  }
}

TEST(OsimNimbleReading, NamesRoundTripAndOthersAreAnError) {
  test::ExpectEnumNamesRoundTrip({OsimFunctionReading::kOpenSim, OsimFunctionReading::kNimble},
                                 OsimFunctionReadingToString, StringToOsimFunctionReading);
  EXPECT_NE(ErrorOf([] { StringToOsimFunctionReading("simbody"); }).find("Use one of: opensim"), std::string::npos);
}

// ---------------------------------------------------------------------------------------------
// Our sign conventions (core/joints.h) on a built model, from the model alone.

void ExpectAnatomicalSigns(const LegModel& model, const std::string& what) {
  LegState state(model);
  auto centre = [&](const JointAngles& a, const std::string& segment) {
    LegPose pose;
    pose.angles = a;
    UpdateKinematics(model, pose, &state);
    return state.joint_centre_in_world(model.SegmentIndex(segment));
  };
  // A point 5 cm below the subtalar centre and one 15 cm in front of the ankle, on the foot.
  auto foot_point = [&](const JointAngles& a, const std::string& side, const Vector3d& from_centre_in_pelvis) {
    const int foot = model.SegmentIndex("foot" + side);
    const Vector3d offset = model.pelvis_from_segment_zero(foot).rotation.transpose() * from_centre_in_pelvis;
    LegPose pose;
    pose.angles = a;
    UpdateKinematics(model, pose, &state);
    return SegmentPointInWorld(model, state, foot, offset);
  };
  const double step = 10 * kDeg;
  for (int side = 0; side < 2; ++side) {
    const std::string sx = side ? "_l" : "_r";
    const double medial = side ? -1.0 : 1.0;  // +y is medial for the right leg
    const int o = side * 6;
    const JointAngles zero = JointAngles::Zero();
    JointAngles a = zero;
    a[o + 0] = step;  // hip flexion: the knee moves forward
    EXPECT_GT(centre(a, "shank" + sx).x(), centre(zero, "shank" + sx).x() + 0.03) << what << " hip_flexion" << sx;
    a = zero;
    a[o + 1] = step;  // hip adduction: the knee moves toward the midline
    EXPECT_GT(medial * (centre(a, "shank" + sx).y() - centre(zero, "shank" + sx).y()), 0.03) << what << " hip_adduction" << sx;
    a = zero;
    a[o + 2] = step;  // internal rotation: the front of the foot turns medially
    const Vector3d forward(0.15, 0, 0);
    EXPECT_GT(medial * (foot_point(a, sx, forward).y() - foot_point(zero, sx, forward).y()), 0.01) << what << " hip_rotation" << sx;
    a = zero;
    a[o + 3] = step;  // knee flexion: the ankle moves backward
    EXPECT_LT(centre(a, "talus" + sx).x(), centre(zero, "talus" + sx).x() - 0.03) << what << " knee_angle" << sx;
    a = zero;
    a[o + 4] = step;  // dorsiflexion: the front of the foot rises
    EXPECT_GT(foot_point(a, sx, forward).z(), foot_point(zero, sx, forward).z() + 0.01) << what << " ankle_angle" << sx;
    a = zero;
    a[o + 5] = step;  // inversion: the sole turns toward the midline
    const Vector3d below(0, 0, -0.05);
    EXPECT_GT(medial * (foot_point(a, sx, below).y() - foot_point(zero, sx, below).y()), 0.003) << what << " subtalar_angle" << sx;
  }
}

TEST_P(SharedOsim, JointSignsAreAnatomicalOnBothSides) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  ExpectAnatomicalSigns(ReadOsimLegModel(mocap / kSharedModels[GetParam()].path), kSharedModels[GetParam()].path);
}

TEST_P(SharedOsim, SurfaceIsGeneratedOnTheSegments) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  OsimReadSummary summary;
  const LegModel model = ReadOsimLegModel(mocap / kSharedModels[GetParam()].path, {}, &summary);
  std::vector<int> per_segment(model.num_segments(), 0);
  for (int s : model.vertex_segment()) ++per_segment[s];
  for (int k = 0; k < model.num_segments(); ++k) {
    const bool talus = model.segment_name(k).rfind("talus", 0) == 0;
    EXPECT_EQ(per_segment[k] > 0, !talus) << model.segment_name(k);
  }
  EXPECT_GT(model.definition().standing_height, 0.75);
  EXPECT_LT(model.definition().standing_height, 1.15);
  // Shape parameters reproduce the osim's lengths: the thigh's is the hip-knee centre distance.
  const int thigh = model.SegmentIndex("thigh_r"), shank = model.SegmentIndex("shank_r");
  const double hip_knee = (model.pelvis_from_segment_zero(shank).translation - model.pelvis_from_segment_zero(thigh).translation).norm();
  EXPECT_NEAR(model.definition().segments[thigh].scaling->length, hip_knee, 1e-12);
  // The heel markers lie within 3 cm of the generated sole's height.
  for (int i = 0; i < model.num_markers(); ++i) {
    if (model.marker(i).name.find("eel") == std::string::npos && model.marker(i).name.find("calc") == std::string::npos) continue;
    LegState state(model);
    UpdateKinematics(model, model.StandingPose(), &state);
    EXPECT_LT(MarkerInWorld(model, state, i).z(), 0.08) << model.marker(i).name;
  }
}

// ---------------------------------------------------------------------------------------------
// OpenSim's spline.

TEST(OsimSpline, InterpolatesTheKnotsAndReproducesCubics) {
  const std::vector<double> x = {-2.0, -1.2, -0.3, 0.1, 0.9, 2.5};
  auto cubic = [](double t) { return 0.3 * t * t * t - 0.7 * t * t + 0.2 * t - 0.05; };
  std::vector<double> y;
  for (double t : x) y.push_back(cubic(t));
  const OsimSpline spline(x, y);
  for (size_t i = 0; i < x.size(); ++i) EXPECT_NEAR(spline.Value(x[i]), y[i], 1e-14);
  // The end conditions match the cubic's third derivative: cubic data come back exactly.
  for (double t = -2.0; t <= 2.5; t += 0.01) {
    EXPECT_NEAR(spline.Value(t), cubic(t), 1e-12) << t;
    EXPECT_NEAR(spline.Derivative(t), 0.9 * t * t - 1.4 * t + 0.2, 1e-11) << t;
  }
  // Outside: linear with the end slopes.
  EXPECT_NEAR(spline.Value(3.0), cubic(2.5) + 0.5 * spline.Derivative(2.5), 1e-12);
  EXPECT_NEAR(spline.Value(-2.5), cubic(-2.0) - 0.5 * spline.Derivative(-2.0), 1e-12);
}

TEST(OsimSpline, GaitKneeSplineThroughItsKnotsAndSmooth) {
  // gait2354's knee translation1 (x) knots.
  const std::vector<double> x = {-2.0944, -1.74533, -1.39626, -1.0472, -0.698132, -0.349066, -0.174533, 0.197344, 0.337395, 0.490178, 1.52146, 2.0944};
  const std::vector<double> y = {-0.0032, 0.00179, 0.00411, 0.0041, 0.00212, -0.001, -0.0031, -0.005227, -0.005435, -0.005574, -0.005435, -0.00525};
  const OsimSpline spline(x, y);
  for (size_t i = 0; i < x.size(); ++i) EXPECT_NEAR(spline.Value(x[i]), y[i], 1e-15);
  // C1 at the interior knots.
  for (size_t i = 1; i + 1 < x.size(); ++i) {
    EXPECT_NEAR(spline.Derivative(x[i] - 1e-9), spline.Derivative(x[i] + 1e-9), 1e-6) << i;
  }
}

TEST(OsimSpline, FewPointsAndBadInput) {
  const OsimSpline line({0.0, 2.0}, {1.0, 5.0});
  EXPECT_NEAR(line.Value(1.5), 4.0, 1e-15);
  EXPECT_NEAR(line.Value(-1.0), -1.0, 1e-15);
  const OsimSpline parabola({0.0, 1.0, 3.0}, {0.0, 1.0, 9.0});  // 3 points: the parabola through them
  EXPECT_NEAR(parabola.Value(2.0), 4.0, 1e-14);
  EXPECT_NE(ErrorOf([] { OsimSpline({0.0, 0.0, 1.0}, {1.0, 2.0, 3.0}, "f.osim:3"); }).find("f.osim:3"), std::string::npos);
  EXPECT_NE(ErrorOf([] { OsimSpline({0.0}, {1.0}); }).find("at least 2"), std::string::npos);
  EXPECT_NE(ErrorOf([] { OsimSpline({0.0, 1.0}, {1.0}); }).find("differ in length"), std::string::npos);
}

// ---------------------------------------------------------------------------------------------
// Synthetic files in both layouts.

struct Fn {
  std::string kind;   // Constant, LinearFunction, MultiplierFunction, ...
  std::string inner;  // its content
};
Fn Linear() { return {"LinearFunction", "<coefficients>1 0</coefficients>"}; }
Fn Zero() { return {"Constant", "<value>0</value>"}; }
Fn Spline(const std::string& x, const std::string& y, double scale) {
  return {"MultiplierFunction", "<function><SimmSpline><x>" + x + "</x><y>" + y + "</y></SimmSpline></function><scale>" +
                                    std::to_string(scale) + "</scale>"};
}

struct Axis {
  std::string coordinate;
  Vector3d axis;
  Fn fn;
};

struct JointSpec {
  std::string type, name, parent, child;
  Vector3d parent_t = Vector3d::Zero(), parent_o = Vector3d::Zero(), child_t = Vector3d::Zero(), child_o = Vector3d::Zero();
  std::vector<std::pair<std::string, std::pair<double, double>>> coordinates;
  std::vector<Axis> axes;  // 6 for a CustomJoint
};

std::string V(const Vector3d& v) {
  char b[128];
  std::snprintf(b, sizeof(b), "%.17g %.17g %.17g", v.x(), v.y(), v.z());
  return b;
}

JointSpec MakeJoint(const std::string& type, const std::string& name, const std::string& parent, const std::string& child) {
  JointSpec j;
  j.type = type;
  j.name = name;
  j.parent = parent;
  j.child = child;
  return j;
}

std::vector<JointSpec> SyntheticJoints(const std::string& knee_type) {
  std::vector<JointSpec> joints;
  JointSpec root = MakeJoint("CustomJoint", "ground_pelvis", "ground", "pelvis");
  root.coordinates = {{"pelvis_tilt", {-1.5, 1.5}}, {"pelvis_ty", {-1, 2}}};
  root.axes = {{"pelvis_tilt", Vector3d::UnitZ(), Linear()}, {"", Vector3d::UnitX(), Zero()}, {"", Vector3d::UnitY(), Zero()},
               {"", Vector3d::UnitX(), Zero()}, {"pelvis_ty", Vector3d::UnitY(), Linear()}, {"", Vector3d::UnitZ(), Zero()}};
  joints.push_back(root);
  for (int side = 0; side < 2; ++side) {
    const std::string s = side ? "_l" : "_r";
    const double z = side ? -1.0 : 1.0;
    auto mirror_euler = [&](const Vector3d& e) { return side ? Vector3d(-e.x(), -e.y(), e.z()) : e; };
    JointSpec hip = MakeJoint("CustomJoint", "hip" + s, "pelvis", "femur" + s);
    hip.parent_t = Vector3d(-0.07, -0.07, 0.085 * z);
    hip.coordinates = {{"hip_flexion" + s, {-2, 2}}, {"hip_adduction" + s, {-1, 1}}, {"hip_rotation" + s, {-1, 1}}};
    hip.axes = {{"hip_flexion" + s, Vector3d::UnitZ(), Linear()}, {"hip_adduction" + s, Vector3d(z, 0, 0), Linear()},
                {"hip_rotation" + s, Vector3d(0, z, 0), Linear()}, {"", Vector3d::UnitX(), Zero()},
                {"", Vector3d::UnitY(), Zero()}, {"", Vector3d::UnitZ(), Zero()}};
    joints.push_back(hip);
    JointSpec knee = MakeJoint(knee_type, "knee" + s, "femur" + s, "tibia" + s);
    knee.coordinates = {{"knee_angle" + s, {-2.0944, 0.17453}}};
    knee.axes = {{"knee_angle" + s, Vector3d::UnitZ(), Linear()}, {"", Vector3d::UnitY(), Zero()}, {"", Vector3d::UnitX(), Zero()},
                 {"knee_angle" + s, Vector3d::UnitX(), Spline("-2.0944 -1.0472 -0.5236 0 0.5", "-0.003 0.004 0.002 -0.004 -0.005", 1.05)},
                 {"knee_angle" + s, Vector3d::UnitY(), Spline("-2.0944 -1.0 0 2.0944", "-0.42 -0.405 -0.396 -0.396", 1.05)},
                 {"", Vector3d::UnitZ(), Zero()}};
    joints.push_back(knee);
    JointSpec ankle = MakeJoint("PinJoint", "ankle" + s, "tibia" + s, "talus" + s);
    ankle.parent_t = Vector3d(0, -0.43, 0);
    ankle.parent_o = ankle.child_o = mirror_euler(Vector3d(0.175895, -0.105208, 0.0186622));
    ankle.coordinates = {{"ankle_angle" + s, {-0.87, 0.87}}};
    joints.push_back(ankle);
    JointSpec subtalar = MakeJoint("PinJoint", "subtalar" + s, "talus" + s, "calcn" + s);
    subtalar.parent_t = Vector3d(-0.0487, -0.0419, 0.0079 * z);
    subtalar.parent_o = subtalar.child_o = mirror_euler(Vector3d(-1.76819, 0.906223, 1.8196));
    subtalar.coordinates = {{"subtalar_angle" + s, {-0.61, 0.61}}};
    joints.push_back(subtalar);
    JointSpec mtp = MakeJoint("PinJoint", "mtp" + s, "calcn" + s, "toes" + s);
    mtp.parent_t = Vector3d(0.1788, -0.002, 0.00108 * z);
    mtp.parent_o = mtp.child_o = mirror_euler(Vector3d(-3.1416, 0.6195, 0));
    mtp.coordinates = {{"mtp_angle" + s, {-0.78, 0.52}}};
    joints.push_back(mtp);
  }
  JointSpec back = MakeJoint("BallJoint", "back", "pelvis", "torso");
  back.parent_t = Vector3d(-0.1, 0.08, 0);
  joints.push_back(back);
  return joints;
}

struct MarkerSpec {
  std::string name, body;
  Vector3d location;
};
std::vector<MarkerSpec> SyntheticMarkers() {
  std::vector<MarkerSpec> markers = {{"C7", "torso", Vector3d(-0.1, 0.4, 0)}};
  for (int side = 0; side < 2; ++side) {
    const std::string s = side ? "_l" : "_r", p = side ? "L." : "R.";
    const double z = side ? -1.0 : 1.0;
    markers.push_back({p + "ASIS", "pelvis", Vector3d(0.02, 0.0, 0.12 * z)});
    markers.push_back({p + "Thigh", "femur" + s, Vector3d(0.02, -0.2, 0.06 * z)});
    markers.push_back({p + "Shank", "tibia" + s, Vector3d(0.03, -0.2, 0.05 * z)});
    markers.push_back({p + "Ankle", "tibia" + s, Vector3d(0.0, -0.43, 0.04 * z)});
    markers.push_back({p + "Heel", "calcn" + s, Vector3d(-0.01, 0.01, 0)});
    markers.push_back({p + "Toe", "toes" + s, Vector3d(0.05, 0.0, 0.0)});
  }
  return markers;
}

const char* kBodies[] = {"pelvis", "femur_r", "tibia_r", "talus_r", "calcn_r", "toes_r",
                         "femur_l", "tibia_l", "talus_l", "calcn_l", "toes_l", "torso"};

std::string FunctionXml(const Fn& f, bool layout3) {
  if (layout3) return "<function><" + f.kind + ">" + f.inner + "</" + f.kind + "></function>";
  return "<" + f.kind + " name=\"function\">" + f.inner + "</" + f.kind + ">";
}

std::string JointBody(const JointSpec& j, bool layout3) {
  std::ostringstream x;
  if (layout3) {
    x << "<parent_body>" << j.parent << "</parent_body>\n<location_in_parent>" << V(j.parent_t)
      << "</location_in_parent>\n<orientation_in_parent>" << V(j.parent_o) << "</orientation_in_parent>\n<location>"
      << V(j.child_t) << "</location>\n<orientation>" << V(j.child_o) << "</orientation>\n<CoordinateSet><objects>\n";
  } else {
    x << "<socket_parent_frame>" << j.parent << "_offset</socket_parent_frame>\n<socket_child_frame>" << j.child
      << "_offset</socket_child_frame>\n<coordinates>\n";
  }
  for (const auto& [name, range] : j.coordinates) {
    x << "<Coordinate name=\"" << name << "\"><default_value>0</default_value><range>" << range.first << " "
      << range.second << "</range><locked>false</locked></Coordinate>\n";
  }
  x << (layout3 ? "</objects></CoordinateSet>\n" : "</coordinates>\n");
  if (!layout3) {
    const std::string parent_path = j.parent == "ground" ? "/ground" : "/bodyset/" + j.parent;
    x << "<frames>\n<PhysicalOffsetFrame name=\"" << j.parent << "_offset\"><socket_parent>" << parent_path
      << "</socket_parent><translation>" << V(j.parent_t) << "</translation><orientation>" << V(j.parent_o)
      << "</orientation></PhysicalOffsetFrame>\n<PhysicalOffsetFrame name=\"" << j.child << "_offset\"><socket_parent>/bodyset/"
      << j.child << "</socket_parent><translation>" << V(j.child_t) << "</translation><orientation>" << V(j.child_o)
      << "</orientation></PhysicalOffsetFrame>\n</frames>\n";
  }
  if (!j.axes.empty()) {
    const char* names[6] = {"rotation1", "rotation2", "rotation3", "translation1", "translation2", "translation3"};
    x << "<SpatialTransform>\n";
    for (int i = 0; i < 6; ++i) {
      x << "<TransformAxis name=\"" << names[i] << "\">\n<coordinates>" << j.axes[i].coordinate << "</coordinates>\n<axis>"
        << V(j.axes[i].axis) << "</axis>\n" << FunctionXml(j.axes[i].fn, layout3) << "\n</TransformAxis>\n";
    }
    x << "</SpatialTransform>\n";
  }
  return x.str();
}

std::string SyntheticOsim(bool layout3, const std::string& knee_type = "CustomJoint") {
  const auto joints = SyntheticJoints(knee_type);
  std::ostringstream x;
  x << "<?xml version=\"1.0\" encoding=\"UTF-8\" ?>\n<OpenSimDocument Version=\"" << (layout3 ? 30000 : 40000)
    << "\">\n<Model name=\"synthetic\">\n<BodySet name=\"bodyset\">\n<objects>\n";
  if (layout3) x << "<Body name=\"ground\"><mass>0</mass></Body>\n";
  for (const char* b : kBodies) {
    x << "<Body name=\"" << b << "\">\n<mass>6</mass>\n";
    if (layout3) {
      for (const auto& j : joints) {
        if (j.child == b) x << "<Joint>\n<" << j.type << " name=\"" << j.name << "\">\n" << JointBody(j, true) << "</" << j.type << ">\n</Joint>\n";
      }
    }
    x << "</Body>\n";
  }
  x << "</objects>\n</BodySet>\n";
  if (!layout3) {
    x << "<JointSet name=\"jointset\">\n<objects>\n";
    for (const auto& j : joints) x << "<" << j.type << " name=\"" << j.name << "\">\n" << JointBody(j, false) << "</" << j.type << ">\n";
    x << "</objects>\n</JointSet>\n";
  }
  x << "<MarkerSet name=\"markerset\">\n<objects>\n";
  for (const auto& m : SyntheticMarkers()) {
    x << "<Marker name=\"" << m.name << "\">"
      << (layout3 ? "<body>" + m.body + "</body>" : "<socket_parent_frame>/bodyset/" + m.body + "</socket_parent_frame>")
      << "<location>" << V(m.location) << "</location></Marker>\n";
  }
  x << "</objects>\n</MarkerSet>\n</Model>\n</OpenSimDocument>\n";
  return x.str();
}

std::filesystem::path WriteSynthetic(const std::string& name, const std::string& text) {
  const std::filesystem::path path = TempDir("osim_" + name) / (name + ".osim");
  WriteBytes(path, text);
  return path;
}

// 1-based line of the first occurrence of `needle`.
int LineOf(const std::string& text, const std::string& needle) {
  const size_t at = text.find(needle);
  EXPECT_NE(at, std::string::npos) << needle;
  return 1 + static_cast<int>(std::count(text.begin(), text.begin() + static_cast<ptrdiff_t>(at), '\n'));
}

TEST(OsimSynthetic, BothLayoutsGiveTheSameModelAndMatchOpenSimKinematics) {
  const auto path4 = WriteSynthetic("layout4", SyntheticOsim(false));
  const auto path3 = WriteSynthetic("layout3", SyntheticOsim(true));
  OsimReadSummary summary;
  const LegModel model = ReadOsimLegModel(path4, {}, &summary);
  const LegModelDefinition def3 = ReadOsimLegModelDefinition(path3);
  const LegModelDefinition& def4 = model.definition();
  ASSERT_EQ(def3.segments.size(), def4.segments.size());
  for (size_t k = 0; k < def4.segments.size(); ++k) {
    EXPECT_LT((def3.segments[k].origin_in_parent - def4.segments[k].origin_in_parent).norm(), 1e-12) << k;
    EXPECT_LT((def3.segments[k].rotation_in_parent - def4.segments[k].rotation_in_parent).norm(), 1e-12) << k;
    ASSERT_EQ(def3.segments[k].joints.size(), def4.segments[k].joints.size());
    for (size_t i = 0; i < def4.segments[k].joints.size(); ++i) {
      EXPECT_LT((def3.segments[k].joints[i].axis - def4.segments[k].joints[i].axis).norm(), 1e-12);
    }
  }
  ASSERT_EQ(def3.markers.size(), def4.markers.size());
  for (size_t i = 0; i < def4.markers.size(); ++i) EXPECT_LT((def3.markers[i].offset - def4.markers[i].offset).norm(), 1e-12);

  // The summary: the BallJoint off the chain is listed, not read; C7 on the torso dropped.
  EXPECT_NE(std::find(summary.ignored_joints.begin(), summary.ignored_joints.end(), "back (BallJoint)"), summary.ignored_joints.end());
  ASSERT_EQ(summary.markers_dropped.size(), 1u);
  EXPECT_EQ(summary.markers_dropped[0], std::make_pair(std::string("C7"), std::string("torso")));
  EXPECT_EQ(model.num_markers(), 12);
  EXPECT_EQ(model.marker(model.MarkerIndex("R.Toe")).segment, "foot_r");
  EXPECT_NE(std::find(summary.coordinates_held.begin(), summary.coordinates_held.end(), "mtp_angle_r"), summary.coordinates_held.end());
  EXPECT_EQ(summary.joints[kKneeAngleR].sign, -1);  // gait2354-style knee: negative in flexion
  std::printf("%s", summary.BriefReport().c_str());

  const ReferenceFk fk(path4);
  LegState state(model);
  std::mt19937 rng(3);
  const std::map<std::string, int> signs = {{"knee_angle_r", -1}, {"knee_angle_l", -1}};
  for (int trial = 0; trial < 10; ++trial) {
    const bool flexed = trial >= 5;
    const JointAngles angles = trial == 0 ? JointAngles::Zero() : RandomAngles(&rng, flexed);
    LegPose pose;
    pose.angles = angles;
    UpdateKinematics(model, pose, &state);
    const auto q = OpenSimCoordinates(angles, signs);
    double bound = 1e-9;
    if (flexed) {
      for (const auto& a : summary.approximations) bound = std::max({bound, 1.5 * a.max_distal_deviation, 1.5 * a.max_further_deviation, 1.5 * a.max_proximal_deviation});
    }
    for (int i = 0; i < model.num_markers(); ++i) {
      const Vector3d theirs = summary.pelvis_from_opensim_pelvis * fk.MarkerInPelvis(model.marker(i).name, q);
      EXPECT_LT((MarkerInWorld(model, state, i) - theirs).norm(), bound) << model.marker(i).name << " trial " << trial;
    }
  }
  ExpectAnatomicalSigns(model, "synthetic");
}

TEST(OsimSynthetic, JointTypeWeDoNotReadNamesJointTypeFileAndLine) {
  const std::string text = SyntheticOsim(false, "EllipsoidJoint");
  const auto path = WriteSynthetic("ellipsoid", text);
  const std::string message = ErrorOf([&] { ReadOsimLegModel(path); });
  const std::string line = ":" + std::to_string(LineOf(text, "<EllipsoidJoint name=\"knee_r\"")) + " ";
  EXPECT_NE(message.find("knee_r"), std::string::npos) << message;
  EXPECT_NE(message.find("EllipsoidJoint"), std::string::npos) << message;
  EXPECT_NE(message.find(path.string() + line), std::string::npos) << message << " expected " << line;
}

TEST(OsimSynthetic, MissingBodyIsNamed) {
  std::string text = SyntheticOsim(false);
  // Rename tibia_l everywhere: the model then has no body 'tibia_l'.
  for (size_t at; (at = text.find("tibia_l")) != std::string::npos;) text.replace(at, 7, "shin_l");
  const std::string message = ErrorOf([&] { ReadOsimLegModel(WriteSynthetic("missing_body", text)); });
  EXPECT_NE(message.find("missing body 'tibia_l'"), std::string::npos) << message;
  EXPECT_NE(message.find("shank_l"), std::string::npos) << message;
}

TEST(OsimSynthetic, MalformedXmlGivesTheLine) {
  std::string text = SyntheticOsim(false);
  const size_t at = text.find("</MarkerSet>");
  text.replace(at, 12, "</MarkerSte>");
  const auto path = WriteSynthetic("malformed", text);
  const std::string message = ErrorOf([&] { ReadOsimLegModel(path); });
  EXPECT_NE(message.find("malformed XML"), std::string::npos) << message;
  EXPECT_NE(message.find(path.string() + ":" + std::to_string(LineOf(text, "</MarkerSte>")) + ":"), std::string::npos) << message;
}

TEST(OsimSynthetic, UnknownFunctionAndMissingCoordinateAreNamed) {
  std::string text = SyntheticOsim(false);
  const size_t at = text.find("<SimmSpline>");
  text.replace(at, 12, "<GCVSpline>");
  const size_t end = text.find("</SimmSpline>", at);
  text.replace(end, 13, "</GCVSpline>");
  std::string message = ErrorOf([&] { ReadOsimLegModel(WriteSynthetic("gcv", text)); });
  EXPECT_NE(message.find("GCVSpline"), std::string::npos) << message;
  EXPECT_NE(message.find(":" + std::to_string(LineOf(text, "<GCVSpline>")) + " "), std::string::npos) << message;

  OsimReadOptions options;
  options.joints[kSubtalarAngleR].coordinate = "subtalar_r_angle";
  message = ErrorOf([&] { ReadOsimLegModel(WriteSynthetic("coordinate", SyntheticOsim(false)), options); });
  EXPECT_NE(message.find("missing coordinate 'subtalar_r_angle'"), std::string::npos) << message;
}

TEST(OsimSynthetic, KneeWithoutFitRangeMustBeExact) {
  OsimReadOptions options;
  options.joints[kKneeAngleL].fit_upper = 0.0;
  const std::string message = ErrorOf([&] { ReadOsimLegModel(WriteSynthetic("nofit", SyntheticOsim(false)), options); });
  EXPECT_NE(message.find("knee_l"), std::string::npos) << message;
  EXPECT_NE(message.find("translation depends on knee_angle_l"), std::string::npos) << message;
}

TEST(OsimSynthetic, ExplicitSignsAndMarkerFilter) {
  const auto path = WriteSynthetic("options", SyntheticOsim(false));
  OsimReadOptions options;
  options.marker_names = {"R.Heel", "L.Heel"};
  OsimReadSummary summary;
  const LegModel model = ReadOsimLegModel(path, options, &summary);
  EXPECT_EQ(model.num_markers(), 2);
  // An explicit sign against the anatomy is obeyed (and reported).
  options.joints[kAnkleAngleR].sign = -1;
  ReadOsimLegModel(path, options, &summary);
  EXPECT_EQ(summary.joints[kAnkleAngleR].sign, -1);
  EXPECT_FALSE(summary.joints[kAnkleAngleR].sign_from_axis);
  options.marker_names = {"C7"};
  EXPECT_NE(ErrorOf([&] { ReadOsimLegModel(path, options); }).find("not kept"), std::string::npos);
  options.marker_names = {"R.Nose"};
  EXPECT_NE(ErrorOf([&] { ReadOsimLegModel(path, options); }).find("not in the MarkerSet"), std::string::npos);
}

// ---- OpenSim IK setups ----------------------------------------------------------------------------

TEST(OsimIkSetup, ReadsTasksAndTimeRangeAndAppliesTheWeightsToASet) {
  const auto dir = TempDir("osim_ik_setup");
  WriteBytes(dir / "setup.xml",
             "<?xml version=\"1.0\"?>\n<OpenSimDocument Version=\"40000\">\n"
             "  <InverseKinematicsTool name=\"walk\">\n    <model_file>m.osim</model_file>\n"
             "    <IKTaskSet name=\"tasks\"><objects>\n"
             "      <IKMarkerTask name=\"RASI\"><weight>10</weight><apply>true</apply></IKMarkerTask>\n"
             "      <IKMarkerTask name=\"R.ASIS\"><weight>5</weight><apply>true</apply></IKMarkerTask>\n"
             "      <IKMarkerTask name=\"RTHI\"><weight>2</weight><apply>false</apply></IKMarkerTask>\n"
             "      <IKMarkerTask name=\"HJC\"><weight>1</weight><apply>true</apply></IKMarkerTask>\n"
             "      <IKMarkerTask name=\"C7\"><weight>1</weight><apply>true</apply></IKMarkerTask>\n"
             "      <IKCoordinateTask name=\"subtalar_angle_r\"><weight>1000</weight><apply>true</apply>"
             "<value_type>default_value</value_type><value>0</value></IKCoordinateTask>\n"
             "    </objects></IKTaskSet>\n    <marker_file>walk.trc</marker_file>\n"
             "    <time_range> 0.4 1.6</time_range>\n  </InverseKinematicsTool>\n</OpenSimDocument>\n");
  const OsimIkSetup setup = ReadOsimIkSetup(dir / "setup.xml");
  EXPECT_EQ(setup.model_file, "m.osim");
  EXPECT_EQ(setup.marker_file, "walk.trc");
  EXPECT_EQ(setup.start_time, 0.4);
  EXPECT_EQ(setup.end_time, 1.6);
  ASSERT_EQ(setup.marker_tasks.size(), 5u);
  EXPECT_EQ(setup.marker_tasks[0].weight, 10.0);
  EXPECT_FALSE(setup.marker_tasks[2].apply);
  ASSERT_EQ(setup.coordinate_tasks.size(), 1u);
  EXPECT_EQ(setup.coordinate_tasks[0].value_type, "default_value");

  MarkerSet set;
  set.name = "test";
  auto entry = [](const std::string& name, std::vector<std::string> aliases, bool is_virtual, bool static_only) {
    MarkerSetEntry e;
    e.name = name;
    e.aliases = std::move(aliases);
    e.segment = "pelvis";
    e.is_virtual = is_virtual;
    e.static_only = static_only;
    return e;
  };
  set.markers = {entry("R.ASIS", {"RASI"}, false, false), entry("RTHI", {}, false, false), entry("HJC", {}, true, false),
                 entry("LTHI", {}, false, false), entry("RKNM", {}, false, true)};
  std::vector<std::string> unmatched;
  const MarkerSet weighted = WithOsimIkWeights(set, setup, &unmatched);
  EXPECT_EQ(weighted.markers[0].weight, 5.0);  // by alias RASI, then by name R.ASIS: the last task wins
  EXPECT_EQ(weighted.markers[1].weight, 0.0);  // apply = false
  EXPECT_EQ(weighted.markers[2].weight, 1.0);
  EXPECT_TRUE(weighted.markers[2].UsedInIk());  // the reference fitted the virtual marker
  EXPECT_EQ(weighted.markers[3].weight, 0.0);  // no task: not fitted by the reference
  EXPECT_FALSE(weighted.markers[3].UsedInIk());
  EXPECT_TRUE(weighted.markers[4].static_only);
  EXPECT_EQ(unmatched, std::vector<std::string>{"C7"});
}

TEST(OsimIkSetup, BadInputNamesTheFileAndLine) {
  const auto dir = TempDir("osim_ik_setup_bad");
  WriteBytes(dir / "not_ik.xml", "<OpenSimDocument><Model/></OpenSimDocument>\n");
  std::string error = ErrorOf([&] { ReadOsimIkSetup(dir / "not_ik.xml"); });
  EXPECT_NE(error.find("not_ik.xml"), std::string::npos) << error;
  EXPECT_NE(error.find("InverseKinematicsTool"), std::string::npos) << error;
  WriteBytes(dir / "bad_weight.xml",
             "<OpenSimDocument>\n<InverseKinematicsTool>\n<IKTaskSet><objects>\n"
             "<IKMarkerTask name=\"A\"><weight>heavy</weight></IKMarkerTask>\n</objects></IKTaskSet>\n"
             "</InverseKinematicsTool></OpenSimDocument>\n");
  error = ErrorOf([&] { ReadOsimIkSetup(dir / "bad_weight.xml"); });
  EXPECT_NE(error.find("bad_weight.xml:4"), std::string::npos) << error;
  EXPECT_NE(error.find("heavy"), std::string::npos) << error;
}

TEST(OsimReadOptions, DefaultsValidateAndBadTablesDoNot) {
  std::string error = ErrorOf([] { OsimReadOptions{}.Validate(); });
  EXPECT_EQ(error, "(no error)");
  OsimReadOptions options;
  options.joints[3].joint = "hip_flexion_r";
  error = ErrorOf([&] { options.Validate(); });
  EXPECT_NE(error, "(no error)");
  EXPECT_NE(error.find("listed twice"), std::string::npos) << error;
  options = OsimReadOptions{};
  options.fit_step = 0;
  error = ErrorOf([&] { options.Validate(); });
  EXPECT_NE(error, "(no error)");
  EXPECT_NE(error.find("fit_step"), std::string::npos);
  options = OsimReadOptions{};
  std::swap(options.segments[1], options.segments[2]);
  error = ErrorOf([&] { options.Validate(); });
  EXPECT_NE(error, "(no error)");
  EXPECT_NE(error.find("not listed before"), std::string::npos) << error;
}

}  // namespace
}  // namespace legtrack
