// AddBiomechanics' sphere-fit joint centres and cylinder-fit joint axes (capture/joint_fit.h) on
// noise-free simulated walking whose hip centres and knee axes are known: the losses vanish at the
// truth, the fits move a displaced start back onto it, the weights follow the losses, and the
// variability of markers on one rigid body is zero.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "capture/joint_fit.h"
#include "model/kinematics.h"
#include "model/model_generator.h"
#include "tests/capture/simulated_trials.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

// The generated model with three more markers on the right thigh and three on the right shank.
LegModel ModelWithClusters() {
  LegModelDefinition def = GenerateLegModelDefinition(AnthropometricMeasures{}, MeshGeneratorOptions{});
  def.markers.push_back({"RTH1", "thigh_r", Eigen::Vector3d(0.07, -0.02, -0.12)});
  def.markers.push_back({"RTH2", "thigh_r", Eigen::Vector3d(0.06, -0.05, -0.25)});
  def.markers.push_back({"RTH3", "thigh_r", Eigen::Vector3d(0.02, -0.08, -0.18)});
  def.markers.push_back({"RSH1", "shank_r", Eigen::Vector3d(0.06, -0.03, 0.12)});
  def.markers.push_back({"RSH2", "shank_r", Eigen::Vector3d(0.05, -0.05, 0.24)});
  def.markers.push_back({"RSH3", "shank_r", Eigen::Vector3d(-0.02, -0.06, 0.18)});
  return LegModel::FromDefinition(def, "test model");
}

// Walking; with `circumduction` the right hip also abducts and rotates (+-15 deg, off the gait's
// period), so that its motion determines the centre in every direction.
Motion TrialMotion(const LegModel& model, bool circumduction) {
  Motion motion = test::NoiseFreeMotion(MotionKind::kWalking, model);
  if (!circumduction) return motion;
  const int add = JointIndexFromName("hip_adduction_r"), rot = JointIndexFromName("hip_rotation_r");
  for (size_t f = 0; f < motion.NumFrames(); ++f) {
    const double t = motion.times[f];
    motion.poses[f].angles[add] += 15.0 * M_PI / 180.0 * std::sin(2 * M_PI * 0.7 * t);
    motion.poses[f].angles[rot] += 15.0 * M_PI / 180.0 * std::cos(2 * M_PI * 1.3 * t);
  }
  return motion;
}

struct Trial {
  LegModel model = ModelWithClusters();
  Motion motion;
  MarkerRecording rec;
  // Per frame: the true hip centre, knee centre (the shank origin, on its axis) and knee axis (world).
  std::vector<Eigen::Vector3d> hip, knee, knee_axis;
  explicit Trial(bool circumduction = false)
      : motion(TrialMotion(model, circumduction)), rec(test::SimulateMarkers(model, motion)) {
    LegState state(model);
    const int thigh = model.SegmentIndex("thigh_r"), shank = model.SegmentIndex("shank_r");
    Eigen::Vector3d axis_in_shank = Eigen::Vector3d::UnitY();
    for (const SegmentDefinition& s : model.definition().segments) {
      if (s.name == "shank_r") axis_in_shank = s.joints.at(0).axis.normalized();
    }
    for (size_t f = 0; f < motion.NumFrames(); ++f) {
      UpdateKinematics(model, motion.poses[f], &state);
      hip.push_back(state.world_from_segment(thigh).translation);
      knee.push_back(state.world_from_segment(shank).translation);
      knee_axis.push_back(state.world_from_segment(shank).rotation * axis_in_shank);
    }
  }
  std::vector<int> Columns(std::initializer_list<const char*> names) const {
    std::vector<int> out;
    for (const char* n : names) out.push_back(rec.RequireMarker(n));
    return out;
  }
};

double MaxDistance(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b) {
  double worst = 0;
  for (size_t f = 0; f < a.size(); ++f) worst = std::max(worst, (a[f] - b[f]).norm());
  return worst;
}

// The distance of point p from the line (q, unit a), worst over frames.
double MaxLineDistance(const std::vector<Eigen::Vector3d>& p, const std::vector<Eigen::Vector3d>& q,
                       const std::vector<Eigen::Vector3d>& a) {
  double worst = 0;
  for (size_t f = 0; f < p.size(); ++f) {
    Eigen::Vector3d d = p[f] - q[f];
    d -= d.dot(a[f]) * a[f];
    worst = std::max(worst, d.norm());
  }
  return worst;
}

TEST(JointFit, SphereLossVanishesAtTheTrueHipCentre) {
  const Trial t;
  SphereCylinderFitOptions options;
  options.sphere_smoothing = 0.0;  // the centre moves with the pelvis: smoothing alone is not zero there
  options.iterations = 50;
  const std::vector<int> markers = t.Columns({"RASI", "LASI", "RPSI", "LPSI", "RTHI", "RTH1", "RTH2", "RTH3"});
  const SphereFit fit = FitJointCentreSphere(t.rec, markers, t.hip, options);
  std::printf("%s, worst centre error %.2e m\n", fit.BriefReport().c_str(), MaxDistance(fit.centre_in_world, t.hip));
  EXPECT_LT(fit.initial_loss, 1e-20);
  EXPECT_LT(MaxDistance(fit.centre_in_world, t.hip), 1e-9);
  EXPECT_EQ(fit.num_frames, t.rec.NumFrames());
}

