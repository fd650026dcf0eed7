// AddBiomechanics' IK in tier (a): the trunk and a free lumbar joint, the pelvis held, --addbio-ik, and
// why its poses differ from ours (anatomical markers, the shank's axial turn, joint fits over all trials).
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

using test::TempDir;
using test::NoiseFreeMotion;
using test::SimulateMarkers;
using test::kDeg;
using test::PrintComparison;
using test::Find;
using test::PrintMarkerFit;
using test::ReadAddBioModel;
using test::AddBioWalkingTrials;
using test::CoordinatesOfRow;
using test::ReferencePoses;
using test::TierAOptions;
using test::TierARanges;

// The trunk markers (C7, shoulders, sternum) in tier (a) IK through a LOCKED lumbar joint (torso
// welded to the pelvis at lumbar 0, OsimSegmentMapping::welded_bodies, no extra coordinates),
// Nimble's reading, walking: does the pelvis, and with it the hips, move toward
// AddBiomechanics' (which fits them through a free lumbar joint)? Measured: no, away from it. The
// pelvis then differs from AddBiomechanics' by 5.1-11.3 deg RMS (1.5-2.0 deg with the leg markers
// alone) and the hip angles by 2-9 deg more: AddBiomechanics' lumbar bends and turns by +-4-6 deg
// (SD) over a stride, which a rigid trunk hands to the pelvis. Following its pelvis through the trunk
// needs the lumbar joint's three degrees of freedom in the IK: TierAWithAFreeLumbar.
TEST(ConvertReal, TierATrunkMarkersThroughALockedLumbar) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  const auto dir = mocap / "addbio_opencap_subject4";
  const ConvertOptions options = TierAOptions(dir / "IK/walking1_ik_setup.xml");
  const OsimIkSetup setup = ReadOsimIkSetup(dir / "IK/walking1_ik_setup.xml");
  const char* trunk[] = {"C7", "R_Shoulder", "L_Shoulder", "R_Sternum", "L_Sternum"};
  OsimReadOptions o;
  o.function_reading = OsimFunctionReading::kNimble;
  OsimLegModelAndChain legs_only = ReadOsimLegModelAndChain(dir / "Models/optimized_scale_and_markers.osim", o);
  o.segments[0].welded_bodies.push_back("torso");
  OsimLegModelAndChain with_trunk = ReadOsimLegModelAndChain(dir / "Models/optimized_scale_and_markers.osim", o);
  MarkerSet set = BuiltinMarkerSet("addbio_opencap");
  for (const char* name : trunk) {
    ASSERT_GE(with_trunk.model.MarkerIndex(name), 0) << name;
    MarkerSetEntry e;
    e.name = name;
    e.segment = "pelvis";
    set.markers.push_back(e);
  }
  set = WithOsimIkWeights(set, setup);
  const MarkerSet legs_set = WithOsimIkWeights(BuiltinMarkerSet("addbio_opencap"), setup);
  for (const std::string& trial : AddBioWalkingTrials()) {
    const MarkerRecording rec = ReadMarkerRecording(dir / "MarkerData" / (trial + ".trc"));
    const OpenSimStorage ref = ReadOpenSimStorage(dir / "IK" / (trial + "_ik.mot"));
    const IkTrialResult a = SolveTrial(legs_only.model, legs_set, rec, options.ik, &legs_only.chain);
    const IkTrialResult b = SolveTrial(with_trunk.model, set, rec, options.ik, &with_trunk.chain);
    double pelvis[2] = {0, 0};
    int n = 0;
    for (size_t row = 0; row < ref.NumRows(); ++row) {
      const LegPose theirs = legs_only.chain.PoseFromOpenSimCoordinates(CoordinatesOfRow(ref, row));
      const int f = static_cast<int>(std::lround(ref.rows[row][0] * rec.frame_rate()));
      if (f < 0 || f >= static_cast<int>(a.frames.size()) || a.frames[f].flagged || b.frames[f].flagged) continue;
      pelvis[0] += LogSO3(theirs.world_from_pelvis.rotation.transpose() * a.frames[f].pose.world_from_pelvis.rotation).squaredNorm();
      pelvis[1] += LogSO3(theirs.world_from_pelvis.rotation.transpose() * b.frames[f].pose.world_from_pelvis.rotation).squaredNorm();
      ++n;
    }
    const auto rows_a = CompareWithStorage(a, ref, false), rows_b = CompareWithStorage(b, ref, false);
    std::printf("%s: pelvis vs AddBiomechanics' RMS %.2f deg legs only, %.2f deg with the trunk (lumbar locked);", trial.c_str(),
                std::sqrt(pelvis[0] / n) / kDeg, std::sqrt(pelvis[1] / n) / kDeg);
    for (const char* j : {"hip_flexion_r", "hip_adduction_r", "hip_rotation_r", "hip_flexion_l", "hip_adduction_l", "hip_rotation_l"}) {
      std::printf(" %s %.2f->%.2f", j, Find(rows_a, j)->rmse / kDeg, Find(rows_b, j)->rmse / kDeg);
    }
    std::printf("\n");
    EXPECT_GT(std::sqrt(pelvis[1] / n), std::sqrt(pelvis[0] / n) + 3.0 * kDeg) << trial;
    EXPECT_LT(std::sqrt(pelvis[0] / n), 2.5 * kDeg) << trial;
    for (const char* j : {"hip_flexion_r", "hip_flexion_l", "hip_adduction_r", "hip_adduction_l"}) {
      EXPECT_GT(Find(rows_b, j)->rmse, Find(rows_a, j)->rmse + 0.5 * kDeg) << trial << " " << j;
    }
  }
}

