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

#include "core/joints.h"
#include "model/kinematics.h"
#include "tests/capture/test_util.h"

namespace legtrack {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;
using testing::ErrorOf;
using testing::TempDir;
using testing::WriteBytes;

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
  explicit ReferenceFk(const std::filesystem::path& path) {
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
  static double Evaluate(const pugi::xml_node& f, double x) {
    const std::string type = f.name();
    if (type == "Constant") return ParseList(f.child("value"))[0];
    if (type == "LinearFunction") {
      const auto c = ParseList(f.child("coefficients"));
      return c[0] * x + c[1];
    }
    if (type == "PolynomialFunction") {
      const auto c = ParseList(f.child("coefficients"));
      double y = 0;
      for (size_t i = 0; i < c.size(); ++i) y += c[i] * std::pow(x, static_cast<double>(c.size() - 1 - i));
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

INSTANTIATE_TEST_SUITE_P(Models, SharedOsim, ::testing::Values(0, 1, 2));

}  // namespace
}  // namespace legtrack
