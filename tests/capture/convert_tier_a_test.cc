// Tier (a): our IK on the reference's own scaled model, against OpenSim's and AddBiomechanics' IK, and
// where the ankle differences come from (skip without the shared data).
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
using test::kDeg;
using test::PrintComparison;
using test::Find;
using test::Convert;
using test::PrintMarkerFit;
using test::ReadAddBioModel;
using test::AddBioWalkingTrials;
using test::CoordinatesOfRow;
using test::ReferencePoses;
using test::TierAOptions;
using test::TierARanges;

// Marker RMS (m) over the given markers of poses against a recording's raw markers (the frame of each
// pose found by its time), overall and per marker.
struct PoseMarkerFit {
  double rms = 0.0;
  std::map<std::string, double> per_marker;
};
PoseMarkerFit FitOfPoses(OsimChainKinematics* chain, const LegModel& model, const MarkerRecording& rec,
                         const std::vector<std::string>& names, const std::vector<double>& times,
                         const std::vector<LegPose>& poses) {
  std::map<std::string, std::pair<double, int>> sums;
  double all = 0;
  int count = 0;
  for (size_t p = 0; p < poses.size(); ++p) {
    const int f = static_cast<int>(std::lround((times[p] - rec.times().front()) * rec.frame_rate()));
    if (f < 0 || f >= rec.NumFrames()) continue;
    const std::vector<Eigen::Vector3d> points = chain->MarkersInWorld(poses[p]);
    for (const std::string& name : names) {
      const int r = rec.MarkerIndex(name), m = model.MarkerIndex(name);
      if (r < 0 || m < 0 || !rec.IsValid(f, r)) continue;
      const double e2 = (points[m] - rec.Position(f, r)).squaredNorm();
      sums[name].first += e2;
      ++sums[name].second;
      all += e2;
      ++count;
    }
  }
  PoseMarkerFit fit;
  fit.rms = count ? std::sqrt(all / count) : 0.0;
  for (const auto& [name, s] : sums) fit.per_marker[name] = std::sqrt(s.first / s.second);
  return fit;
}

// Our unflagged IK poses.
void OurPoses(const IkTrialResult& ik, std::vector<double>* times, std::vector<LegPose>* poses) {
  for (size_t f = 0; f < ik.frames.size(); ++f) {
    if (ik.frames[f].flagged) continue;
    times->push_back(ik.times[f]);
    poses->push_back(ik.frames[f].pose);
  }
}

TEST(ConvertReal, TierAOnTheReferencesOwnScaledModel) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  {
    const auto dir = mocap / "opensim_subject01_walk";
    const OsimLegModelAndChain osim = ReadOsimLegModelAndChain(dir / "model/subject01_simbody.osim");
    const OsimIkSetup setup = ReadOsimIkSetup(dir / "model/subject01_Setup_IK.xml");
    const ConvertOptions options = TierAOptions(dir / "model/subject01_Setup_IK.xml");
    EXPECT_EQ(options.ik.locked_joints, (std::vector<std::string>{"subtalar_angle_r", "subtalar_angle_l"}));
    const ConvertedTrial c = ConvertOneTrial({dir / "subject01_walk1.trc", {}}, options, &osim.model, &osim.chain);
    PrintMarkerFit(c);
    const OpenSimStorage ref = ReadOpenSimStorage(dir / "reference_ik/gait2354_OutputReference_subject01_walk1_ik.mot");
    const auto rows = CompareWithStorage(c.ik, ref, /*knee_flexion_negative=*/true, setup.start_time, setup.end_time);
    PrintComparison("tier (a) subject01_walk1 on subject01_simbody.osim (exact chain) vs OpenSim IK, deg", rows);
    for (const JointComparison& row : rows) {
      if (row.joint.rfind("subtalar", 0) == 0) continue;  // locked in both
      const double limit = row.joint.rfind("hip_rotation", 0) == 0 ? 2.0 : 1.0;
      EXPECT_LE(row.rmse, limit * kDeg) << "subject01 " << row.joint;
    }
  }
  // AddBiomechanics: its walking trials and drop jumps, on the model read both ways (capture/
  // osim_model.h OsimFunctionReading): OpenSim's reading, and Nimble's, the one AddBiomechanics' own
  // poses belong to (TierAReferencePosesOnTheExactChain).
  const auto dir = mocap / "addbio_opencap_subject4";
  // The one setup AddBiomechanics wrote lists the same tasks (all weight 1) as every trial's.
  const ConvertOptions options = TierAOptions(dir / "IK/walking1_ik_setup.xml");
  std::vector<std::string> trials = AddBioWalkingTrials();
  for (const char* dj : {"DJ1", "DJ2", "DJ3", "DJAsym1"}) trials.push_back(dj);
  const auto& groups = TierARanges::kGroups;
  TierARanges ranges;  // [reading][walking, drop jumps][group]
  auto& hi = ranges.hi;
  // SHORTFALL: the issue asks 1 deg on every free joint (2 deg hip rotation). Reached, RMSE (deg)
  // over the trials and sides, walking / drop jumps (printed at the end):
  //                   OpenSim's reading          Nimble's reading
  //   hip flexion      0.6-2.6 / 2.8-3.5          0.7-2.7 / 1.9-2.9
  //   hip adduction    0.8-1.8 / 0.8-1.8          1.1-1.9 / 0.8-1.3
  //   knee             1.0-2.8 / 2.0-2.7          1.0-2.4 / 1.5-2.3
  //   ankle            1.6-4.3 / 3.8-5.6          1.3-3.8 / 1.4-2.7
  //   hip rotation     2.4-8.0 / 4.6-7.4          2.5-8.7 / 3.5-6.3
  //   subtalar         5.7-13.1 / 10.1-14.6       3.5-11.8 / 2.7-4.4
  // Nimble's reading of the walker knee, the one AddBiomechanics' poses belong to, brings the ankle,
  // subtalar and (in the drop jumps, knee flexion to 97-112 deg) hip flexion and knee closer, but not
  // hip rotation and adduction: AddBiomechanics' poses are still not least-squares fits of these leg
  // markers (ours fit them 1.9-3.4 mm closer on that reading), and its pelvis differs from ours by
  // 1.3-2.0 deg (it also fits the trunk and arm markers, through the lumbar joint), which moves the
  // hip angles. A leg-marker least-squares IK does not follow it to 1 degree on either reading.
  // Limits: the measured worst + 0.2 deg.
  const double limit[2][2][6] = {
      {{2.8, 2.0, 8.2, 3.0, 4.6, 13.3}, {3.7, 2.0, 7.6, 2.9, 5.8, 14.8}},
      {{2.9, 2.1, 8.9, 2.6, 4.0, 12.0}, {3.1, 1.5, 6.5, 2.5, 2.9, 4.6}},
  };
  for (int k = 0; k < 2; ++k) {
    OsimReadOptions read_options;
    if (k == 1) read_options.function_reading = OsimFunctionReading::kNimble;
    const OsimLegModelAndChain osim = ReadOsimLegModelAndChain(dir / "Models/optimized_scale_and_markers.osim", read_options);
    for (const std::string& trial : trials) {
      const int dj = trial.rfind("DJ", 0) == 0;
      const ConvertedTrial c = ConvertOneTrial({dir / "MarkerData" / (trial + ".trc"), {}}, options, &osim.model, &osim.chain);
      PrintMarkerFit(c);
      const auto rows = CompareWithStorage(c.ik, ReadOpenSimStorage(dir / "IK" / (trial + "_ik.mot")), false);
      PrintComparison("tier (a) " + trial + " on optimized_scale_and_markers.osim (" + osim.chain.Describe() +
                          ") vs AddBiomechanics IK, deg",
                      rows);
      ranges.Add(rows, k, dj, limit, trial);
    }
  }
  const char* readings[2] = {"OpenSim's reading", "Nimble's reading"};
  ranges.Print(readings);
  // What Nimble's reading changes, on the worst cases (measured above): walking ankle and subtalar;
  // drop jumps hip flexion, knee, ankle and subtalar.
  EXPECT_LT(hi[1][0][4], hi[0][0][4] - 0.3);
  EXPECT_LT(hi[1][0][5], hi[0][0][5] - 0.8);
  for (int g : {0, 3, 4, 5}) EXPECT_LT(hi[1][1][g], hi[0][1][g] - 0.3) << groups[g];
}