// How much of the leg angles' difference from AddBiomechanics' IK is its pelvis? The --addbio-ik fit
// (anatomical markers, functional hip centres and knee axes, Nimble's reading) with the pelvis held
// at AddBiomechanics' pose in every frame (InverseKinematicsOptions::lock_pelvis, each frame started
// from its pose), against the same fit with the pelvis free (started from its pose too, so only the
// held pelvis differs).
TEST(ConvertReal, TierAWithAddBiomechanicsPelvisHeld) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  const auto dir = mocap / "addbio_opencap_subject4";
  OsimReadSummary summary;
  OsimLegModelAndChain osim = ReadAddBioModel(dir, &summary);
  const OsimIkSetup setup = ReadOsimIkSetup(dir / "IK/walking1_ik_setup.xml");
  const MarkerSet set = WithOsimIkWeights(BuiltinMarkerSet("addbio_opencap"), setup);
  InverseKinematicsOptions options = TierAOptions(dir / "IK/walking1_ik_setup.xml").ik;
  options.excluded_markers = summary.markers_not_fixed;
  options.joint_targets.enabled = true;
  std::vector<std::string> trials = AddBioWalkingTrials();
  for (const char* dj : {"DJ1", "DJ2", "DJ3", "DJAsym1"}) trials.push_back(dj);
  TierARanges ranges;  // [pelvis free, held][walking, drop jumps][group]
  auto& hi = ranges.hi;
  // Measured with the default joint terms (AddBiomechanics' sphere / cylinder fits), RMSE (deg) over
  // the trials and sides, walking / drop jumps:
  //                   pelvis free            pelvis held at AddBiomechanics'
  //   hip flexion      0.6-2.1 / 1.5-1.8      0.0-0.1 / 0.0-0.2
  //   hip adduction    0.5-1.1 / 0.3-0.6      0.0-0.1 / 0.0-0.4
  //   hip rotation     0.4-2.6 / 0.5-1.0      0.2-0.8 / 0.2-1.8
  //   knee             0.3-0.8 / 1.2-1.8      0.1-0.2 / 0.0-0.3
  //   ankle            0.3-0.9 / 0.9-1.3      0.1-0.4 / 0.3-0.8
  //   subtalar         0.7-3.5 / 0.8-1.3      0.4-1.2 / 0.2-2.7
  // The pelvis is the lever for hip flexion and knee (within 0.2 deg with its pelvis) and the
  // walking adduction; with its pelvis every walking joint meets the 1 / 2 deg aim but subtalar
  // (1.2). Pelvis free, the worst walking hip rotation and subtalar are walkingTI1's left side (2.6,
  // 3.5; 0.8 and 1.2 from our own first pass, TierAWithAFreeLumbar): started from AddBiomechanics'
  // poses the first pass, and with it the sphere / cylinder fits, land elsewhere.
  // (With our SCoRE / hinge estimates, --joint-targets functional, held: hip rotation 0.5-3.4 and
  // subtalar 0.9-5.3.) Limits: the measured worst + 0.2 deg.
  const double limit[2][2][6] = {
      {{2.3, 1.3, 2.8, 1.0, 1.1, 3.7}, {2.0, 0.8, 1.2, 2.0, 1.5, 1.5}},
      {{0.3, 0.3, 1.0, 0.4, 0.6, 1.4}, {0.4, 0.6, 2.0, 0.5, 1.0, 2.9}},
  };
  for (const std::string& trial : trials) {
    const int dj = trial.rfind("DJ", 0) == 0;
    const MarkerRecording rec = ReadMarkerRecording(dir / "MarkerData" / (trial + ".trc"));
    const OpenSimStorage ref = ReadOpenSimStorage(dir / "IK" / (trial + "_ik.mot"));
    std::vector<double> t_ref;
    std::vector<LegPose> p_ref;
    ReferencePoses(osim.chain, ref, &t_ref, &p_ref);
    // Each frame's start: the reference row nearest in time.
    std::vector<LegPose> start(rec.NumFrames());
    for (int f = 0; f < rec.NumFrames(); ++f) {
      size_t best = 0;
      for (size_t p = 1; p < t_ref.size(); ++p) {
        if (std::abs(t_ref[p] - rec.times()[f]) < std::abs(t_ref[best] - rec.times()[f])) best = p;
      }
      start[f] = p_ref[best];
    }
    for (int k = 0; k < 2; ++k) {
      InverseKinematicsOptions o = options;
      o.lock_pelvis = k == 1;
      const IkTrialResult ik = SolveTrial(osim.model, set, rec, o, &osim.chain, &start);
      std::printf("ik: %s\n", ik.summary.BriefReport().c_str());
      const auto rows = CompareWithStorage(ik, ref, false);
      PrintComparison("tier (a) " + trial + (k ? " --addbio-ik, pelvis held at AddBiomechanics'" : " --addbio-ik, pelvis free") +
                          " vs AddBiomechanics IK, deg",
                      rows);
      ranges.Add(rows, k, dj, limit, trial);
    }
  }
  const char* configurations[2] = {"pelvis free", "pelvis held at AddBiomechanics'"};
  ranges.Print(configurations);
  // Its pelvis' gain on the worst trial: hip flexion and knee, walking and drop jumps.
  for (int dj = 0; dj < 2; ++dj) {
    for (int g : {0, 3}) EXPECT_LT(hi[1][dj][g], hi[0][dj][g] - 0.3) << TierARanges::kGroups[g] << " " << dj;
  }
}