TEST(JointFit, SphereFitMovesADisplacedStartBackToTheHipCentre) {
  const std::vector<const char*> names = {"RASI", "LASI", "RPSI", "LPSI", "RTHI", "RTH1", "RTH2", "RTH3"};
  SphereCylinderFitOptions options;
  options.sphere_smoothing = 0.0;
  const Eigen::Vector3d offset(0.01, -0.008, 0.006);  // 1.4 cm
  {
    // A hip that turns about every axis: the fit converges onto the centre.
    const Trial t(true);
    const std::vector<int> markers = t.Columns({names[0], names[1], names[2], names[3], names[4], names[5], names[6], names[7]});
    std::vector<Eigen::Vector3d> start = t.hip;
    for (Eigen::Vector3d& c : start) c += offset;
    // AddBiomechanics' 500 steps lower the loss but leave the centre off (measured 16.7 mm from a
    // 14 mm offset: the radii, started from the displaced centre, are still wrong); run long, the
    // same descent reaches the centre (measured 0.22 mm after 50,000 steps).
    for (int iterations : {500, 50000}) {
      options.iterations = iterations;
      const SphereFit fit = FitJointCentreSphere(t.rec, markers, start, options);
      const double error = MaxDistance(fit.centre_in_world, t.hip);
      std::printf("circumduction, %d iterations: %s, worst centre error %.3f mm\n", iterations, fit.BriefReport().c_str(),
                  1e3 * error);
      EXPECT_LT(fit.loss, (iterations == 500 ? 0.1 : 1e-4) * fit.initial_loss);
      if (iterations == 500) {
        EXPECT_GT(error, 0.5 * offset.norm());
      } else {
        EXPECT_LT(error, 1e-3);
      }
    }
  }
  // Walking flexes the hip about one axis mostly: 500 steps leave most of the offset.
  options.iterations = 500;
  const Trial t;
  const std::vector<int> markers = t.Columns({names[0], names[1], names[2], names[3], names[4], names[5], names[6], names[7]});
  std::vector<Eigen::Vector3d> start = t.hip;
  for (Eigen::Vector3d& c : start) c += offset;
  const SphereFit fit = FitJointCentreSphere(t.rec, markers, start, options);
  const double error = MaxDistance(fit.centre_in_world, t.hip);
  std::printf("walking: %s, worst centre error %.3f mm\n", fit.BriefReport().c_str(), 1e3 * error);
  EXPECT_LT(fit.loss, 0.1 * fit.initial_loss);
  EXPECT_GT(error, 0.5 * offset.norm());
  // With AddBiomechanics' smoothing (0.1), started at the truth, the walking centre (12 mm a frame)
  // moves off it by a measured amount.
  const SphereFit smoothed = FitJointCentreSphere(t.rec, markers, t.hip, SphereCylinderFitOptions{});
  const double smoothed_error = MaxDistance(smoothed.centre_in_world, t.hip);
  std::printf("walking, smoothing 0.1, from the truth: %s, worst centre error %.3f mm\n", smoothed.BriefReport().c_str(),
              1e3 * smoothed_error);
  EXPECT_GT(smoothed.initial_loss, 0.0);
  EXPECT_LT(smoothed_error, 0.015);
}

TEST(JointFit, CylinderLossVanishesOnTheTrueKneeAxis) {
  const Trial t;
  SphereCylinderFitOptions options;
  options.cylinder_axis_smoothing = 0.0;  // the knee axis turns with the thigh
  options.iterations = 50;
  const std::vector<int> markers = t.Columns({"RTHI", "RTH1", "RTH2", "RTH3", "RKNE", "RSH1", "RSH2", "RSH3"});
  const CylinderFit fit = FitJointAxisCylinder(t.rec, markers, t.knee, t.knee_axis, t.knee, options);
  std::printf("%s\n", fit.BriefReport().c_str());
  EXPECT_LT(fit.initial_loss, 1e-20);
  EXPECT_LT(MaxDistance(fit.point_in_world, t.knee), 1e-9);
}

