// Inverse kinematics: the exact check on simulated markers (our leg model and the exact OpenSim chain),
// the joint terms, flagged frames and the initial pelvis pose.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>
#include <regex>

#include <yaml-cpp/yaml.h>

#include "capture/convert.h"
#include "capture/convert_charts.h"
#include "capture/osim_model.h"
#include "capture/inverse_kinematics.h"
#include "capture/recording_io.h"
#include "capture/marker_filter.h"
#include "capture/marker_outliers.h"
#include "capture/marker_set.h"
#include "capture/scaling.h"
#include "capture/trc.h"
#include "core/cli.h"
#include "core/csv.h"
#include "core/hash.h"
#include "core/opensim_storage.h"
#include "core/rigid.h"
#include "core/text.h"
#include "model/kinematics.h"
#include "model/model_generator.h"
#include "model/model_io.h"
#include "model/motion.h"
#include "model/motion_io.h"
#include "prior/training_set.h"
#include "tests/capture/convert_test_helpers.h"
#include "tests/capture/simulated_trials.h"
#include "tests/cli_help.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

using test::ErrorOf;
using test::NoiseFreeMotion;
using test::SimulateMarkers;
using test::kDeg;

// ---- Exact check ---------------------------------------------------------------------------------

void ExpectExactRecovery(MotionKind kind) {
  const LegModel model = GenerateLegModel({});
  const Motion motion = NoiseFreeMotion(kind, model);
  const MarkerRecording rec = SimulateMarkers(model, motion);
  InverseKinematicsOptions options;
  options.filter.cutoff_hz = 0.0;
  const IkTrialResult result = SolveTrial(model, BuiltinMarkerSet("plug_in_gait"), rec, options);
  ASSERT_EQ(result.frames.size(), motion.NumFrames());
  double worst = 0;
  std::string worst_joint;
  for (size_t f = 0; f < motion.NumFrames(); ++f) {
    ASSERT_FALSE(result.frames[f].flagged) << result.frames[f].FlagReason();
    for (int j = 0; j < kNumJoints; ++j) {
      const double e = std::abs(result.frames[f].pose.angles[j] - motion.poses[f].angles[j]);
      if (e > worst) {
        worst = e;
        worst_joint = std::string(kJointNames[j]) + " frame " + std::to_string(f);
      }
    }
  }
  std::printf("%s: %zu frames, worst angle error %.2e deg (%s); %s\n", MotionKindToString(kind).c_str(),
              motion.NumFrames(), worst / kDeg, worst_joint.c_str(), result.summary.BriefReport().c_str());
  EXPECT_LT(worst, 0.1 * kDeg) << worst_joint;
  EXPECT_LT(result.summary.max_error, 1e-5);
}

TEST(InverseKinematics, RecoversEveryAngleOfSimulatedWalking) { ExpectExactRecovery(MotionKind::kWalking); }
TEST(InverseKinematics, RecoversEveryAngleOfSimulatedJumpingJack) { ExpectExactRecovery(MotionKind::kJumpingJack); }

