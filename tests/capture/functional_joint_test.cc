// Functional hip joint centres by SCoRE (capture/functional_joint.h) on simulated marker trials
// (sim/markers.h) whose hip centres are known: exact without noise, within a few millimetres with
// the simulator's soft-tissue artefact and noise, and an error for a hinge-only motion.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <initializer_list>
#include <vector>

#include "capture/functional_joint.h"
#include "model/kinematics.h"
#include "model/model_generator.h"
#include "model/motion.h"
#include "sim/body.h"
#include "sim/markers.h"
#include "tests/capture/simulated_trials.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

// The generated model with a four-marker cluster on the right thigh (the generator's thigh carries
// two markers, THI and KNE; SCoRE needs three per segment).
LegModel ModelWithThighCluster() {
  LegModelDefinition def = GenerateLegModelDefinition(AnthropometricMeasures{}, MeshGeneratorOptions{});
  def.markers.push_back({"RTH1", "thigh_r", Eigen::Vector3d(0.07, -0.02, -0.12)});
  def.markers.push_back({"RTH2", "thigh_r", Eigen::Vector3d(0.06, -0.05, -0.25)});
  def.markers.push_back({"RTH3", "thigh_r", Eigen::Vector3d(0.02, -0.08, -0.18)});
  return LegModel::FromDefinition(def, "test model");
}

// The model's markers along `motion` by the simulator (sim/markers.h, options `sim`, seed 7), every
// frame of the motion's span at sim.frame_rate.
MarkerRecording SimulateTrial(const LegModel& model, const Motion& motion, const SimMarkerOptions& sim) {
  const int n = static_cast<int>(std::floor(motion.times.back() * sim.frame_rate));
  return SimulateMarkerTrial(model, motion, 0.0, n, sim, 7, "motion");
}

// The recording columns of `names` (a cluster).
std::vector<int> Columns(const MarkerRecording& rec, std::initializer_list<const char*> names) {
  std::vector<int> columns;
  for (const char* m : names) columns.push_back(rec.RequireMarker(m));
  return columns;
}
constexpr std::initializer_list<const char*> kPelvisCluster = {"RASI", "LASI", "RPSI", "LPSI"};
constexpr std::initializer_list<const char*> kThighCluster = {"RTHI", "RTH1", "RTH2", "RTH3"};

Motion WalkingMotion(const LegModel& model) { return test::NoiseFreeMotion(MotionKind::kWalking, model); }

struct Result {
  FunctionalJointCentre score;
  double max_error = 0.0;     // m, per-frame centre (midpoint of both sides) against the model's
  double pelvis_error = 0.0;  // m, RMS over frames of the pelvis side R_a c_a + t_a against the model's
};

Result Estimate(const LegModel& model, const Motion& motion, const SimMarkerOptions& sim) {
  const MarkerRecording rec = SimulateTrial(model, motion, sim);
  const std::vector<int> pelvis = Columns(rec, kPelvisCluster), thigh = Columns(rec, kThighCluster);
  Result r{EstimateFunctionalJointCentre(rec, pelvis, thigh), 0.0, 0.0};
  std::vector<Eigen::Vector3d> ref_a;
  for (int m : pelvis) ref_a.push_back(rec.Position(r.score.reference_frame_a, m));
  double sum_sq = 0;
  LegState state(model);
  for (int f = 0; f < rec.NumFrames(); ++f) {
    if (!r.score.centre_in_world[f].allFinite()) continue;
    UpdateKinematics(model, PoseAtTime(motion, f / sim.frame_rate), &state);
    const Eigen::Vector3d truth = state.world_from_segment(model.SegmentIndex("thigh_r")).translation;
    r.max_error = std::max(r.max_error, (r.score.centre_in_world[f] - truth).norm());
    std::vector<Eigen::Vector3d> now;
    for (int m : pelvis) now.push_back(rec.Position(f, m));
    Eigen::Matrix3d R;
    Eigen::Vector3d t;
    EXPECT_TRUE(FitRigidTransform(ref_a, now, &R, &t));
    sum_sq += (R * r.score.centre_in_a_reference + t - truth).squaredNorm();
  }
  r.pelvis_error = std::sqrt(sum_sq / r.score.num_frames);
  return r;
}