TEST(JointFit, CylinderFitTurnsADisplacedAxisBackToTheKneeAxis) {
  const Trial t;
  SphereCylinderFitOptions options;
  options.cylinder_axis_smoothing = 0.0;
  const std::vector<int> markers = t.Columns({"RTHI", "RTH1", "RTH2", "RTH3", "RKNE", "RSH1", "RSH2", "RSH3"});
  std::vector<Eigen::Vector3d> axis = t.knee_axis, point = t.knee;
  const Eigen::Matrix3d tilt = Eigen::AngleAxisd(5.0 * M_PI / 180.0, Eigen::Vector3d::UnitX()).toRotationMatrix();
  for (size_t f = 0; f < axis.size(); ++f) {
    axis[f] = tilt * axis[f];
    point[f] += Eigen::Vector3d(0.0, 0.0, 0.008);  // off the axis by up to 8 mm
  }
  auto worst_angle = [&](const CylinderFit& fit) {
    double worst = 0;
    for (size_t f = 0; f < axis.size(); ++f) {
      worst = std::max(worst, std::acos(std::min(1.0, std::abs(fit.axis_in_world[f].dot(t.knee_axis[f])))));
    }
    return worst * 180.0 / M_PI;
  };
  const double start_distance = MaxLineDistance(t.knee, point, axis);
  double previous_distance = start_distance;
  for (int iterations : {500, 5000}) {
    options.iterations = iterations;
    // Held near the true knee centre (as it would be near the sphere fit's).
    const CylinderFit fit = FitJointAxisCylinder(t.rec, markers, point, axis, t.knee, options);
    const double angle = worst_angle(fit), distance = MaxLineDistance(t.knee, fit.point_in_world, fit.axis_in_world);
    std::printf("%d iterations: %s, worst axis error %.3f deg, knee centre off the line %.3f mm\n", iterations,
                fit.BriefReport().c_str(), angle, 1e3 * distance);
    EXPECT_LT(fit.loss, 0.3 * fit.initial_loss);
    EXPECT_LT(distance, previous_distance);
    previous_distance = distance;
    // The line moves onto the knee centre, its direction hardly turns (measured 5.0-5.2 deg): the
    // per-coordinate steps leave the direction where it started.
    EXPECT_LT(angle, 6.0);
  }
  EXPECT_LT(previous_distance, 2e-3);
}

TEST(JointFit, WeightsFollowTheLossesAsAddBiomechanicsSets_Them) {
  // Sphere better by more than 5x: the centre, 0.01 / loss capped at 1.
  JointFitWeights w = JointFitWeightsFromLosses(0.02, 0.2, 10.0);
  EXPECT_DOUBLE_EQ(w.sphere, 0.5);
  EXPECT_EQ(w.cylinder, 0.0);
  w = JointFitWeightsFromLosses(1e-4, 1.0, 10.0);
  EXPECT_DOUBLE_EQ(w.sphere, 1.0);
  // Cylinder below 5x the sphere's: the axis, 0.001 / loss capped at 0.5.
  w = JointFitWeightsFromLosses(0.001, 0.004, 10.0);
  EXPECT_EQ(w.sphere, 0.0);
  EXPECT_DOUBLE_EQ(w.cylinder, 0.25);
  w = JointFitWeightsFromLosses(0.001, 1e-5, 10.0);
  EXPECT_DOUBLE_EQ(w.cylinder, 0.5);
  // No cylinder: the centre.
  w = JointFitWeightsFromLosses(0.02, std::numeric_limits<double>::infinity(), 10.0);
  EXPECT_DOUBLE_EQ(w.sphere, 0.5);
  // Markers that hardly move relative to each other: no axis, the centre at a tenth, capped at 0.1.
  w = JointFitWeightsFromLosses(0.02, 1e-5, 1.0);
  EXPECT_DOUBLE_EQ(w.sphere, 0.05);
  EXPECT_EQ(w.cylinder, 0.0);
  EXPECT_DOUBLE_EQ(JointFitWeightsFromLosses(1e-6, 1.0, 1.0).sphere, 0.1);
  SphereCylinderFitOptions bad;
  bad.iterations = 0;
  EXPECT_NE(test::ErrorOf([&] { bad.Validate(); }).find("joint_fit.iterations"), std::string::npos);
}

TEST(JointFit, VariabilityIsZeroOnOneRigidBodyAndGrowsAcrossAJoint) {
  const Trial t;
  EXPECT_LT(JointMarkerVariability(t.rec, t.Columns({"RTHI", "RTH1", "RTH2", "RTH3"})), 1e-9);
  const double knee = JointMarkerVariability(t.rec, t.Columns({"RTHI", "RTH1", "RTH2", "RTH3", "RSH1", "RSH2", "RSH3"}));
  std::printf("knee variability over %d frames: %.2f\n", t.rec.NumFrames(), knee);
  EXPECT_GT(knee, 3.0);  // AddBiomechanics' cut-off
}

TEST(JointFit, TooFewObservedMarkersIsAnError) {
  const Trial t;
  const std::vector<Eigen::Vector3d> start = t.hip;
  EXPECT_NE(test::ErrorOf([&] { FitJointCentreSphere(t.rec, t.Columns({"RASI", "RTHI"}), start); }).find("needs 3 markers"),
            std::string::npos);
}

}  // namespace
}  // namespace legtrack