// lock_pelvis with start poses (SolveTrial's start_poses): every frame's pelvis stays where its start
// puts it and only the angles are solved. Started on the true poses, the angles are recovered; with
// the held pelvis 1 cm off, it stays there and the markers no longer fit exactly.
TEST(InverseKinematics, HeldPelvisStaysAtEachFramesStartPose) {
  const LegModel model = GenerateLegModel({});
  const Motion motion = NoiseFreeMotion(MotionKind::kWalking, model);
  const MarkerRecording rec = SimulateMarkers(model, motion);
  InverseKinematicsOptions options;
  options.filter.cutoff_hz = 0.0;
  options.lock_pelvis = true;
  for (const double shift : {0.0, 0.01}) {
    std::vector<LegPose> start = motion.poses;
    for (LegPose& p : start) p.world_from_pelvis.translation.x() += shift;
    const IkTrialResult result = SolveTrial(model, BuiltinMarkerSet("plug_in_gait"), rec, options, nullptr, &start);
    ASSERT_EQ(result.frames.size(), motion.NumFrames());
    double worst_pelvis = 0, worst_angle = 0;
    for (size_t f = 0; f < motion.NumFrames(); ++f) {
      ASSERT_FALSE(result.frames[f].flagged) << result.frames[f].FlagReason();
      const Rigid3d& held = result.frames[f].pose.world_from_pelvis;
      worst_pelvis = std::max({worst_pelvis, (held.translation - start[f].world_from_pelvis.translation).norm(),
                               (held.rotation - start[f].world_from_pelvis.rotation).norm()});
      for (int j = 0; j < kNumJoints; ++j) {
        worst_angle = std::max(worst_angle, std::abs(result.frames[f].pose.angles[j] - motion.poses[f].angles[j]));
      }
    }
    EXPECT_LT(worst_pelvis, 1e-12) << shift;
    if (shift == 0.0) {
      EXPECT_LT(worst_angle, 0.1 * kDeg);
      EXPECT_LT(result.summary.max_error, 1e-5);
    } else {
      EXPECT_GT(result.summary.mean_rms_error, 1e-3) << result.summary.BriefReport();  // the pelvis markers 1 cm off
    }
  }
}

// The same on the exact OpenSim chain of an .osim (walker knee): markers simulated by the chain from
// known angles, IK on the chain. The fixed-axis LegModel of the same file, for contrast, cannot
// follow the knee's coupled motion.
TEST(InverseKinematics, ExactOpenSimChainRecoversSimulatedWalking) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  OsimLegModelAndChain osim =
      ReadOsimLegModelAndChain(mocap / "addbio_opencap_subject4/Models/optimized_scale_and_markers.osim");
  const Motion motion = NoiseFreeMotion(MotionKind::kWalking, osim.model);
  std::vector<std::string> names;
  for (int m = 0; m < osim.model.num_markers(); ++m) names.push_back(osim.model.marker(m).name);
  MarkerRecording rec(names, motion.sample_rate, static_cast<int>(motion.NumFrames()), "simulated.trc");
  double max_knee = 0;
  for (size_t f = 0; f < motion.NumFrames(); ++f) {
    const std::vector<Eigen::Vector3d> points = osim.chain.MarkersInWorld(motion.poses[f]);
    for (int m = 0; m < osim.model.num_markers(); ++m) rec.SetPosition(static_cast<int>(f), m, points[m]);
    rec.SetTime(static_cast<int>(f), motion.times[f]);
    max_knee = std::max(max_knee, motion.poses[f].angles[kKneeAngleR]);
  }
  ASSERT_GT(max_knee, 40 * kDeg);
  InverseKinematicsOptions options;
  options.filter.cutoff_hz = 0.0;
  const MarkerSet set = BuiltinMarkerSet("addbio_opencap");
  double worst[2] = {0, 0};
  IkSummary summaries[2];
  for (int exact = 0; exact < 2; ++exact) {
    const IkTrialResult result = SolveTrial(osim.model, set, rec, options, exact ? &osim.chain : nullptr);
    summaries[exact] = result.summary;
    for (size_t f = 0; f < motion.NumFrames(); ++f) {
      ASSERT_FALSE(result.frames[f].flagged) << result.frames[f].FlagReason();
      for (int j = 0; j < kNumJoints; ++j) {
        worst[exact] = std::max(worst[exact], std::abs(result.frames[f].pose.angles[j] - motion.poses[f].angles[j]));
      }
    }
  }
  std::printf("walker knee, simulated walking: worst angle error %.2e deg on the exact chain (%s), %.2f deg on the "
              "fixed-axis LegModel (marker max %.1f mm)\n",
              worst[1] / kDeg, summaries[1].BriefReport().c_str(), worst[0] / kDeg, 1e3 * summaries[0].max_error);
  EXPECT_LT(worst[1], 0.1 * kDeg);
  EXPECT_LT(summaries[1].max_error, 1e-5);
  EXPECT_GT(worst[0], 1.0 * kDeg);  // the approximation shows
}