// Whole-body IK of the trunk (legtrack-convert --addbio-ik --osim-reading nimble, its default): the
// --addbio-ik fit plus the torso's anatomical markers (C7, shoulders, sternum) through free lumbar
// coordinates (capture/osim_model.h WithFreeLumbar), as AddBiomechanics fits them, against its IK;
// and the same with the arms free too (WithFreeArms: the elbow and wrist markers fitted through the
// shoulder, elbow and forearm coordinates).
TEST(ConvertReal, TierAWithAFreeLumbar) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  const auto dir = mocap / "addbio_opencap_subject4";
  OsimReadSummary summaries[3];
  const OsimLegModelAndChain models[3] = {ReadAddBioModel(dir, &summaries[0]),
                                          ReadAddBioModel(dir, &summaries[1], WithFreeLumbar),
                                          ReadAddBioModel(dir, &summaries[2], WithFreeArms)};
  EXPECT_EQ(summaries[1].markers_on_extra_bodies,
            (std::vector<std::string>{"C7", "R_Shoulder", "L_Shoulder", "R_Sternum", "L_Sternum"}));
  ASSERT_EQ(models[1].chain.num_extra_coordinates(), 3);
  ASSERT_EQ(models[2].chain.num_extra_coordinates(), 13);
  EXPECT_EQ(summaries[2].markers_on_extra_bodies.size(), 13u);  // + elbows and wrists
  std::vector<std::string> trials = AddBioWalkingTrials();
  for (const char* dj : {"DJ1", "DJ2", "DJ3", "DJAsym1"}) trials.push_back(dj);
  TierARanges ranges, arm_ranges;  // [legs only, free lumbar][walking, drop jumps][group]; the arms' at [0]
  auto& hi = ranges.hi;
  // SHORTFALL: the issue asks 1 deg on every free joint (2 deg hip rotation). Reached with the
  // default joint terms (AddBiomechanics' sphere / cylinder fits), RMSE (deg) over the trials and
  // sides, walking / drop jumps (printed at the end):
  //                   --lock-lumbar         lumbar free (default)  lumbar and arms free
  //   hip flexion      0.6-2.1 / 1.7-2.6     0.3-0.9 / 0.8-1.3      0.2-0.6 / 0.6-1.6
  //   hip adduction    0.5-1.1 / 0.4-0.6     0.4-0.7 / 0.3-0.5      0.2-0.3 / 0.3-1.1
  //   hip rotation     0.4-1.0 / 0.6-1.6     0.4-0.9 / 0.3-0.9      0.3-1.3 / 0.3-1.5
  //   knee             0.3-0.7 / 1.3-1.8     0.2-0.5 / 0.4-0.6      0.2-0.4 / 0.2-2.7
  //   ankle            0.3-0.9 / 1.3-2.4     0.2-0.5 / 0.7-2.2      0.2-0.9 / 0.9-3.2
  //   subtalar         0.7-1.8 / 0.8-1.9     0.6-1.6 / 0.4-0.8      0.5-2.2 / 0.3-3.2
  // (With the cylinder fits started on the joints' rotation axes in the world, CylinderStartAxis::
  // kWorld, instead of AddBiomechanics' parent-body coordinates, the free lumbar's walking hip
  // rotation was 0.7-2.0 and subtalar 1.1-3.2, drop jumps 0.6-2.4 and 0.4-3.2.)
  // With the free lumbar, walking meets the aim on every joint but subtalar (walkingTS1 both sides
  // and walkingTI1 right, 1.5-1.6), the drop jumps on all but hip flexion (1.3) and ankle (2.2,
  // DJ1). The pelvis against AddBiomechanics' (RMS of the rotation between
  // them), walking / drop jumps: 1.0-2.4 / 2.4-2.7 deg with the legs only, 0.6-1.1 / 1.0-1.2 with the
  // lumbar free, 0.3-0.5 / 0.8-0.9 with the arms too (but DJAsym1: 3.8); the lumbar coordinates
  // within 0.3-1.7 / 0.7-2.3 deg of its own with the lumbar free, 0.1-0.5 / 0.6-1.0 with the arms
  // (DJAsym1: 7.6). The arms bring the trunk closer still, but our IK loses an arm in DJAsym1 (an
  // elbow marker 0.4 m off: a local minimum of the 5-DoF arm, which drags the trunk and legs), so
  // they stay an option of the reader, not of the command line. Limits: the measured worst + 0.2 deg.
  const double limit[2][2][6] = {
      {{2.3, 1.3, 1.2, 0.9, 1.1, 2.0}, {2.8, 0.8, 1.8, 2.0, 2.6, 2.1}},
      {{1.1, 0.9, 1.1, 0.7, 0.7, 1.8}, {1.5, 0.7, 1.1, 0.8, 2.4, 1.0}},
  };
  const double arm_limit[1][2][6] = {
      {{0.8, 0.5, 1.5, 0.6, 1.1, 2.4}, {1.8, 1.3, 1.7, 2.9, 3.4, 3.4}},
  };
  // Pelvis and lumbar RMS (rad) against AddBiomechanics', [configuration][walking, drop jumps]: worst
  // over the trials but DJAsym1 (the arms' failure above), and the best pelvis.
  double worst_pelvis[3][2] = {}, best_pelvis[3][2] = {{1e9, 1e9}, {1e9, 1e9}, {1e9, 1e9}}, worst_lumbar[3][2] = {};
  for (const std::string& trial : trials) {
    const int dj = trial.rfind("DJ", 0) == 0;
    const OpenSimStorage ref = ReadOpenSimStorage(dir / "IK" / (trial + "_ik.mot"));
    for (int k = 0; k < 3; ++k) {
      ConvertOptions options = TierAOptions(dir / "IK/walking1_ik_setup.xml");
      options.ik.excluded_markers = summaries[k].markers_not_fixed;
      options.ik.joint_targets.enabled = true;
      options.added_set_markers = summaries[k].markers_on_extra_bodies;
      const OsimLegModelAndChain& m = models[k];
      const ConvertedTrial c = ConvertOneTrial({dir / "MarkerData" / (trial + ".trc"), {}}, options, &m.model, &m.chain);
      PrintMarkerFit(c);
      // The pelvis and the lumbar coordinates against AddBiomechanics'.
      double pelvis = 0, lumbar[3] = {0, 0, 0};
      int n = 0;
      for (size_t row = 0; row < ref.NumRows(); ++row) {
        const auto coordinates = CoordinatesOfRow(ref, row);
        const LegPose theirs = m.chain.PoseFromOpenSimCoordinates(coordinates);
        const int f = static_cast<int>(std::lround(ref.rows[row][0] * 100.0));
        if (f < 0 || f >= static_cast<int>(c.ik.frames.size()) || c.ik.frames[f].flagged) continue;
        pelvis += LogSO3(theirs.world_from_pelvis.rotation.transpose() * c.ik.frames[f].pose.world_from_pelvis.rotation).squaredNorm();
        if (k > 0) {
          const std::vector<double> e = m.chain.ExtraFromOpenSimCoordinates(coordinates);
          for (int i = 0; i < 3; ++i) lumbar[i] += std::pow(c.ik.frames[f].extra_coordinates[i] - e[i], 2);
        }
        ++n;
      }
      ASSERT_GT(n, 100) << trial;
      for (double& v : lumbar) v = std::sqrt(v / n);
      const char* names[3] = {"legs only", "free lumbar", "free lumbar and arms"};
      std::printf("%s %s: pelvis vs AddBiomechanics' RMS %.2f deg; lumbar extension / bending / rotation RMSE %.2f %.2f %.2f deg\n",
                  trial.c_str(), names[k], std::sqrt(pelvis / n) / kDeg, lumbar[0] / kDeg, lumbar[1] / kDeg, lumbar[2] / kDeg);
      best_pelvis[k][dj] = std::min(best_pelvis[k][dj], std::sqrt(pelvis / n));
      if (trial != "DJAsym1") {
        worst_pelvis[k][dj] = std::max(worst_pelvis[k][dj], std::sqrt(pelvis / n));
        worst_lumbar[k][dj] = std::max({worst_lumbar[k][dj], lumbar[0], lumbar[1], lumbar[2]});
      }
      const auto rows = CompareWithStorage(c.ik, ref, false);
      PrintComparison("tier (a) " + trial + " --addbio-ik, " + names[k] + " vs AddBiomechanics IK, deg", rows);
      if (k < 2) {
        ranges.Add(rows, k, dj, limit, trial);
      } else {
        arm_ranges.Add(rows, 0, dj, arm_limit, trial);
      }
    }
  }
  const char* configurations[2] = {"--addbio-ik --lock-lumbar", "--addbio-ik (free lumbar)"};
  ranges.Print(configurations);
  const char* arm_configurations[1] = {"--addbio-ik, lumbar and arms free"};
  arm_ranges.Print(arm_configurations);
  // Drop jumps: every trial's pelvis with the lumbar free closer than the closest without (1.5 < 2.5 deg).
  EXPECT_LT(std::max(worst_pelvis[1][1], best_pelvis[1][1]), best_pelvis[0][1] - 0.8 * kDeg);
  EXPECT_LT(worst_pelvis[1][0], 1.3 * kDeg);  // walking, measured 0.56-1.13 deg
  EXPECT_LT(worst_lumbar[1][0], 1.8 * kDeg);  // measured up to 1.62 deg (walking), 2.35 (drop jumps)
  EXPECT_LT(worst_lumbar[1][1], 2.6 * kDeg);
  // The arms: the walking trunk closer still (lumbar up to 0.46 deg, pelvis up to 0.51).
  EXPECT_LT(worst_lumbar[2][0], worst_lumbar[1][0] - 0.5 * kDeg);
  EXPECT_LT(worst_pelvis[2][0], 0.7 * kDeg);  // measured 0.26-0.51 deg
  // The free lumbar's gain on the worst drop jump: hip flexion and knee.
  for (int g : {0, 3}) EXPECT_LT(hi[1][1][g], hi[0][1][g] - 0.5) << TierARanges::kGroups[g];
}

// The lumbar coordinates of a free-lumbar IK are written to the .mot after our angles (degrees), equal
// to the IK's; the training set is the 12 leg angles as ever.
TEST(ConvertReal, FreeLumbarCoordinatesAreWrittenToTheMot) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  const auto dir = mocap / "addbio_opencap_subject4";
  OsimReadSummary summary;
  const OsimLegModelAndChain osim = ReadAddBioModel(dir, &summary, WithFreeLumbar);
  const auto out = TempDir("convert_free_lumbar");
  ConvertOptions options = TierAOptions(dir / "IK/walking1_ik_setup.xml");
  options.out_dir = out / "out";
  options.added_set_markers = summary.markers_on_extra_bodies;
  const ConvertTrial trial{dir / "MarkerData/walking1.trc", {}};
  const ConvertSummary written = RunConvert({trial}, options, &osim.model, &osim.chain);
  ASSERT_EQ(written.trials.size(), 1u);
  const ConvertedTrial c = ConvertOneTrial(trial, options, &osim.model, &osim.chain);
  ASSERT_EQ(c.ik.extra_coordinate_names, (std::vector<std::string>{"lumbar_extension", "lumbar_bending", "lumbar_rotation"}));
  const OpenSimStorage mot = ReadOpenSimStorage(out / "out" / "walking1.mot");
  ASSERT_TRUE(mot.in_degrees);
  size_t row = 0;
  double largest = 0;
  for (size_t f = 0; f < c.ik.frames.size(); ++f) {
    if (c.ik.frames[f].flagged) continue;
    ASSERT_LT(row, mot.NumRows());
    for (int e = 0; e < 3; ++e) {
      const int column = mot.ColumnIndex(c.ik.extra_coordinate_names[e]);
      ASSERT_GE(column, 0);
      const double written_value = mot.rows[row][column];
      EXPECT_NEAR(written_value, c.ik.frames[f].extra_coordinates[e] / kDeg, 1e-6);
      largest = std::max(largest, std::abs(written_value));
    }
    ++row;
  }
  EXPECT_EQ(row, mot.NumRows());
  EXPECT_GT(largest, 1.0);  // the trunk does move (degrees)
  const std::string header = Join(ReadNumericCsv(out / "out" / "training.csv").header);
  EXPECT_NE(header.find("knee_angle_r"), std::string::npos) << header;
  EXPECT_EQ(header.find("lumbar"), std::string::npos) << header;
  // The run record says which coordinates were free and which markers were added to the set.
  const YAML::Node record = YAML::LoadFile((out / "out" / "convert.yaml").string())["options"];
  EXPECT_EQ(record["osim"]["extra_coordinates"].as<std::vector<std::string>>(), c.ik.extra_coordinate_names);
  EXPECT_EQ(record["added_set_markers"].as<std::vector<std::string>>(), summary.markers_on_extra_bodies);
}