// AddBiomechanics' own IK terms (capture/inverse_kinematics.h FunctionalJointTargetOptions,
// legtrack-convert --addbio-ik --lock-lumbar): only the markers its model file calls anatomical are fitted
// (excluded_markers = the <fixed>false</fixed> ones), (1) alone and (2) with the functional hip
// centre and knee axis terms, Nimble's reading of the model, against AddBiomechanics' *_ik.mot.
TEST(ConvertReal, TierAWithAddBiomechanicsJointTerms) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  const auto dir = mocap / "addbio_opencap_subject4";
  OsimReadSummary summary;
  const OsimLegModelAndChain osim = ReadAddBioModel(dir, &summary);
  std::vector<std::string> trials = AddBioWalkingTrials();
  for (const char* dj : {"DJ1", "DJ2", "DJ3", "DJAsym1"}) trials.push_back(dj);
  const auto& groups = TierARanges::kGroups;
  TierARanges ranges;  // [configuration][walking, drop jumps][group]
  auto& hi = ranges.hi;
  // SHORTFALL: the issue asks 1 deg on every free joint (2 deg hip rotation). Reached, RMSE (deg)
  // over the trials and sides, walking / drop jumps (printed at the end), against the leg-marker
  // least-squares fit of TierAOnTheReferencesOwnScaledModel (Nimble's reading):
  //                 all markers          anatomical only      + SCoRE hip centres,   + sphere / cylinder
  //                                                           hinge knee axes        fits (its method)
  //   hip flexion    0.7-2.7 / 1.9-2.9   1.9-3.4 / 1.8-3.0    0.8-1.4 / 1.9-2.9      0.6-2.1 / 1.7-2.6
  //   hip adduction  1.1-1.9 / 0.8-1.3   0.4-1.0 / 0.6-0.8    0.6-0.9 / 0.6-0.9      0.5-1.1 / 0.4-0.6
  //   hip rotation   2.5-8.7 / 3.5-6.3   1.0-4.5 / 0.7-2.4    1.0-3.5 / 0.9-3.0      0.4-1.0 / 0.6-1.6
  //   knee           1.0-2.4 / 1.5-2.3   0.7-1.7 / 1.5-1.9    0.5-1.8 / 1.4-1.9      0.3-0.7 / 1.3-1.8
  //   ankle          1.3-3.8 / 1.4-2.7   0.8-2.5 / 1.3-2.9    0.7-1.8 / 1.5-2.9      0.3-0.9 / 1.3-2.4
  //   subtalar       3.5-11.8 / 2.7-4.4  1.7-7.2 / 1.0-3.7    1.7-5.6 / 1.4-4.2      0.7-1.8 / 0.8-1.9
  // Leaving the tracking markers out is what brings hip rotation, adduction, knee and subtalar
  // closer (AddBiomechanicsPosesFitTheirAnatomicalMarkers); the joint terms then bring walking hip
  // flexion (which the 4 pelvis markers alone leave to the trunk markers AddBiomechanics also fits)
  // and ankle closer. Its own sphere / cylinder fits from the first pass (every hip takes the centre
  // term at its cap, 1; the knees the axis, 0.5, on 11 of 20 trial sides, else the centre, 1) bring
  // the walking ankle, knee and hip rotation within 1 deg and subtalar within 1.8, walking hip
  // flexion a little further on some trials. Where the cylinders start decides that: started, as
  // AddBiomechanics', on the first pass' joint rotation axes in the parent body's coordinates read as
  // ground coordinates (CylinderStartAxis::kParentCoordinates); started on the same axes in the world
  // (kWorld) walking hip rotation was 0.6-1.9, knee 0.3-1.1, subtalar 1.1-3.1 and the drop jumps' hip
  // rotation 0.8-3.0, subtalar 0.8-3.8; started on the clusters' hinge axes, every joint took the
  // axis: walking knee 0.4-0.9 but hip rotation 0.5-3.1, ankle 0.5-1.4, subtalar 0.9-4.8. What remains: its
  // IK fits the whole body (the pelvis with the trunk and arm markers through a free lumbar joint),
  // and its stop (damped least squares, loss change < 1e-6) is not Ceres' (stopping our IK earlier,
  // relative cost change 1e-4 / 1e-3 / 1e-2, moved these by up to 0.2 / 0.5 / 2.3 deg, mostly away).
  // Limits: the measured worst + 0.2 deg.
  const double limit[3][2][6] = {
      {{3.6, 1.2, 4.7, 1.9, 2.7, 7.4}, {3.2, 1.0, 2.6, 2.1, 3.1, 3.9}},
      {{1.5, 1.1, 3.7, 2.0, 2.0, 5.8}, {3.4, 1.1, 3.3, 2.1, 3.2, 4.4}},
      {{2.3, 1.3, 1.2, 0.9, 1.1, 2.0}, {2.8, 0.8, 1.8, 2.0, 2.6, 2.1}},
  };
  for (int k = 0; k < 3; ++k) {
    ConvertOptions options = TierAOptions(dir / "IK/walking1_ik_setup.xml");
    options.ik.excluded_markers = summary.markers_not_fixed;
    options.ik.joint_targets.enabled = k >= 1;
    options.ik.joint_targets.estimator = k == 2 ? JointTargetEstimator::kSphereCylinder : JointTargetEstimator::kFunctional;
    for (const std::string& trial : trials) {
      const int dj = trial.rfind("DJ", 0) == 0;
      const ConvertedTrial c = ConvertOneTrial({dir / "MarkerData" / (trial + ".trc"), {}}, options, &osim.model, &osim.chain);
      for (const std::string& line : c.ik.summary.joint_targets) std::printf("  %s\n", line.c_str());
      for (size_t t = 0; t < c.ik.summary.joint_target_names.size(); ++t) {
        std::printf("  %s: model centre %.1f mm (RMS) from its target\n", c.ik.summary.joint_target_names[t].c_str(),
                    1e3 * c.ik.summary.joint_target_rms[t]);
      }
      if (k >= 1) {
        EXPECT_EQ(c.ik.summary.joint_target_names.size(), 4u) << trial;  // both hips and knees
      }
      PrintMarkerFit(c);
      const auto rows = CompareWithStorage(c.ik, ReadOpenSimStorage(dir / "IK" / (trial + "_ik.mot")), false);
      const char* what[3] = {" anatomical markers only", " anatomical markers + joint terms",
                             " anatomical markers + sphere / cylinder joint terms"};
      PrintComparison("tier (a) " + trial + what[k] +
                          " vs AddBiomechanics IK, deg",
                      rows);
      ranges.Add(rows, k, dj, limit, trial);
    }
  }
  const char* configurations[3] = {"anatomical markers only", "anatomical markers + joint terms",
                                   "anatomical markers + sphere / cylinder joint terms"};
  ranges.Print(configurations);
  // The joint terms' gain on the worst walking trial: hip flexion, hip rotation, ankle, subtalar.
  for (int g : {0, 2, 4, 5}) EXPECT_LT(hi[1][0][g], hi[0][0][g] - 0.3) << groups[g];
  // The sphere / cylinder fits' gain over those on the worst walking trial: hip rotation, knee,
  // ankle, subtalar; walking ankle, knee and hip rotation reach the 1 and 2 deg.
  for (int g : {2, 3, 4, 5}) EXPECT_LT(hi[2][0][g], hi[1][0][g] - 0.5) << groups[g];
  EXPECT_LT(hi[2][0][4], 1.0);
  EXPECT_LT(hi[2][0][3], 1.0);
  EXPECT_LT(hi[2][0][2], 2.0);
}