// The joint terms (FunctionalJointTargetOptions) on noise-free markers simulated by the exact chain,
// with the model file's tracking markers left out of the fit as AddBiomechanics does: the SCoRE hip
// centres of rigid clusters are the model's hip centres, so the fit still recovers the angles; the
// walker knee is no hinge, so its functional axis misses the knee centre's path by millimetres and
// pulls the angles off by a measured amount.
TEST(InverseKinematics, JointTermsOnSimulatedMarkersOfTheExactChain) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  OsimReadSummary summary;
  OsimLegModelAndChain osim =
      ReadOsimLegModelAndChain(mocap / "addbio_opencap_subject4/Models/optimized_scale_and_markers.osim", {}, &summary);
  EXPECT_EQ(summary.markers_not_fixed.size(), 18u);  // R/L_HJC, the thigh and shank clusters
  const Motion motion = NoiseFreeMotion(MotionKind::kWalking, osim.model);
  std::vector<std::string> names;
  for (int m = 0; m < osim.model.num_markers(); ++m) names.push_back(osim.model.marker(m).name);
  MarkerRecording rec(names, motion.sample_rate, static_cast<int>(motion.NumFrames()), "simulated.trc");
  for (size_t f = 0; f < motion.NumFrames(); ++f) {
    const std::vector<Eigen::Vector3d> points = osim.chain.MarkersInWorld(motion.poses[f]);
    for (int m = 0; m < osim.model.num_markers(); ++m) rec.SetPosition(static_cast<int>(f), m, points[m]);
    rec.SetTime(static_cast<int>(f), motion.times[f]);
  }
  InverseKinematicsOptions options;
  options.filter.cutoff_hz = 0.0;
  options.excluded_markers = summary.markers_not_fixed;
  options.joint_targets.enabled = true;
  options.joint_targets.estimator = JointTargetEstimator::kFunctional;
  const MarkerSet set = BuiltinMarkerSet("addbio_opencap");
  double worst[2] = {0, 0};
  for (int knee = 0; knee < 2; ++knee) {
    options.joint_targets.knee_axis_weight = knee ? 0.3 : 0.0;
    const IkTrialResult result = SolveTrial(osim.model, set, rec, options, &osim.chain);
    for (const std::string& line : result.summary.joint_targets) std::printf("  %s\n", line.c_str());
    ASSERT_EQ(result.summary.joint_target_names.size(), knee ? 4u : 2u);
    for (size_t k = 0; k < result.summary.joint_target_names.size(); ++k) {
      std::printf("  %s: model centre %.3f mm from its target\n", result.summary.joint_target_names[k].c_str(),
                  1e3 * result.summary.joint_target_rms[k]);
      if (knee == 0) {
        EXPECT_LT(result.summary.joint_target_rms[k], 1e-6);  // hip centres met
      }
    }
    for (size_t f = 0; f < motion.NumFrames(); ++f) {
      ASSERT_FALSE(result.frames[f].flagged) << result.frames[f].FlagReason();
      for (int j = 0; j < kNumJoints; ++j) {
        worst[knee] = std::max(worst[knee], std::abs(result.frames[f].pose.angles[j] - motion.poses[f].angles[j]));
      }
    }
    std::printf("joint terms, simulated walking on the walker knee, %s: worst angle error %.2e deg (%s)\n",
                knee ? "hip centres + knee axes (0.3)" : "hip centres", worst[knee] / kDeg, result.summary.BriefReport().c_str());
  }
  EXPECT_LT(worst[0], 0.01 * kDeg);
  // Measured 0.32 deg: the knee centre lies 3.7 mm (RMS) off the functional axis of the walker knee,
  // whose term pulls the angles (and the hip centres by 0.1 mm) towards it.
  EXPECT_LT(worst[1], 0.5 * kDeg);
  EXPECT_GT(worst[1], worst[0]);
  // AddBiomechanics' sphere / cylinder fits (from the first pass, which recovers the motion here):
  // 500 steps from the true centres leave the targets off them by the fits' smoothing and the
  // walker knee's departure from a hinge, measured below.
  options.joint_targets.estimator = JointTargetEstimator::kSphereCylinder;
  const IkTrialResult result = SolveTrial(osim.model, set, rec, options, &osim.chain);
  for (const std::string& line : result.summary.joint_targets) std::printf("  %s\n", line.c_str());
  ASSERT_EQ(result.summary.joint_target_names.size(), 4u);
  double worst_fit = 0;
  for (size_t f = 0; f < motion.NumFrames(); ++f) {
    ASSERT_FALSE(result.frames[f].flagged) << result.frames[f].FlagReason();
    for (int j = 0; j < kNumJoints; ++j) {
      worst_fit = std::max(worst_fit, std::abs(result.frames[f].pose.angles[j] - motion.poses[f].angles[j]));
    }
  }
  std::printf("sphere / cylinder joint terms, simulated walking: worst angle error %.3f deg (%s)\n", worst_fit / kDeg,
              result.summary.BriefReport().c_str());
  // Measured 1.76 deg, the model's hip centres 0.6 mm (RMS) from their sphere centres and the knee
  // centres 7-8 mm from their lines: on a noise-free trial the method's own bias. The fits start on
  // the true centres (the first pass is exact here) and move off them within the 500 steps: the
  // sphere's smoothing holds back the walking centre, and the walker knee is no hinge (its centre
  // translates), so no line fits its markers exactly, yet its loss is the lower and takes the term.
  // The cylinders start, as AddBiomechanics', on the knee's axis in femur coordinates read as
  // ground ones, off its world axis by the femur's turn: started on the world axis (CylinderStartAxis
  // ::kWorld) the bias was 1.43 deg, knee centres 5-6 mm from their lines.
  EXPECT_LT(worst_fit, 1.9 * kDeg);
  EXPECT_GT(worst_fit, worst[0]);
}