TEST(FunctionalJoint, ScoreRecoversTheHipCentreExactlyWithoutNoise) {
  const LegModel model = ModelWithThighCluster();
  SimMarkerOptions sim;
  sim.soft_tissue_sd = sim.soft_tissue_gain_sd = sim.noise_sd = 0.0;
  const Result r = Estimate(model, WalkingMotion(model), sim);
  std::printf("noise-free walking: %s, max error %.2e mm\n", r.score.BriefReport().c_str(), 1000 * r.max_error);
  EXPECT_LT(r.max_error, 1e-6);
  EXPECT_LT(r.score.rms_residual, 1e-6);
}

TEST(FunctionalJoint, ScoreIsWithinAFewMillimetresWithMeasurementNoise) {
  const LegModel model = ModelWithThighCluster();
  SimMarkerOptions sim;
  sim.soft_tissue_sd = sim.soft_tissue_gain_sd = 0.0;  // 0.5 mm white noise only
  const Result r = Estimate(model, WalkingMotion(model), sim);
  std::printf("walking, 0.5 mm noise: %s, max error %.2f mm, pelvis-side RMS %.2f mm\n", r.score.BriefReport().c_str(),
              1000 * r.max_error, 1000 * r.pelvis_error);
  EXPECT_LT(r.pelvis_error, 0.002);  // measured 0.8 mm
  EXPECT_LT(r.max_error, 0.003);     // measured 2.0 mm
}

TEST(FunctionalJoint, SoftTissueArtefactBiasesScoreOnWalking) {
  const LegModel model = ModelWithThighCluster();
  const Result r = Estimate(model, WalkingMotion(model), SimMarkerOptions{});  // 2 mm + 5 mm/rad skin, 0.5 mm noise
  std::printf("walking with skin motion and noise: %s, max error %.2f mm, pelvis-side RMS %.2f mm\n",
              r.score.BriefReport().c_str(), 1000 * r.max_error, 1000 * r.pelvis_error);
  // SHORTFALL: "within a few mm" holds for measurement noise (above), not for the simulator's
  // soft-tissue artefact: the skin offset that follows the hip angles (5 mm/rad per coefficient)
  // moves both clusters with the joint, which SCoRE reads as a shifted centre; over walking's small
  // hip range (flexion -20..+30, adduction +-8 deg) the pelvis-side centre is 33 mm off (the smooth
  // 2 mm wobble alone gives 10 mm, the coupling alone 31 mm). A wider range of motion (a star arc)
  // or an artefact-compensating variant would be needed before using it for scaling.
  EXPECT_LT(r.pelvis_error, 0.035);
}

// `motion` with every angle but right hip flexion at 0: the thigh turns about one axis only.
Motion HipFlexionOnly(Motion motion) {
  for (LegPose& p : motion.poses) {
    const double flexion = p.angles[kHipFlexionR];
    p.angles.setZero();
    p.angles[kHipFlexionR] = flexion;
  }
  return motion;
}

TEST(FunctionalJoint, AHingeOnlyMotionIsAnError) {
  const LegModel model = ModelWithThighCluster();
  const Motion motion = HipFlexionOnly(WalkingMotion(model));
  SimMarkerOptions sim;
  sim.soft_tissue_sd = sim.soft_tissue_gain_sd = sim.noise_sd = 0.0;
  const std::string error = test::ErrorOf([&] { Estimate(model, motion, sim); });
  EXPECT_NE(error.find("does not determine the functional joint centre"), std::string::npos) << error;
}