// --addbio-ik frees the lumbar joint by default (AddBiomechanics fits the whole body) when the model
// has one and every trial records at least 2 of its torso markers; otherwise it stays locked, the
// reason naming what is missing.
TEST(ConvertReal, AddBioIkFreesTheLumbarWhenTheModelAndTheTrialsHaveATorso) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  const auto dir = mocap / "addbio_opencap_subject4";
  OsimReadSummary summary;
  ReadAddBioModel(dir, &summary);
  ASSERT_TRUE(HasFreeableLumbar(summary));
  const std::vector<std::string> torso = {"C7", "R_Shoulder", "L_Shoulder", "R_Sternum", "L_Sternum"};
  EXPECT_EQ(TorsoMarkers(summary), torso);
  std::vector<ConvertTrialInput> trials =
      ReadConvertTrials({{dir / "MarkerData/walking1.trc"}, {dir / "MarkerData/DJ2.trc"}});
  const LumbarChoice free = ChooseAddBioLumbar(summary, trials);
  EXPECT_TRUE(free.free) << free.reason;
  EXPECT_NE(free.BriefReport().find("lumbar joint free: --addbio-ik default"), std::string::npos) << free.BriefReport();
  EXPECT_NE(free.reason.find("C7, R_Shoulder, L_Shoulder, R_Sternum, L_Sternum"), std::string::npos) << free.reason;
  // A second trial with only C7 of the torso: locked, naming it. (The choice looks at the recordings
  // handed to it, as read for RunConvert, not at the files.)
  MarkerRecording& rec = trials[1].recording;
  for (const std::string& name : torso) {
    if (name == "C7") continue;
    for (int f = 0; f < rec.NumFrames(); ++f) rec.SetMissing(f, rec.RequireMarker(name));
  }
  trials[1].files.trial = "walking2_no_trunk.trc";
  const LumbarChoice locked = ChooseAddBioLumbar(summary, trials);
  EXPECT_FALSE(locked.free);
  EXPECT_NE(locked.BriefReport().find("lumbar joint locked: --addbio-ik default, but walking2_no_trunk.trc records C7 of"),
            std::string::npos)
      << locked.BriefReport();
  // A model without the lumbar coordinates: locked.
  OsimReadSummary no_lumbar = summary;
  no_lumbar.ignored_coordinates.erase(
      std::find(no_lumbar.ignored_coordinates.begin(), no_lumbar.ignored_coordinates.end(), "lumbar_bending"));
  EXPECT_FALSE(HasFreeableLumbar(no_lumbar));
  const LumbarChoice no_joint = ChooseAddBioLumbar(no_lumbar, {trials[0]});
  EXPECT_FALSE(no_joint.free);
  EXPECT_NE(no_joint.reason.find("has no lumbar joint to free"), std::string::npos) << no_joint.reason;
}

// The command line: `--addbio-ik` alone is the whole-body IK of `--addbio-ik --free-lumbar` (the
// lumbar coordinates free, the torso markers fitted, both in convert.yaml and the .mot) and says so;
// `--lock-lumbar` keeps the legs-only IK (here with the functional joint terms, the cheaper
// estimator); it needs --addbio-ik and excludes --free-lumbar.
TEST(ConvertReal, AddBioIkCommandLineFreesTheLumbarUnlessLocked) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  const auto dir = mocap / "addbio_opencap_subject4";
  OsimReadSummary free_summary;
  ReadAddBioModel(dir, &free_summary, WithFreeLumbar);
  const auto tmp = TempDir("convert_addbio_cli");
  const std::string common = "--no-prior --no-pictures --cutoff 0 --model " +
                             (dir / "Models/optimized_scale_and_markers.osim").string() +
                             " --osim-reading nimble --marker-set addbio_opencap --ik-setup " +
                             (dir / "IK/walking1_ik_setup.xml").string() + " " + (dir / "MarkerData/walking1.trc").string();
  const std::vector<std::string> lumbar(std::begin(kLumbarCoordinateNames), std::end(kLumbarCoordinateNames));
  for (const bool lock : {false, true}) {
    const auto out = tmp / (lock ? "locked" : "default");
    const int code = test::RunTool("legtrack-convert",
                                   "--out " + out.string() + " --addbio-ik" + (lock ? " --lock-lumbar --joint-targets functional " : " ") + common +
                                       " > " + (tmp / "stdout.txt").string(),
                                   tmp / "stderr.txt");
    if (code == -2) GTEST_SKIP() << "legtrack-convert not built";
    const std::string log = test::ReadBytes(tmp / "stderr.txt");
    ASSERT_EQ(code, 0) << log;
    EXPECT_NE(log.find(lock ? "lumbar joint locked: --lock-lumbar" : "lumbar joint free: --addbio-ik default"),
              std::string::npos)
        << log;
    const YAML::Node record = YAML::LoadFile((out / "convert.yaml").string())["options"];
    EXPECT_EQ(record["lumbar"]["free"].as<bool>(), !lock);
    EXPECT_NE(record["lumbar"]["reason"].as<std::string>().find(lock ? "--lock-lumbar" : "--addbio-ik default"),
              std::string::npos);
    EXPECT_EQ(record["osim"]["extra_coordinates"].as<std::vector<std::string>>(), lock ? std::vector<std::string>{} : lumbar);
    EXPECT_EQ(record["added_set_markers"].as<std::vector<std::string>>(),
              lock ? std::vector<std::string>{} : free_summary.markers_on_extra_bodies);
    EXPECT_EQ(record["ik"]["joint_targets"]["enabled"].as<bool>(), true);
    EXPECT_EQ(record["ik"]["joint_targets"]["estimator"].as<std::string>(), lock ? "functional" : "sphere_cylinder");
    EXPECT_EQ(ReadOpenSimStorage(out / "walking1.mot").ColumnIndex("lumbar_extension") >= 0, !lock);
  }
  // --lock-lumbar needs --addbio-ik and excludes --free-lumbar; nothing is written.
  for (const char* flags : {"--lock-lumbar", "--addbio-ik --lock-lumbar --free-lumbar"}) {
    const auto out = tmp / "refused";
    EXPECT_EQ(test::RunTool("legtrack-convert", "--out " + out.string() + " " + flags + " " + common, tmp / "stderr.txt"),
              kExitInputError)
        << flags;
    const std::string log = test::ReadBytes(tmp / "stderr.txt");
    if (std::string(flags) == "--lock-lumbar") {
      EXPECT_NE(log.find("--lock-lumbar requires --addbio-ik"), std::string::npos) << log;
    } else {
      EXPECT_TRUE(log.find("--lock-lumbar excludes --free-lumbar") != std::string::npos ||
                  log.find("--free-lumbar excludes --lock-lumbar") != std::string::npos)
          << log;
    }
    EXPECT_FALSE(std::filesystem::exists(out));
  }
}