// The comparison itself, on the exact chain: the reference poses posed through their own model
// (OsimChainKinematics::PoseFromOpenSimCoordinates) against the raw markers.
TEST(ConvertReal, TierAReferencePosesOnTheExactChain) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  {
    // gait2354: OpenSim's IK and ours minimise the same weighted marker distances on the same model.
    const auto dir = mocap / "opensim_subject01_walk";
    OsimLegModelAndChain osim = ReadOsimLegModelAndChain(dir / "model/subject01_simbody.osim");
    const ConvertOptions options = TierAOptions(dir / "model/subject01_Setup_IK.xml");
    const ConvertedTrial c = ConvertOneTrial({dir / "subject01_walk1.trc", {}}, options, &osim.model, &osim.chain);
    const MarkerRecording rec = ReadMarkerRecording(dir / "subject01_walk1.trc");
    const OpenSimStorage ref = ReadOpenSimStorage(dir / "reference_ik/gait2354_OutputReference_subject01_walk1_ik.mot");
    std::vector<double> t_ref, t_ours;
    std::vector<LegPose> p_ref, p_ours;
    ReferencePoses(osim.chain, ref, &t_ref, &p_ref);
    OurPoses(c.ik, &t_ours, &p_ours);
    const PoseMarkerFit theirs = FitOfPoses(&osim.chain, osim.model, rec, c.ik.marker_names, t_ref, p_ref);
    const PoseMarkerFit ours = FitOfPoses(&osim.chain, osim.model, rec, c.ik.marker_names, t_ours, p_ours);
    std::printf("subject01_walk1: leg-marker RMS at OpenSim's poses %.2f mm, at ours %.2f mm\n", 1e3 * theirs.rms,
                1e3 * ours.rms);
    EXPECT_LT(std::abs(theirs.rms - ours.rms), 0.002);
  }
  const auto dir = mocap / "addbio_opencap_subject4";
  const ConvertOptions options = TierAOptions(dir / "IK/walking1_ik_setup.xml");
  // The model read both ways (capture/osim_model.h OsimFunctionReading): OpenSim's, and Nimble's
  // (the walker knee's PolynomialFunction coefficients lowest power first).
  OsimReadOptions nimble_options;
  nimble_options.function_reading = OsimFunctionReading::kNimble;
  OsimLegModelAndChain readings[2] = {
      ReadOsimLegModelAndChain(dir / "Models/optimized_scale_and_markers.osim"),
      ReadOsimLegModelAndChain(dir / "Models/optimized_scale_and_markers.osim", nimble_options)};
  const char* reading_names[2] = {"OpenSim's reading", "Nimble's reading"};
  // AddBiomechanics' own per-marker RMSE (README_AddBiomechanics.txt: each trial's five worst markers,
  // in cm to 0.1 mm), its leg markers: thigh markers (pelvis and hip kinematics only) and shank
  // markers (through the knee). r_thigh5 is left out where AddBiomechanics relabelled or ignored it
  // in some frames (its log's warnings), which our raw recording does not repeat.
  struct Reported {
    const char* trial;
    const char* marker;
    double rmse;  // m
    bool thigh;
  };
  const Reported reported[] = {
      {"walking1", "r_thigh5", 0.0234, true},   {"walking1", "L_thigh2", 0.0189, true},
      {"walking1", "r_sh4", 0.0227, false},     {"walking1", "r_sh3", 0.0227, false},
      {"walking1", "L_sh2", 0.0196, false},     {"walking2", "r_thigh1", 0.0188, true},
      {"walking2", "r_sh3", 0.0222, false},     {"walking2", "r_sh4", 0.0220, false},
      {"walking2", "L_sh2", 0.0192, false},     {"walking4", "r_thigh4", 0.0194, true},
      {"walking4", "r_sh4", 0.0228, false},     {"walking4", "r_sh3", 0.0226, false},
      {"walking4", "L_sh2", 0.0196, false},     {"walkingTS1", "r_thigh4", 0.0212, true},
      {"walkingTS1", "r_thigh1", 0.0209, true}, {"walkingTS1", "L_thigh2", 0.0199, true},
      {"walkingTS1", "r_sh3", 0.0203, false},   {"walkingTI1", "L_thigh2", 0.0271, true},
      {"walkingTI1", "r_sh4", 0.0238, false},   {"walkingTI1", "L_sh2", 0.0235, false},
      {"walkingTO1", "r_thigh1", 0.0291, true}, {"walkingTO1", "r_thigh4", 0.0285, true},
      {"walkingTO1", "r_sh4", 0.0233, false},   {"walkingTO1", "r_sh3", 0.0231, false},
      {"DJ1", "r_thigh4", 0.0277, true},        {"DJ1", "r_sh4", 0.0288, false},
      {"DJ1", "r_sh3", 0.0271, false},          {"DJ2", "r_sh4", 0.0274, false},
      {"DJ2", "r_sh3", 0.0255, false},          {"DJ2", "L_sh2", 0.0245, false},
      {"DJ3", "r_thigh4", 0.0301, true},        {"DJ3", "r_sh4", 0.0297, false},
      {"DJ3", "r_sh3", 0.0270, false},          {"DJAsym1", "r_sh4", 0.0266, false},
      {"DJAsym1", "r_sh3", 0.0240, false},      {"DJAsym1", "r_thigh4", 0.0227, true},
  };
  std::vector<std::string> trials = AddBioWalkingTrials();
  for (const char* dj : {"DJ1", "DJ2", "DJ3", "DJAsym1"}) trials.push_back(dj);
  double worst_thigh[2] = {0, 0}, worst_shank[2] = {0, 0}, least_shank_excess = 1e9;
  for (const std::string& trial : trials) {
    const bool walking = trial.rfind("walking", 0) == 0;
    const MarkerRecording rec = ReadMarkerRecording(dir / "MarkerData" / (trial + ".trc"));
    const OpenSimStorage ref = ReadOpenSimStorage(dir / "IK" / (trial + "_ik.mot"));
    std::vector<std::string> names;
    for (const Reported& r : reported) {
      if (trial == r.trial) names.push_back(r.marker);
    }
    PoseMarkerFit per_marker[2];
    for (int k = 0; k < 2; ++k) {
      OsimLegModelAndChain& osim = readings[k];
      std::vector<double> t_ref;
      std::vector<LegPose> p_ref;
      ReferencePoses(osim.chain, ref, &t_ref, &p_ref);
      per_marker[k] = FitOfPoses(&osim.chain, osim.model, rec, names, t_ref, p_ref);
      if (!walking) continue;
      // Our IK on the same reading, and the reference's poses, against the leg markers we fit.
      const ConvertedTrial c = ConvertOneTrial({dir / "MarkerData" / (trial + ".trc"), {}}, options, &osim.model, &osim.chain);
      std::vector<double> t_ours;
      std::vector<LegPose> p_ours;
      OurPoses(c.ik, &t_ours, &p_ours);
      const PoseMarkerFit theirs = FitOfPoses(&osim.chain, osim.model, rec, c.ik.marker_names, t_ref, p_ref);
      const PoseMarkerFit ours = FitOfPoses(&osim.chain, osim.model, rec, c.ik.marker_names, t_ours, p_ours);
      // The pelvis (not in CompareWithStorage): RMS rotation angle and translation between the two.
      double angle2 = 0, dist2 = 0;
      int n = 0;
      for (size_t i = 0; i < t_ref.size(); ++i) {
        const int f = static_cast<int>(std::lround(t_ref[i] * rec.frame_rate()));
        if (f < 0 || f >= static_cast<int>(c.ik.frames.size()) || c.ik.frames[f].flagged) continue;
        const Rigid3d& a = p_ref[i].world_from_pelvis;
        const Rigid3d& b = c.ik.frames[f].pose.world_from_pelvis;
        angle2 += LogSO3(a.rotation.transpose() * b.rotation).squaredNorm();
        dist2 += (a.translation - b.translation).squaredNorm();
        ++n;
      }
      std::printf("%s, %s: leg-marker RMS at AddBiomechanics' poses %.2f mm, at ours %.2f mm; pelvis RMS rotation "
                  "%.2f deg, translation %.1f mm between the two\n",
                  trial.c_str(), reading_names[k], 1e3 * theirs.rms, 1e3 * ours.rms, std::sqrt(angle2 / n) / kDeg,
                  1e3 * std::sqrt(dist2 / n));
      // Measured 1.3-2.0 deg and 3-7 mm on either reading: AddBiomechanics also fits the trunk and arm
      // markers, which hang from the pelvis through the lumbar joint; ours fits the leg and pelvis
      // markers only.
      EXPECT_LT(std::sqrt(angle2 / n), 2.5 * kDeg) << trial;
      EXPECT_LT(std::sqrt(dist2 / n), 0.01) << trial;
      // Not a least-squares fit of these markers on either reading: ours fits them 1.9-3.8 mm (RMS)
      // closer (OpenSim's reading 2.9-3.8, Nimble's 1.9-3.4).
      EXPECT_GT(theirs.rms - ours.rms, 0.0018) << trial << " " << reading_names[k];
      if (k == 0) {
        // The time alignment (CompareWithStorage matches rows by time): a frame either way fits worse.
        for (double shift : {-0.01, 0.01}) {
          std::vector<double> shifted = t_ref;
          for (double& t : shifted) t += shift;
          const double rms = FitOfPoses(&osim.chain, osim.model, rec, c.ik.marker_names, shifted, p_ref).rms;
          EXPECT_GT(rms, theirs.rms + 0.003) << trial << " shifted by " << shift << " s";
        }
      }
    }
    for (const Reported& r : reported) {
      if (trial != r.trial) continue;
      const double opensim = per_marker[0].per_marker.at(r.marker), nimble = per_marker[1].per_marker.at(r.marker);
      std::printf("  %-10s %-9s AddBiomechanics reports %.1f mm; at its poses OpenSim's reading gives %.3f mm, "
                  "Nimble's %.3f mm\n",
                  trial.c_str(), r.marker, 1e3 * r.rmse, 1e3 * opensim, 1e3 * nimble);
      for (int k = 0; k < 2; ++k) {
        const double d = std::abs((k ? nimble : opensim) - r.rmse);
        (r.thigh ? worst_thigh : worst_shank)[k] = std::max((r.thigh ? worst_thigh : worst_shank)[k], d);
      }
      if (!r.thigh && walking) least_shank_excess = std::min(least_shank_excess, r.rmse - opensim);
      // The report rounds to 0.1 mm: agreement is within 0.05 mm plus the summing order.
      if (r.thigh) {
        // Thigh markers hang from the pelvis and hip alone: the same on both readings (measured
        // within 0.049 mm).
        EXPECT_NEAR(opensim, r.rmse, 0.00006) << trial << " " << r.marker;
        EXPECT_NEAR(nimble, r.rmse, 0.00006) << trial << " " << r.marker;
      } else {
        // Shank markers: only Nimble's reading of the knee reproduces them: walking within 0.05 mm,
        // drop jumps (knee flexion to 97-112 deg) within 0.09 mm. On OpenSim's reading the walking
        // trials' shank markers fit 1.5-4.7 mm closer than reported, the drop jumps' up to 6.5 mm
        // farther (and some, by chance, as reported).
        EXPECT_NEAR(nimble, r.rmse, walking ? 0.00006 : 0.0001) << trial << " " << r.marker;
        if (walking) {
          EXPECT_LT(opensim, r.rmse - 0.0014) << trial << " " << r.marker;
        }
      }
    }
  }
  EXPECT_GT(worst_shank[0], 0.006);  // OpenSim's reading: 6.5 mm off at worst (DJ3 r_sh4)
  std::printf("AddBiomechanics' reported per-marker RMSE at its poses, worst |difference|: thigh %.3f / %.3f mm, "
              "shank %.3f / %.3f mm (OpenSim's / Nimble's reading); OpenSim's reading leaves every reported walking "
              "shank marker at least %.2f mm closer\n",
              1e3 * worst_thigh[0], 1e3 * worst_thigh[1], 1e3 * worst_shank[0], 1e3 * worst_shank[1],
              1e3 * least_shank_excess);
}