// A prior (FunctionalJointPrior) at the true centre makes the hinge-only motion's centre determined,
// and the estimate is the truth; a prior elsewhere moves it along the hinge axis freely and across it
// by a fraction of its offset.
TEST(FunctionalJoint, APriorHoldsTheCentreAlongAHinge) {
  const LegModel model = ModelWithThighCluster();
  const Motion motion = HipFlexionOnly(WalkingMotion(model));
  SimMarkerOptions sim;
  sim.soft_tissue_sd = sim.soft_tissue_gain_sd = sim.noise_sd = 0.0;
  const MarkerRecording rec = SimulateTrial(model, motion, sim);
  const std::vector<int> pelvis = Columns(rec, kPelvisCluster), thigh = Columns(rec, kThighCluster);
  LegState state(model);
  std::vector<Eigen::Vector3d> truth(rec.NumFrames());
  FunctionalJointPrior at_truth, shifted;
  for (int f = 0; f < rec.NumFrames(); ++f) {
    UpdateKinematics(model, PoseAtTime(motion, f / sim.frame_rate), &state);
    truth[f] = state.world_from_segment(model.SegmentIndex("thigh_r")).translation;
    at_truth.centre_in_world.push_back(truth[f]);
    // 3 cm along the pelvis' y axis (the flexion axis) and 1 cm forward.
    shifted.centre_in_world.push_back(truth[f] + state.world_from_segment(0).rotation * Eigen::Vector3d(0.01, 0.03, 0.0));
  }
  double worst_truth = 0, worst_off_axis = 0;
  const FunctionalJointCentre a = EstimateFunctionalJointCentre(rec, pelvis, thigh, {}, &at_truth);
  const FunctionalJointCentre b = EstimateFunctionalJointCentre(rec, pelvis, thigh, {}, &shifted);
  for (int f = 0; f < rec.NumFrames(); ++f) {
    if (!a.centre_in_world[f].allFinite()) continue;
    worst_truth = std::max(worst_truth, (a.centre_in_world[f] - truth[f]).norm());
    UpdateKinematics(model, PoseAtTime(motion, f / sim.frame_rate), &state);
    const Eigen::Vector3d y = state.world_from_segment(0).rotation.col(1);
    Eigen::Vector3d d = b.centre_in_world[f] - truth[f];
    d -= d.dot(y) * y;
    worst_off_axis = std::max(worst_off_axis, d.norm());
  }
  std::printf("hinge-only hip with a prior: %s; at the truth %.2e m; prior 3 cm along and 1 cm off the axis: %.2e m off\n",
              a.BriefReport().c_str(), worst_truth, worst_off_axis);
  EXPECT_LT(worst_truth, 1e-9);
  // The motion holds the forward centimetre against the prior, not fully: measured 2.1 mm (weight 0.01
  // against walking's +-25 deg of flexion).
  EXPECT_LT(worst_off_axis, 3e-3);
  EXPECT_GT(worst_off_axis, 1e-4);
}