// Several trials with one IK setup (on the reference's own .osim, Nimble's reading): the setup is read
// once and its tasks on markers off the legs are logged once per marker set, not once per trial.
// --addbio-ik without --model: AddBiomechanics' IK on our own scaling, the marker set's tracking
// markers left out of the fit (ConvertOptions::exclude_tracking_markers) and the joint terms on; a
// set that marks no tracking marker is refused with its name, nothing written.
TEST(ConvertReal, AddBioIkWithoutAModelLeavesTheTrackingMarkersOut) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  const auto dir = mocap / "addbio_opencap_subject4";
  const auto tmp = TempDir("convert_addbio_own_scaling");
  const auto out = tmp / "out";
  const int code = test::RunTool("legtrack-convert",
                                 "--out " + out.string() + " --addbio-ik --functional-knee-axis --no-prior --no-pictures --static " +
                                     (dir / "MarkerData/static1.trc").string() + " --reference " +
                                     (dir / "IK/walking4_ik.mot").string() + " " + (dir / "MarkerData/walking4.trc").string() +
                                     " > " + (tmp / "stdout.txt").string(),
                                 tmp / "stderr.txt");
  if (code == -2) GTEST_SKIP() << "legtrack-convert not built";
  ASSERT_EQ(code, 0) << test::ReadBytes(tmp / "stderr.txt");
  const YAML::Node record = YAML::LoadFile((out / "convert.yaml").string())["options"];
  EXPECT_TRUE(record["exclude_tracking_markers"].as<bool>());
  EXPECT_TRUE(record["ik"]["joint_targets"]["enabled"].as<bool>());
  EXPECT_EQ(record["ik"]["joint_targets"]["estimator"].as<std::string>(), "sphere_cylinder");
  EXPECT_TRUE(record["scaling"]["knee_axis_from_motion"].as<bool>());
  const std::string csv = test::ReadBytes(out / "walking4_markers.csv");
  const std::string header = csv.substr(0, csv.find('\n'));
  EXPECT_NE(header.find("r_thigh1_excluded_error"), std::string::npos) << header;
  EXPECT_NE(header.find("L_shank_antsup_excluded_error"), std::string::npos) << header;
  EXPECT_NE(header.find("r_knee_error"), std::string::npos) << header;  // anatomical: fitted
  // The comparison the library test measures (AddBiomechanicsWalkingAgainstItsIk): walking4's right
  // ankle 3.05 deg offset-removed, the one joint of that configuration above tier (b)'s 3 deg.
  const std::string vs = test::ReadBytes(out / "walking4_vs_reference.csv");
  const size_t row = vs.find("\nankle_angle_r,");
  ASSERT_NE(row, std::string::npos) << vs;
  const std::vector<std::string> fields = SplitTrimmed(vs.substr(row + 1, vs.find('\n', row + 1) - row - 1), ',');
  ASSERT_GE(fields.size(), 4u);
  const double ankle_r = std::stod(fields[3]);  // joint, num_rows, rmse, rmse_offset_removed (radians)
  EXPECT_GT(ankle_r, 2.8 * kDeg);
  EXPECT_LT(ankle_r, 3.25 * kDeg);  // SHORTFALL: 3 deg asked; measured 3.05

  // A set without tracking markers (Plug-in Gait on a simulated walk): refused, nothing written.
  const LegModel model = GenerateLegModel({});
  WriteTrc(tmp / "walk.trc", SimulateMarkers(model, NoiseFreeMotion(MotionKind::kWalking, model)));
  const auto refused = tmp / "refused";
  EXPECT_EQ(test::RunTool("legtrack-convert", "--out " + refused.string() + " --addbio-ik --marker-set plug_in_gait " +
                                                  (tmp / "walk.trc").string(),
                          tmp / "stderr.txt"),
            kExitInputError);
  const std::string log = test::ReadBytes(tmp / "stderr.txt");
  EXPECT_NE(log.find("marker set 'plug_in_gait'"), std::string::npos) << log;
  EXPECT_NE(log.find("marks no tracking marker"), std::string::npos) << log;
  EXPECT_FALSE(std::filesystem::exists(refused));
}

TEST(ConvertReal, IkSetupIsReadOnceForAllTrials) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  const auto dir = mocap / "addbio_opencap_subject4";
  const OsimLegModelAndChain osim = ReadAddBioModel(dir);
  const auto out = TempDir("convert_ik_setup");
  ConvertOptions options = TierAOptions(dir / "IK/walking1_ik_setup.xml");
  options.out_dir = out / "out";
  options.write_prior = false;
  testing::internal::CaptureStderr();
  const ConvertSummary summary = RunConvert(
      {{dir / "MarkerData/walking1.trc", {}}, {dir / "MarkerData/walking2.trc", {}}, {dir / "MarkerData/DJ2.trc", {}}},
      options, &osim.model, &osim.chain);
  const std::string log = testing::internal::GetCapturedStderr();
  size_t count = 0;
  for (size_t at = log.find("(not fitted)"); at != std::string::npos; at = log.find("(not fitted)", at + 1)) ++count;
  EXPECT_EQ(count, 1u) << log;
  ASSERT_EQ(summary.trials.size(), 3u);
  for (const char* f : {"walking1.mot", "walking2.mot", "DJ2.mot", "convert.yaml"}) {
    EXPECT_TRUE(std::filesystem::exists(out / "out" / f)) << f;
  }
  std::ifstream yaml(out / "out" / "convert.yaml");
  const std::string text((std::istreambuf_iterator<char>(yaml)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("Nimble's function reading"), std::string::npos);  // the kinematics, as described
  const YAML::Node osim_record = YAML::Load(text)["options"]["osim"];  // and the .osim read, by field
  ASSERT_TRUE(osim_record) << text;
  EXPECT_EQ(osim_record["function_reading"].as<std::string>(), "nimble");
  EXPECT_EQ(osim_record["sha256"].as<std::string>(), Sha256OfFile(osim_record["file"].as<std::string>()));
  // The setup's hash is of the bytes read.
  EXPECT_EQ(YAML::Load(text)["options"]["ik_setup_sha256"].as<std::string>(),
            Sha256OfFile(dir / "IK/walking1_ik_setup.xml"));
}

// From AddBiomechanics' own poses (Nimble's reading), Gauss-Newton on `joints` only, everything else
// held, over the markers of `segments` (unit weights, as its IK setup), leaving out `left_out`
// markers: the RMS shift of each joint over the frames (radians).
std::vector<double> ConditionalShift(OsimLegModelAndChain& osim, const MarkerRecording& rec, const std::vector<double>& t_ref,
                                     const std::vector<LegPose>& p_ref, const std::vector<std::string>& joint_names,
                                     const std::vector<std::string>& segments, const std::vector<std::string>& left_out) {
  std::vector<int> joints;
  for (const std::string& j : joint_names) joints.push_back(JointIndexFromName(j));
  std::vector<int> ids, columns;
  for (int m = 0; m < osim.model.num_markers(); ++m) {
    const std::string& name = osim.model.marker(m).name;
    if (std::find(segments.begin(), segments.end(), osim.model.segment_name(osim.model.marker_segment(m))) == segments.end()) continue;
    if (std::find(left_out.begin(), left_out.end(), name) != left_out.end() || rec.MarkerIndex(name) < 0) continue;
    ids.push_back(m);
    columns.push_back(rec.MarkerIndex(name));
  }
  const int nj = static_cast<int>(joints.size());
  std::vector<double> sum_sq(nj, 0.0);
  std::vector<Eigen::Vector3d> points(ids.size());
  std::vector<PointPoseJacobian> J(ids.size());
  int n = 0;
  for (size_t p = 0; p < p_ref.size(); ++p) {
    const int f = static_cast<int>(std::lround(t_ref[p] * rec.frame_rate()));
    if (f < 0 || f >= rec.NumFrames()) continue;
    LegPose pose = p_ref[p];
    for (int it = 0; it < 15; ++it) {
      osim.chain.LinearizeMarkers(pose.ToParameters(), ids, points, J);
      Eigen::MatrixXd A = Eigen::MatrixXd::Zero(nj, nj);
      Eigen::VectorXd b = Eigen::VectorXd::Zero(nj);
      for (size_t i = 0; i < ids.size(); ++i) {
        if (!rec.IsValid(f, columns[i])) continue;
        Eigen::MatrixXd Jj(3, nj);
        for (int k = 0; k < nj; ++k) Jj.col(k) = J[i].col(kNumRootParameters + joints[k]);
        A += Jj.transpose() * Jj;
        b += Jj.transpose() * (points[i] - rec.Position(f, columns[i]));
      }
      const Eigen::VectorXd dx = -A.ldlt().solve(b);
      for (int k = 0; k < nj; ++k) pose.angles[joints[k]] += dx[k];
    }
    for (int k = 0; k < nj; ++k) sum_sq[k] += std::pow(pose.angles[joints[k]] - p_ref[p].angles[joints[k]], 2);
    ++n;
  }
  for (double& v : sum_sq) v = std::sqrt(v / n);
  return sum_sq;
}