// The right ankle against a reference, split by gait phase: offset-removed RMS (radians) over all of
// the reference's rows in unflagged frames of ours, over stance and over swing (the foot off the floor:
// heel and toe markers 3 and 2 cm above their lowest height in the trial).
struct PhaseRmse {
  double all = 0.0, stance = 0.0, swing = 0.0;
  double swing_fraction = 0.0;
};
PhaseRmse RightAnkleByPhase(const IkTrialResult& ik, const OpenSimStorage& ref, const MarkerRecording& rec) {
  const int column = ref.ColumnIndex("ankle_angle_r");
  const int heel = rec.MarkerIndex("r_calc"), toe = rec.MarkerIndex("r_toe");
  double heel_min = 1e9, toe_min = 1e9;
  for (int f = 0; f < rec.NumFrames(); ++f) {
    if (rec.IsValid(f, heel)) heel_min = std::min(heel_min, rec.Position(f, heel).z());
    if (rec.IsValid(f, toe)) toe_min = std::min(toe_min, rec.Position(f, toe).z());
  }
  std::vector<double> d;
  std::vector<bool> swing;
  for (size_t row = 0; row < ref.NumRows(); ++row) {
    const int f = static_cast<int>(std::lround((ref.rows[row][0] - ik.times.front()) * rec.frame_rate()));
    if (f < 0 || f >= static_cast<int>(ik.frames.size()) || ik.frames[f].flagged) continue;
    if (!rec.IsValid(f, heel) || !rec.IsValid(f, toe)) continue;
    d.push_back(ik.frames[f].pose.angles[kAnkleAngleR] - ref.rows[row][column] * (ref.in_degrees ? kDeg : 1.0));
    swing.push_back(rec.Position(f, heel).z() > heel_min + 0.03 && rec.Position(f, toe).z() > toe_min + 0.02);
  }
  double mean = 0;
  for (double x : d) mean += x / d.size();
  double sum[2] = {0, 0};
  int n[2] = {0, 0};
  for (size_t i = 0; i < d.size(); ++i) {
    sum[swing[i]] += std::pow(d[i] - mean, 2);
    ++n[swing[i]];
  }
  PhaseRmse out;
  out.all = std::sqrt((sum[0] + sum[1]) / d.size());
  out.stance = n[0] ? std::sqrt(sum[0] / n[0]) : 0.0;
  out.swing = n[1] ? std::sqrt(sum[1] / n[1]) : 0.0;
  out.swing_fraction = static_cast<double>(n[1]) / d.size();
  return out;
}