// The functional hinge axis between the right thigh and shank clusters against the model's knee axis
// (in the world at the thigh cluster's reference frame).
double KneeAxisErrorDeg(const Motion& motion, const SimMarkerOptions& sim, FunctionalHingeAxis* axis,
                        double* max_point_distance = nullptr) {
  LegModelDefinition def = ModelWithThighCluster().definition();
  def.markers.push_back({"RSH1", "shank_r", Eigen::Vector3d(0.06, -0.03, 0.12)});
  def.markers.push_back({"RSH2", "shank_r", Eigen::Vector3d(0.05, -0.05, 0.24)});
  def.markers.push_back({"RSH3", "shank_r", Eigen::Vector3d(-0.02, -0.06, 0.18)});
  const LegModel model = LegModel::FromDefinition(def, "test model");
  const MarkerRecording rec = SimulateTrial(model, motion, sim);
  const std::vector<int> thigh = Columns(rec, kThighCluster), shank = Columns(rec, {"RSH1", "RSH2", "RSH3"});
  *axis = EstimateFunctionalHingeAxis(rec, thigh, shank, 30.0 * M_PI / 180.0);
  LegState state(model);
  UpdateKinematics(model, PoseAtTime(motion, axis->reference_frame_a / sim.frame_rate), &state);
  const int shank_index = model.SegmentIndex("shank_r");
  Eigen::Vector3d truth = Eigen::Vector3d::Zero();
  for (const SegmentDefinition& s : def.segments) {
    if (s.name == "shank_r") truth = state.world_from_segment(shank_index).rotation * s.joints.at(0).axis;
  }
  if (max_point_distance != nullptr) {
    // The per-frame axis point's distance from the model's knee axis (through the shank origin).
    *max_point_distance = 0;
    Eigen::Vector3d axis_in_shank = Eigen::Vector3d::UnitY();
    for (const SegmentDefinition& s : def.segments) {
      if (s.name == "shank_r") axis_in_shank = s.joints.at(0).axis.normalized();
    }
    for (int f = 0; f < rec.NumFrames(); ++f) {
      if (!axis->point_in_world[f].allFinite()) continue;
      UpdateKinematics(model, PoseAtTime(motion, f / sim.frame_rate), &state);
      const Rigid3d& shank = state.world_from_segment(shank_index);
      const Eigen::Vector3d a = shank.rotation * axis_in_shank;
      Eigen::Vector3d d = axis->point_in_world[f] - shank.translation;
      d -= d.dot(a) * a;
      *max_point_distance = std::max(*max_point_distance, d.norm());
    }
  }
  return std::acos(std::min(1.0, std::abs(truth.normalized().dot(axis->axis_in_a_reference)))) * 180.0 / M_PI;
}

TEST(FunctionalJoint, HingeAxisRecoversTheKneeAxisExactlyWithoutNoise) {
  SimMarkerOptions sim;
  sim.soft_tissue_sd = sim.soft_tissue_gain_sd = sim.noise_sd = 0.0;
  FunctionalHingeAxis axis;
  double point_distance = 0;
  const double error = KneeAxisErrorDeg(WalkingMotion(ModelWithThighCluster()), sim, &axis, &point_distance);
  std::printf("noise-free walking: %s, axis error %.2e deg, axis point off the axis by %.2e m\n", axis.BriefReport().c_str(),
              error, point_distance);
  EXPECT_LT(error, 1e-6);
  EXPECT_LT(point_distance, 1e-6);
  EXPECT_LT(axis.point_rms_residual, 1e-6);
  EXPECT_LT(axis.rms_residual, 1e-6);  // acos near 1: about 1e-8 of round-off
  EXPECT_GT(axis.rotation_range, 0.5);  // walking's knee: about 60 deg
}

TEST(FunctionalJoint, HingeAxisWithMeasurementNoiseIsWithinADegree) {
  SimMarkerOptions sim;
  sim.soft_tissue_sd = sim.soft_tissue_gain_sd = 0.0;  // 0.5 mm white noise only
  FunctionalHingeAxis axis;
  const double error = KneeAxisErrorDeg(WalkingMotion(ModelWithThighCluster()), sim, &axis);
  std::printf("walking, 0.5 mm noise: %s, axis error %.2f deg\n", axis.BriefReport().c_str(), error);
  EXPECT_LT(error, 1.0);
}

TEST(FunctionalJoint, AHingeAxisNeedsARangeOfMotion) {
  Motion motion = WalkingMotion(ModelWithThighCluster());
  for (LegPose& p : motion.poses) p.angles[kKneeAngleR] = 0.1 * p.angles[kKneeAngleR];  // about 6 deg
  SimMarkerOptions sim;
  sim.soft_tissue_sd = sim.soft_tissue_gain_sd = sim.noise_sd = 0.0;
  FunctionalHingeAxis axis;
  const std::string error = test::ErrorOf([&] { KneeAxisErrorDeg(motion, sim, &axis); });
  EXPECT_NE(error.find("does not determine the functional hinge axis"), std::string::npos) << error;
}

}  // namespace
}  // namespace legtrack