// AddBiomechanics' walking poses are least-squares fits of the markers its model calls anatomical
// (<fixed>true</fixed>), not of all markers: re-fitting the knee, ankle and subtalar joints alone
// from its poses on the shank and foot markers leaves them where they are with the anatomical ones
// (r_ankle and the three foot markers), and moves them with the tracking clusters added. At the hip
// the anatomical markers alone (one on the femur) do not hold them: its joint-centre terms do
// (FunctionalJointTargetOptions, TierAWithAddBiomechanicsJointTerms).
TEST(ConvertReal, AddBiomechanicsPosesFitTheirAnatomicalMarkers) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  const auto dir = mocap / "addbio_opencap_subject4";
  OsimReadSummary summary;
  OsimLegModelAndChain osim = ReadAddBioModel(dir, &summary);
  double worst_anatomical = 0, least_all = 1e9, worst_hip_anatomical = 0;
  for (const std::string& trial : AddBioWalkingTrials()) {
    const MarkerRecording rec = ReadMarkerRecording(dir / "MarkerData" / (trial + ".trc"));
    std::vector<double> t_ref;
    std::vector<LegPose> p_ref;
    ReferencePoses(osim.chain, ReadOpenSimStorage(dir / "IK" / (trial + "_ik.mot")), &t_ref, &p_ref);
    for (const std::string side : {"_r", "_l"}) {
      const std::vector<std::string> distal = {"knee_angle" + side, "ankle_angle" + side, "subtalar_angle" + side};
      const std::vector<std::string> segs = {"shank" + side, "foot" + side};
      const std::vector<double> anatomical = ConditionalShift(osim, rec, t_ref, p_ref, distal, segs, summary.markers_not_fixed);
      const std::vector<double> all = ConditionalShift(osim, rec, t_ref, p_ref, distal, segs, {});
      const std::vector<std::string> leg = {"hip_flexion" + side, "hip_adduction" + side, "hip_rotation" + side,
                                            distal[0], distal[1], distal[2]};
      const std::vector<double> hip =
          ConditionalShift(osim, rec, t_ref, p_ref, leg, {"thigh" + side, "shank" + side, "foot" + side}, summary.markers_not_fixed);
      std::printf("%s%s re-fit shift RMS (deg), knee/ankle/subtalar: anatomical markers %.2f %.2f %.2f, all %.2f %.2f %.2f; "
                  "hip to subtalar on anatomical markers: hip rotation %.2f, subtalar %.2f\n",
                  trial.c_str(), side.c_str(), anatomical[0] / kDeg, anatomical[1] / kDeg, anatomical[2] / kDeg, all[0] / kDeg,
                  all[1] / kDeg, all[2] / kDeg, hip[2] / kDeg, hip[5] / kDeg);
      for (double v : anatomical) worst_anatomical = std::max(worst_anatomical, v);
      least_all = std::min(least_all, std::max(all[0], all[1]));
      worst_hip_anatomical = std::max(worst_hip_anatomical, hip[2]);
    }
  }
  std::printf("worst shift on anatomical markers %.2f deg; least knee/ankle shift with all markers %.2f deg; worst hip "
              "rotation shift on anatomical markers %.2f deg\n",
              worst_anatomical / kDeg, least_all / kDeg, worst_hip_anatomical / kDeg);
  EXPECT_LT(worst_anatomical, 0.2 * kDeg);      // measured 0.01-0.08 deg, 0.13 once (walkingTS1 left knee)
  EXPECT_GT(least_all, 0.3 * kDeg);             // measured 0.49-0.97 deg (knee or ankle)
  EXPECT_GT(worst_hip_anatomical, 0.5 * kDeg);  // measured 0.6-4.8 deg: the hip needs more than its markers
}

// A series of per-frame values: mean, SD, RMS, and the correlation of two series of the same frames.
struct Series {
  std::vector<double> x;
  void Add(double v) { x.push_back(v); }
  double Mean() const {
    double m = 0;
    for (double v : x) m += v;
    return x.empty() ? 0.0 : m / x.size();
  }
  double Rms() const {
    double s = 0;
    for (double v : x) s += v * v;
    return x.empty() ? 0.0 : std::sqrt(s / x.size());
  }
};
double Correlation(const Series& a, const Series& b) {
  const double ma = a.Mean(), mb = b.Mean();
  double ab = 0, aa = 0, bb = 0;
  for (size_t i = 0; i < a.x.size(); ++i) {
    ab += (a.x[i] - ma) * (b.x[i] - mb);
    aa += (a.x[i] - ma) * (a.x[i] - ma);
    bb += (b.x[i] - mb) * (b.x[i] - mb);
  }
  return aa > 0 && bb > 0 ? ab / std::sqrt(aa * bb) : 0.0;
}

// From `pose`, Gauss-Newton on `joints` only (everything else held) over the valid markers `names`
// of frame f (unit weights, 20 steps); the marker RMS before (m) into *rms_before.
LegPose RefitJoints(OsimChainKinematics& chain, const LegModel& model, const MarkerRecording& rec, int f, LegPose pose,
                    const std::vector<int>& joints, const std::vector<std::string>& names, double* rms_before) {
  std::vector<int> ids, columns;
  for (const std::string& n : names) {
    const int r = rec.MarkerIndex(n);
    if (model.MarkerIndex(n) < 0 || r < 0 || !rec.IsValid(f, r)) continue;
    ids.push_back(model.MarkerIndex(n));
    columns.push_back(r);
  }
  const int nj = static_cast<int>(joints.size());
  std::vector<Eigen::Vector3d> points(ids.size());
  std::vector<PointPoseJacobian> J(ids.size());
  for (int it = 0; it < 20; ++it) {
    chain.LinearizeMarkers(pose.ToParameters(), ids, points, J);
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(nj, nj);
    Eigen::VectorXd b = Eigen::VectorXd::Zero(nj);
    double cost = 0;
    for (size_t i = 0; i < ids.size(); ++i) {
      Eigen::MatrixXd Jj(3, nj);
      for (int k = 0; k < nj; ++k) Jj.col(k) = J[i].col(kNumRootParameters + joints[k]);
      const Eigen::Vector3d e = points[i] - rec.Position(f, columns[i]);
      A += Jj.transpose() * Jj;
      b += Jj.transpose() * e;
      cost += e.squaredNorm();
    }
    if (it == 0) *rms_before = ids.empty() ? 0.0 : std::sqrt(cost / ids.size());
    const Eigen::VectorXd dx = -A.ldlt().solve(b);
    for (int k = 0; k < nj; ++k) pose.angles[joints[k]] += dx[k];
  }
  return pose;
}

// The free-lumbar --addbio-ik fit of TierAWithAFreeLumbar (its model `m`, read WithFreeLumbar) as
// SolveTrial arguments: the marker set with the torso markers and the IK setup's weights, the options.
MarkerSet FreeLumbarAddBioSet(const OsimLegModelAndChain& m, const OsimReadSummary& summary, const OsimIkSetup& setup) {
  MarkerSet set = BuiltinMarkerSet("addbio_opencap");
  for (const std::string& name : summary.markers_on_extra_bodies) {
    MarkerSetEntry e;
    e.name = name;
    e.segment = m.model.segment_name(m.model.marker_segment(m.model.MarkerIndex(name)));
    e.optional = true;
    set.markers.push_back(e);
  }
  return WithOsimIkWeights(set, setup);
}