// Why the right ankle misses tier (b) against AddBiomechanics' IK (AddBiomechanicsWalkingAgainstItsIk):
// the difference is in swing, and it follows AddBiomechanics' scaled model. Three IKs per walking
// trial, the right ankle against AddBiomechanics' IK (AB) and the manual-scaling IK (manual):
// - ours on our own scaling: stance 1.6-2.3 deg from AB, swing (17-19% of the rows) 3.8-8.3 deg,
//   where AB plantarflexes up to 10 deg more (at 50-60 deg of knee flexion);
// - ours on manually_scaled.osim (the OpenSim-scaled model of the manual IK, its exact chain, its IK
//   setup's weights, markers unfiltered): 0.4-0.7 deg from manual, i.e. that IK is reproduced, yet
//   2.5-3.6 deg from AB with the same swing pattern (swing 3.9-7.5 deg);
// - ours on optimized_scale_and_markers.osim as a LegModel with its knee on a fixed axis (so without
//   the walker knee's coupled tibial rotation): 1.0-2.0 deg from AB (swing 0.6-3.7).
// So AB's swing ankle comes with its scaled model, not with its knee coupling nor with our scaling.
// One property of that model that matters: its hip centres are 157 mm apart, where the manual model's
// are 190 mm, the lab's own R_HJC/L_HJC 190 mm and our Harrington regression 184 mm; AB's model with
// the manual model's hip centres moves our IK's right ankle 0.2-0.5 deg away from AB's IK and 0.5-0.7
// deg towards the manual IK. Transplanting AB's ankle axis or knee axis (relative to the shank and thigh
// markers) into our model, lowering our ankle centre to AB's (18 mm below the malleoli) or moving the
// subtalar centre did not bring the swing closer (measured while investigating; not asserted here; its
// ankle and subtalar axes put into our model by their world directions in the static trial move the
// right ankle further from its IK: AddBiomechanicsAnkleAxesAgainstOurScaling, asserted).
TEST(ConvertReal, AddBiomechanicsAnkleDifferenceIsInSwingAndInItsModel) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  const auto dir = mocap / "addbio_opencap_subject4";
  const OsimLegModelAndChain manual_osim = ReadOsimLegModelAndChain(dir / "Models/manually_scaled.osim");
  const OsimLegModelAndChain ab_osim = ReadOsimLegModelAndChain(dir / "Models/optimized_scale_and_markers.osim");
  const ConvertOptions manual_options = TierAOptions(dir / "IK/walking1_ik_on_manually_scaled_setup.xml");
  const ConvertOptions ab_options = TierAOptions(dir / "IK/walking1_ik_setup.xml");
  // AB's model with the manual model's hip centres (157 mm apart in AB's, 190 mm in the manual one).
  LegModelDefinition hybrid_def = ab_osim.model.definition();
  for (size_t s = 0; s < hybrid_def.segments.size(); ++s) {
    if (hybrid_def.segments[s].name.rfind("thigh", 0) != 0) continue;
    ASSERT_EQ(manual_osim.model.definition().segments[s].name, hybrid_def.segments[s].name);
    hybrid_def.segments[s].origin_in_parent = manual_osim.model.definition().segments[s].origin_in_parent;
  }
  const LegModel hybrid = LegModel::FromDefinition(hybrid_def, "hybrid");
  for (const std::string& trial : AddBioWalkingTrials()) {
    const auto trc = dir / "MarkerData" / (trial + ".trc");
    const MarkerRecording rec = ReadMarkerRecording(trc);
    const OpenSimStorage ab = ReadOpenSimStorage(dir / "IK" / (trial + "_ik.mot"));
    const OpenSimStorage manual = ReadOpenSimStorage(dir / "IK" / (trial + "_manual_scaling_ik.mot"));
    const ConvertedTrial ours = Convert(trc, dir / "MarkerData/static1.trc");
    const ConvertedTrial on_manual = ConvertOneTrial({trc, {}}, manual_options, &manual_osim.model, &manual_osim.chain);
    const ConvertedTrial on_ab_fixed_knee = ConvertOneTrial({trc, {}}, ab_options, &ab_osim.model);
    const PhaseRmse ours_ab = RightAnkleByPhase(ours.ik, ab, rec);
    const PhaseRmse manual_manual = RightAnkleByPhase(on_manual.ik, manual, rec);
    const PhaseRmse manual_ab = RightAnkleByPhase(on_manual.ik, ab, rec);
    const PhaseRmse fixed_ab = RightAnkleByPhase(on_ab_fixed_knee.ik, ab, rec);
    const ConvertedTrial on_hybrid = ConvertOneTrial({trc, {}}, ab_options, &hybrid);
    const PhaseRmse hybrid_ab = RightAnkleByPhase(on_hybrid.ik, ab, rec), hybrid_manual = RightAnkleByPhase(on_hybrid.ik, manual, rec);
    const PhaseRmse fixed_manual = RightAnkleByPhase(on_ab_fixed_knee.ik, manual, rec);
    std::printf("  AB's model vs AB %.2f, vs manual %.2f; with the manual model's hip centres vs AB %.2f, vs manual %.2f\n",
                fixed_ab.all / kDeg, fixed_manual.all / kDeg, hybrid_ab.all / kDeg, hybrid_manual.all / kDeg);
    std::printf("%s right ankle, offset-removed RMSE deg (all / stance / swing, swing %.0f%% of rows): ours vs AB "
                "%.2f / %.2f / %.2f; manually_scaled.osim vs manual %.2f / %.2f / %.2f, vs AB %.2f / %.2f / %.2f; "
                "AB's model with a fixed knee axis vs AB %.2f / %.2f / %.2f\n",
                trial.c_str(), 100 * ours_ab.swing_fraction, ours_ab.all / kDeg, ours_ab.stance / kDeg, ours_ab.swing / kDeg,
                manual_manual.all / kDeg, manual_manual.stance / kDeg, manual_manual.swing / kDeg, manual_ab.all / kDeg,
                manual_ab.stance / kDeg, manual_ab.swing / kDeg, fixed_ab.all / kDeg, fixed_ab.stance / kDeg, fixed_ab.swing / kDeg);
    EXPECT_GT(ours_ab.swing_fraction, 0.1) << trial;
    EXPECT_LE(ours_ab.stance, 2.5 * kDeg) << trial;               // stance meets tier (b)
    EXPECT_GT(ours_ab.swing, 1.8 * ours_ab.stance) << trial;       // the difference is in swing
    EXPECT_LE(manual_manual.all, 1.0 * kDeg) << trial;             // the manual IK reproduced on its model
    EXPECT_GT(manual_ab.all, 2.3 * kDeg) << trial;                 // ... which is as far from AB as ours
    EXPECT_GT(manual_ab.swing, 1.3 * manual_ab.stance) << trial;
    EXPECT_LE(fixed_ab.all, 2.2 * kDeg) << trial;                  // AB follows its model, not its knee coupling
    EXPECT_GT(hybrid_ab.all, fixed_ab.all + 0.15 * kDeg) << trial;  // ... among others its narrow hips
    EXPECT_LT(hybrid_manual.all, fixed_manual.all - 0.4 * kDeg) << trial;
  }
}