TEST(InverseKinematics, JointTargetEstimatorNames) {
  for (JointTargetEstimator e : {JointTargetEstimator::kFunctional, JointTargetEstimator::kSphereCylinder}) {
    EXPECT_EQ(StringToJointTargetEstimator(JointTargetEstimatorToString(e)), e);
  }
  EXPECT_EQ(JointTargetEstimatorToString(JointTargetEstimator::kSphereCylinder), "sphere_cylinder");
  const std::string error = test::ErrorOf([] { StringToJointTargetEstimator("score", "--joint-targets"); });
  EXPECT_NE(error.find("--joint-targets"), std::string::npos) << error;
  EXPECT_NE(error.find("functional"), std::string::npos) << error;
  InverseKinematicsOptions options;
  options.joint_targets.fit.iterations = 0;
  EXPECT_NE(test::ErrorOf([&] { options.Validate(); }).find("joint_fit.iterations"), std::string::npos);
  // The cylinder fits' start: AddBiomechanics' by default.
  EXPECT_EQ(options.joint_targets.cylinder_start, CylinderStartAxis::kParentCoordinates);
  for (CylinderStartAxis a : {CylinderStartAxis::kWorld, CylinderStartAxis::kParentCoordinates}) {
    EXPECT_EQ(StringToCylinderStartAxis(CylinderStartAxisToString(a)), a);
  }
  EXPECT_EQ(CylinderStartAxisToString(CylinderStartAxis::kParentCoordinates), "parent_coordinates");
  const std::string start_error = test::ErrorOf([] { StringToCylinderStartAxis("parent"); });
  EXPECT_NE(start_error.find("ik.joint_targets.cylinder_start"), std::string::npos) << start_error;
  EXPECT_NE(start_error.find("world"), std::string::npos) << start_error;
}