// The whole free-lumbar --addbio-ik configuration of TierAWithAFreeLumbar on the AddBiomechanics
// subject: its model read WithFreeLumbar, the marker set above, the anatomical markers only and the
// sphere / cylinder joint terms.
struct FreeLumbarAddBioFit {
  explicit FreeLumbarAddBioFit(const std::filesystem::path& dir)
      : m(ReadAddBioModel(dir, &summary, WithFreeLumbar)),
        set(FreeLumbarAddBioSet(m, summary, ReadOsimIkSetup(dir / "IK/walking1_ik_setup.xml"))),
        options(TierAOptions(dir / "IK/walking1_ik_setup.xml").ik) {
    options.excluded_markers = summary.markers_not_fixed;
    options.joint_targets.enabled = true;
  }
  OsimReadSummary summary;  // first: filled while `m` is read
  OsimLegModelAndChain m;
  MarkerSet set;
  InverseKinematicsOptions options;
};

// Where the walking subtalar shortfall of TierAWithAFreeLumbar comes from (the trial sides over 1
// deg: walkingTS1 both sides, walkingTI1 right). Per frame, ours minus AddBiomechanics':
// - it is dynamic and in stance: RMS 1.7-1.8 deg with the foot down, 0.2-0.4 in swing (feet off the
//   floor as in RightAnkleByPhase); mean 0.6 / -0.3 / 1.2 deg;
// - it is the shank's turn about its long axis: the subtalar difference follows the difference of
//   the tibia's rotation about its own y axis (ours against AddBiomechanics', in its tibia frame)
//   with |correlation| 1.00, and the hip rotation difference with -0.94 to -0.98; the tibia's other
//   axes differ by under 0.2 deg;
// - both feet are least-squares fits of the three anatomical foot markers (calc, toe, 5meta) given
//   their shank: re-fitting ankle and subtalar alone on them moves ours by 0.00-0.01 deg and
//   AddBiomechanics' by 0.03-0.41 deg, and the foot markers fit ours no worse (RMS 7.5 / 7.3 / 8.2 mm
//   ours, 7.6 / 7.5 / 8.1 theirs), nor the ankle marker (7.9 / 7.0 / 11.0 against 8.1 / 7.2 / 10.6);
// - it is neither a lag nor a smoothing of ours: shifting our subtalar by 1 frame either way or
//   averaging it over 3 or 5 frames brings it no closer (by at most 0.06 deg).
// So the subtalar shortfall is the shank's axial rotation, a direction the anatomical markers hardly
// see (the one shank marker, the lateral malleolus, moves 0.6 mm per degree about the tibia's axis):
// it is set by the hip-centre and knee-axis terms (TierAWithAddBiomechanicsJointTerms) and the knee
// marker, i.e. by where the sphere / cylinder fits land, not by the foot. All three sides' knees take
// the axis term (weight 0.5, the cap; walkingTI1's left knee, at 1.2 deg, the centre); given the
// centre term instead they reach 5.3-7.7 deg. Measured while investigating (not asserted): the caps
// of the weights, AddBiomechanics' 0.5 (axis) and 1 (centre), are no worse than others for these
// three sides together (RMS walkingTS1 right / left / walkingTI1 right, deg: axis cap 0.25: 2.4 /
// 1.4 / 1.6, 0.35: 2.0 / 1.3 / 1.3, 0.5: 1.6 / 1.5 / 1.5, 0.7: 1.9 / 2.1 / 2.2, 1: 2.7 / 3.1 / 2.9;
// centre cap 0.5: 1.8 / 1.6 / 1.9, 2: 1.4 / 1.8 / 1.1).
TEST(ConvertReal, TierASubtalarDifferenceIsTheShanksAxialTurn) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  const auto dir = mocap / "addbio_opencap_subject4";
  FreeLumbarAddBioFit fit(dir);
  auto& [summary, m, set, options] = fit;
  const std::pair<const char*, bool> sides[] = {{"walkingTS1", true}, {"walkingTS1", false}, {"walkingTI1", true}};
  std::string solved;
  IkTrialResult ik;
  for (const auto& [trial_name, right] : sides) {
    const std::string trial = trial_name;
    const MarkerRecording rec = ReadMarkerRecording(dir / "MarkerData" / (trial + ".trc"));
    const OpenSimStorage ref = ReadOpenSimStorage(dir / "IK" / (trial + "_ik.mot"));
    if (trial != solved) ik = SolveTrial(m.model, set, rec, options, &m.chain), solved = trial;
    const int hr = right ? kHipRotationR : kHipRotationL, an = right ? kAnkleAngleR : kAnkleAngleL;
    const int st = right ? kSubtalarAngleR : kSubtalarAngleL;
    const int shank = m.model.SegmentIndex(right ? "shank_r" : "shank_l");
    const std::string p = right ? "r_" : "L_";
    const std::vector<std::string> foot = {p + "toe", p + "5meta", p + "calc"}, ankle = {p + "ankle"};
    const int heel = rec.MarkerIndex(p + "calc"), toe = rec.MarkerIndex(p + "toe");
    double heel_min = 1e9, toe_min = 1e9;
    for (int f = 0; f < rec.NumFrames(); ++f) {
      if (rec.IsValid(f, heel)) heel_min = std::min(heel_min, rec.Position(f, heel).z());
      if (rec.IsValid(f, toe)) toe_min = std::min(toe_min, rec.Position(f, toe).z());
    }
    Series d_subtalar, d_hip_rotation, d_tibia[3], stance, swing, refit_ours, refit_theirs, foot_ours, foot_theirs,
        ankle_ours, ankle_theirs;
    std::vector<double> ours_st(ik.frames.size()), theirs_st(ik.frames.size(), NAN);
    for (size_t f = 0; f < ik.frames.size(); ++f) ours_st[f] = ik.frames[f].pose.angles[st];
    for (size_t row = 0; row < ref.NumRows(); ++row) {
      const LegPose theirs = m.chain.PoseFromOpenSimCoordinates(CoordinatesOfRow(ref, row));
      const int f = static_cast<int>(std::lround(ref.rows[row][0] * rec.frame_rate()));
      if (f < 0 || f >= static_cast<int>(ik.frames.size()) || ik.frames[f].flagged) continue;
      const LegPose& ours = ik.frames[f].pose;
      theirs_st[f] = theirs.angles[st];
      const double d = (ours.angles[st] - theirs.angles[st]) / kDeg;
      d_subtalar.Add(d);
      d_hip_rotation.Add((ours.angles[hr] - theirs.angles[hr]) / kDeg);
      const Eigen::Matrix3d tibia_ours = m.chain.WorldFromBody(ours.ToParameters(), shank).rotation;
      const Eigen::Matrix3d tibia_theirs = m.chain.WorldFromBody(theirs.ToParameters(), shank).rotation;
      const Eigen::Vector3d turn = LogSO3(tibia_theirs.transpose() * tibia_ours) / kDeg;  // in their tibia frame
      for (int i = 0; i < 3; ++i) d_tibia[i].Add(turn[i]);
      const bool in_swing = rec.IsValid(f, heel) && rec.IsValid(f, toe) && rec.Position(f, heel).z() > heel_min + 0.03 &&
                            rec.Position(f, toe).z() > toe_min + 0.02;
      (in_swing ? swing : stance).Add(d);
      double rms = 0;
      refit_ours.Add((RefitJoints(m.chain, m.model, rec, f, ours, {an, st}, foot, &rms).angles[st] - ours.angles[st]) / kDeg);
      foot_ours.Add(rms * 1000);
      refit_theirs.Add((RefitJoints(m.chain, m.model, rec, f, theirs, {an, st}, foot, &rms).angles[st] - theirs.angles[st]) / kDeg);
      foot_theirs.Add(rms * 1000);
      RefitJoints(m.chain, m.model, rec, f, ours, {}, ankle, &rms);
      ankle_ours.Add(rms * 1000);
      RefitJoints(m.chain, m.model, rec, f, theirs, {}, ankle, &rms);
      ankle_theirs.Add(rms * 1000);
    }
    // Ours shifted by `lag` frames, or averaged over `window` frames, against theirs: RMS (deg).
    auto shifted = [&](int lag, int window) {
      double sum = 0;
      int n = 0;
      for (int f = 8; f + 8 < static_cast<int>(ours_st.size()); ++f) {
        if (std::isnan(theirs_st[f])) continue;
        double a = 0;
        for (int k = -window / 2; k <= window / 2; ++k) a += ours_st[f - lag + k] / window;
        sum += std::pow(a - theirs_st[f], 2);
        ++n;
      }
      return std::sqrt(sum / n) / kDeg;
    };
    const double base = shifted(0, 1);
    const double best_other = std::min({shifted(-1, 1), shifted(1, 1), shifted(0, 3), shifted(0, 5)});
    const std::string what = trial + (right ? " right" : " left");
    std::printf("%s subtalar ours - AddBiomechanics': RMS %.2f deg (mean %.2f), stance %.2f, swing %.2f; correlation with "
                "the tibia's turn about x / y / z %.2f / %.2f / %.2f (RMS %.2f / %.2f / %.2f deg), with hip rotation's "
                "difference %.2f; foot-only re-fit moves ours %.2f, theirs %.2f deg; foot markers RMS %.2f / %.2f mm, "
                "ankle marker %.2f / %.2f mm (ours / theirs); shifted or averaged, best %.2f against %.2f\n",
                what.c_str(), d_subtalar.Rms(), d_subtalar.Mean(), stance.Rms(), swing.Rms(), Correlation(d_subtalar, d_tibia[0]),
                Correlation(d_subtalar, d_tibia[1]), Correlation(d_subtalar, d_tibia[2]), d_tibia[0].Rms(), d_tibia[1].Rms(),
                d_tibia[2].Rms(), Correlation(d_subtalar, d_hip_rotation), refit_ours.Rms(), refit_theirs.Rms(),
                foot_ours.Mean(), foot_theirs.Mean(), ankle_ours.Mean(), ankle_theirs.Mean(), best_other, base);
    EXPECT_GT(d_subtalar.Rms(), 1.2) << what;  // the shortfall this test explains (measured 1.5-1.6)
    EXPECT_GT(stance.Rms(), 3.0 * swing.Rms()) << what;
    EXPECT_GT(std::abs(Correlation(d_subtalar, d_tibia[1])), 0.97) << what;
    EXPECT_LT(Correlation(d_subtalar, d_hip_rotation), -0.9) << what;
    EXPECT_LT(std::max(d_tibia[0].Rms(), d_tibia[2].Rms()), 0.4) << what;
    EXPECT_LT(refit_ours.Rms(), 0.05) << what;
    EXPECT_LT(refit_theirs.Rms(), 0.6) << what;
    EXPECT_LT(foot_ours.Mean(), foot_theirs.Mean() + 0.3) << what;
    EXPECT_LT(ankle_ours.Mean(), ankle_theirs.Mean() + 0.6) << what;
    EXPECT_GT(best_other, base - 0.1) << what;
  }
}