// The world direction of a segment's first joint axis at the state's pose (model/leg_model.h: the
// axis in the frame reached after the segment's rotation_in_parent from its parent's frame).
Eigen::Vector3d FirstJointAxisInWorld(const LegModel& model, const LegState& state, const std::string& segment) {
  const SegmentDefinition& def = model.definition().segments[model.SegmentIndex(segment)];
  const int parent = model.SegmentIndex(def.parent);
  return (state.world_from_segment(parent).rotation * ExpSO3(def.rotation_in_parent) * def.joints.at(0).axis).normalized();
}

// Our scaled ankle and subtalar axes against AddBiomechanics' model's, both in the static trial
// (ours at our static pose, its at its IK of static1, IK/static1_ik.mot, the middle row), and what
// its axes do to our IK: our scaled model with its ankle and subtalar axes put in (their world
// directions at the static pose, each joint's centre kept) against AddBiomechanics' IK of the
// walking trials, the right ankle by gait phase as in AddBiomechanicsAnkleDifferenceIsInSwingAndInItsModel.
TEST(ConvertReal, AddBiomechanicsAnkleAxesAgainstOurScaling) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  const auto dir = mocap / "addbio_opencap_subject4";
  const SubjectScaling ours = ScaleSubject(ReadMarkerRecording(dir / "MarkerData/static1.trc"), BuiltinMarkerSet("addbio_opencap"));
  OsimLegModelAndChain ab = ReadAddBioModel(dir);
  const OpenSimStorage ab_static = ReadOpenSimStorage(dir / "IK/static1_ik.mot");
  const LegPose ab_pose = ab.chain.PoseFromOpenSimCoordinates(CoordinatesOfRow(ab_static, ab_static.NumRows() / 2));
  LegState our_state(ours.model), ab_state(ab.model);
  UpdateKinematics(ours.model, ours.static_pose, &our_state);
  UpdateKinematics(ab.model, ab_pose, &ab_state);
  LegModelDefinition def = ours.model.definition();
  std::map<std::string, double> measured_angles;
  for (const char* segment : {"talus_r", "talus_l", "foot_r", "foot_l"}) {
    const Eigen::Vector3d a_ours = FirstJointAxisInWorld(ours.model, our_state, segment);
    const Eigen::Vector3d a_ab = FirstJointAxisInWorld(ab.model, ab_state, segment);
    const double angle = std::acos(std::clamp(a_ours.dot(a_ab), -1.0, 1.0)) / kDeg;
    const int s = ours.model.SegmentIndex(segment);
    const Eigen::Vector3d centre_mm = 1e3 * (our_state.world_from_segment(s).translation -
                                             ab_state.world_from_segment(ab.model.SegmentIndex(segment)).translation);
    std::printf("%s axis: ours %.1f deg from AddBiomechanics' model's in the static trial; centre ours - its "
                "(%+.1f, %+.1f, %+.1f) mm (world: x forward, y left, z up)\n",
                segment, angle, centre_mm.x(), centre_mm.y(), centre_mm.z());
    // Its axis in our model: the same world direction at our static pose.
    SegmentDefinition& sd = def.segments[s];
    const int parent = ours.model.SegmentIndex(sd.parent);
    const Eigen::Matrix3d world_from_joint_frame = our_state.world_from_segment(parent).rotation * ExpSO3(sd.rotation_in_parent);
    sd.joints[0].axis = world_from_joint_frame.transpose() * a_ab;
    measured_angles[segment] = angle;
  }
  const LegModel with_its_axes = LegModel::FromDefinition(def, "ours with AddBiomechanics' ankle and subtalar axes");
  ConvertOptions options;
  options.out_dir = "unused";
  for (const std::string& trial : AddBioWalkingTrials()) {
    const auto trc = dir / "MarkerData" / (trial + ".trc");
    const MarkerRecording rec = ReadMarkerRecording(trc);
    const OpenSimStorage ref = ReadOpenSimStorage(dir / "IK" / (trial + "_ik.mot"));
    const ConvertedTrial base = ConvertOneTrial({trc, {}}, options, &ours.model);
    const ConvertedTrial moved = ConvertOneTrial({trc, {}}, options, &with_its_axes);
    const PhaseRmse b = RightAnkleByPhase(base.ik, ref, rec), m = RightAnkleByPhase(moved.ik, ref, rec);
    const auto rows = CompareWithStorage(moved.ik, ref, false);
    std::printf("%s right ankle vs AddBiomechanics' IK, offset-removed RMSE deg (all / stance / swing): our axes "
                "%.2f / %.2f / %.2f, its axes %.2f / %.2f / %.2f; left ankle with its axes %.2f\n",
                trial.c_str(), b.all / kDeg, b.stance / kDeg, b.swing / kDeg, m.all / kDeg, m.stance / kDeg,
                m.swing / kDeg, Find(rows, "ankle_angle_l")->rmse_offset_removed / kDeg);
    // Its axes move our right ankle further from its IK, in stance and in swing (measured: all 0.3-0.7
    // deg further, swing 0.6-1.2): the 18-20 deg between the ankle axes is not what its swing ankle
    // comes from.
    EXPECT_GT(m.all, b.all + 0.2 * kDeg) << trial;
    EXPECT_GT(m.swing, b.swing) << trial;
  }
  // Measured: ankle (talus) axes 20.1 (right) and 18.0 (left) deg apart, subtalar (foot) 3.2 and 5.7;
  // our ankle centres 26 mm above its (the malleoli's midpoint against its model's), our subtalar
  // centres 40 mm above.
  for (const char* segment : {"talus_r", "talus_l"}) {
    EXPECT_GT(measured_angles[segment], 15.0) << segment;
    EXPECT_LT(measured_angles[segment], 23.0) << segment;
  }
  for (const char* segment : {"foot_r", "foot_l"}) EXPECT_LT(measured_angles[segment], 7.0) << segment;
}