TEST(InverseKinematics, FramesWithTooFewMarkersOnASegmentAreFlagged) {
  const LegModel model = GenerateLegModel({});
  const Motion motion = NoiseFreeMotion(MotionKind::kWalking, model);
  MarkerRecording rec = SimulateMarkers(model, motion);
  rec.SetMissing(10, rec.MarkerIndex("RHEE"));
  for (int f = 20; f < 25; ++f) {
    rec.SetMissing(f, rec.MarkerIndex("RASI"));
    rec.SetMissing(f, rec.MarkerIndex("LASI"));
  }
  InverseKinematicsOptions options;
  options.filter.cutoff_hz = 0.0;
  const IkTrialResult result = SolveTrial(model, BuiltinMarkerSet("plug_in_gait"), rec, options);
  EXPECT_TRUE(result.frames[10].flagged);
  EXPECT_EQ(result.frames[10].FlagReason(), "foot_r has 1 of the 2 markers needed (missing RHEE)");
  EXPECT_EQ(result.frames[22].FlagReason(), "pelvis has 2 of the 3 markers needed (missing RASI, LASI)");
  for (int f = 20; f < 25; ++f) EXPECT_TRUE(result.frames[f].flagged);
  EXPECT_FALSE(result.frames[11].flagged);
  EXPECT_FALSE(result.frames[26].flagged);
  EXPECT_NEAR(result.frames[26].pose.angles[kKneeAngleR], motion.poses[26].angles[kKneeAngleR], 0.1 * kDeg);
  EXPECT_EQ(result.summary.num_flagged, 6);
}

TEST(InverseKinematics, InitialPelvisPoseNeedsThreePelvisMarkersNotOnALine) {
  const LegModel model = GenerateLegModel({});
  const Motion motion = NoiseFreeMotion(MotionKind::kWalking, model);
  const MarkerRecording rec = SimulateMarkers(model, motion);
  const std::vector<IkMarker> markers = IkMarkersForRecording(model, BuiltinMarkerSet("plug_in_gait"), rec);
  std::vector<Eigen::Vector3d> measured;
  std::vector<int> pelvis;  // indices into `markers`
  for (size_t i = 0; i < markers.size(); ++i) {
    measured.push_back(rec.Position(30, markers[i].recording_marker));
    if (model.marker_segment(markers[i].model_marker) == 0) pelvis.push_back(static_cast<int>(i));
  }
  ASSERT_GE(pelvis.size(), 3u);
  LegPose pose;
  ASSERT_TRUE(InitialPoseFromPelvis(model, markers, measured, &pose));
  EXPECT_LT((pose.world_from_pelvis.rotation - motion.poses[30].world_from_pelvis.rotation).norm(), 1e-9);
  EXPECT_LT((pose.world_from_pelvis.translation - motion.poses[30].world_from_pelvis.translation).norm(), 1e-9);
  // Three pelvis markers left, the third moved onto the line through the other two (in the model as
  // well): the rotation about that line is open, so there is no start.
  for (size_t k = 3; k < pelvis.size(); ++k) measured[pelvis[k]] = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  LegModelDefinition def = model.definition();
  std::vector<Eigen::Vector3d> offsets;
  for (int k = 0; k < 3; ++k) offsets.push_back(model.marker(markers[pelvis[k]].model_marker).offset);
  EXPECT_TRUE(InitialPoseFromPelvis(model, markers, measured, &pose));
  measured[pelvis[2]] = 0.5 * (measured[pelvis[0]] + measured[pelvis[1]]);
  for (MarkerDefinition& m : def.markers) {
    if (m.name == markers[pelvis[2]].name) m.offset = 0.5 * (offsets[0] + offsets[1]);
  }
  const LegModel collinear = LegModel::FromDefinition(def);
  EXPECT_FALSE(InitialPoseFromPelvis(collinear, markers, measured, &pose));
}

}  // namespace
}  // namespace legtrack