// AddBiomechanics fits several trials at once (the five with the most marker motion). Our sphere /
// cylinder fits over all six walking trials at once (one recording of the six, an all-missing frame
// between them so that no smoothing term links two trials; the joint terms' kinds and weights then
// come from all six) instead of each trial alone: every trial's first and final IK are as before,
// only the joint targets differ (gap-edge outliers rejected per trial as before). Measured: further
// from AddBiomechanics' IK, worst walking side (deg, all six / each alone) hip flexion 0.99 / 0.85,
// adduction 0.87 / 0.71, hip rotation 2.46 / 0.89, knee 1.31 / 0.53, ankle 1.02 / 0.50, subtalar
// 3.18 / 1.60; so the fits stay per trial.
TEST(ConvertReal, TierAJointFitsOverAllWalkingTrialsAtOnceAreFurther) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  const auto dir = mocap / "addbio_opencap_subject4";
  FreeLumbarAddBioFit fit(dir);
  auto& [summary, m, set, options] = fit;
  const std::vector<std::string> trials = AddBioWalkingTrials();
  std::vector<MarkerRecording> recs;
  // Each trial's gap-edge outliers rejected as SolveTrial would alone (every column tested; the
  // markers off the set are not used), so that the recording of all six needs no rejection of its own.
  std::vector<int> rejected;
  for (const std::string& t : trials) {
    GapOutlierResult cleaned = RejectGapOutliers(ReadMarkerRecording(dir / "MarkerData" / (t + ".trc")), options.gap_outliers);
    rejected.push_back(static_cast<int>(cleaned.rejected.size()));
    recs.push_back(std::move(cleaned.cleaned));
  }
  const std::vector<std::string>& names = recs[0].marker_names();
  std::vector<int> begin;
  int total = 0;
  for (const MarkerRecording& r : recs) begin.push_back(total), total += r.NumFrames() + 1;
  MarkerRecording all(names, recs[0].frame_rate(), total);
  for (size_t i = 0; i < recs.size(); ++i) {
    for (int f = 0; f <= recs[i].NumFrames(); ++f) all.SetTime(begin[i] + f, (begin[i] + f) / recs[0].frame_rate());
    for (int f = 0; f < recs[i].NumFrames(); ++f) {
      for (size_t k = 0; k < names.size(); ++k) {
        const int c = recs[i].MarkerIndex(names[k]);
        if (c >= 0 && recs[i].IsValid(f, c)) all.SetPosition(begin[i] + f, static_cast<int>(k), recs[i].Position(f, c));
      }
    }
  }
  InverseKinematicsOptions joint_options = options;
  joint_options.gap_outliers.enabled = false;  // done per trial; a trial's first and last frames are no gap edges
  const IkTrialResult joint = SolveTrial(m.model, set, all, joint_options, &m.chain);
  EXPECT_EQ(joint.summary.num_flagged, static_cast<int>(trials.size()));  // the frames between the trials
  double worst[2][6] = {};  // [all at once, each alone][group]
  for (size_t i = 0; i < recs.size(); ++i) {
    IkTrialResult part = joint;
    part.frames.assign(joint.frames.begin() + begin[i], joint.frames.begin() + begin[i] + recs[i].NumFrames());
    part.times = recs[i].times();
    const IkTrialResult alone = SolveTrial(m.model, set, recs[i], joint_options, &m.chain);
    const OpenSimStorage ref = ReadOpenSimStorage(dir / "IK" / (trials[i] + "_ik.mot"));
    const auto rows = CompareWithStorage(part, ref, false), rows_alone = CompareWithStorage(alone, ref, false);
    PrintComparison("tier (a) " + trials[i] + " --addbio-ik, fits over all walking trials vs AddBiomechanics IK, deg", rows);
    for (int k = 0; k < 2; ++k) {
      for (const JointComparison& row : k ? rows_alone : rows) {
        for (int g = 0; g < 6; ++g) {
          if (row.joint.rfind(TierARanges::kGroups[g], 0) == 0) worst[k][g] = std::max(worst[k][g], row.rmse / kDeg);
        }
      }
    }
  }
  std::printf("tier (a) AddBiomechanics walking, worst RMSE deg, fits over all walking trials / each trial alone:");
  for (int g = 0; g < 6; ++g) std::printf(" %s %.2f / %.2f", TierARanges::kGroups[g], worst[0][g], worst[1][g]);
  std::printf("\n");
  EXPECT_LT(worst[1][5], 1.8);  // each alone: TierAWithAFreeLumbar's figure
  for (int g : {2, 3, 4, 5}) EXPECT_GT(worst[0][g], worst[1][g] + 0.3) << TierARanges::kGroups[g];
}

}  // namespace
}  // namespace legtrack