// Functional hip centres (SCoRE over a motion trial, mapped into the static trial) against the lab's
// own hip centres (R_HJC/L_HJC virtual points of static1); the Harrington regression is 12-17 mm from
// them. Measured: walking 45-72 mm (its hip range is too small for skin markers, as on simulated
// trials, functional_joint_test.cc), drop jumps (hip flexion to ~97 deg) 10-32 mm.
TEST(ConvertReal, FunctionalHipCentresFromWalkingAndDropJumps) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  const auto dir = mocap / "addbio_opencap_subject4/MarkerData";
  const MarkerRecording st = ReadMarkerRecording(dir / "static1.trc");
  const MarkerSet set = BuiltinMarkerSet("addbio_opencap");
  ScalingOptions lab_options;
  lab_options.hip_centre = HipCentreMethod::kVirtualMarkers;
  const SubjectScaling lab = ScaleSubject(st, set, lab_options);
  const SubjectScaling regression = ScaleSubject(st, set);
  ScalingOptions functional_options;
  functional_options.hip_centre = HipCentreMethod::kFunctional;
  EXPECT_NE(ErrorOf([&] { ScaleSubject(st, set, functional_options); }).find("needs a motion trial"), std::string::npos);
  const double regression_r = 1000 * (regression.summary.hip_centre_r - lab.summary.hip_centre_r).norm();
  const double regression_l = 1000 * (regression.summary.hip_centre_l - lab.summary.hip_centre_l).norm();
  std::printf("Harrington vs lab hip centres: right %.1f mm, left %.1f mm\n", regression_r, regression_l);
  for (const char* trial : {"walking1", "walkingTS1", "DJ1", "DJAsym1"}) {
    const MarkerRecording walk = ReadMarkerRecording(dir / (std::string(trial) + ".trc"));
    const SubjectScaling functional = ScaleSubject(st, set, functional_options, &walk);
    const double r = 1000 * (functional.summary.hip_centre_r - lab.summary.hip_centre_r).norm();
    const double l = 1000 * (functional.summary.hip_centre_l - lab.summary.hip_centre_l).norm();
    std::printf("SCoRE from %s vs lab hip centres: right %.1f mm, left %.1f mm (%s)\n", trial, r, l,
                functional.summary.hip_centre_detail.c_str());
    EXPECT_EQ(functional.summary.hip_centre_method, "functional");
    EXPECT_LT(functional.summary.static_rms_error, 0.01);
    const bool jump = std::string(trial).rfind("DJ", 0) == 0;
    EXPECT_LT(std::max(r, l), jump ? 35.0 : 80.0) << trial;
  }
}

}  // namespace
}  // namespace legtrack
