// The fit stage's static route (track/fit_model.h, through RunFit and its written subject.yaml) on the
// shared static trials, the segment lengths against references made by other tools from the same
// trials: the scaled OpenSim models shipped beside them (OpenSim's Scale tool for subject01 and the
// manually scaled subject 4, AddBiomechanics' optimised scaling for subject 4; capture/osim_model.h
// reads them), and for the Vicon Plug-in Gait calibrations the joint centres Nexus wrote into the
// C3D (its segment points: the femur's origin LFEO/RFEO is the knee centre, the tibia's LTIO/RTIO the
// ankle centre, the femur's proximal point LFEP/RFEP the hip centre). Figures: docs/VALIDATION.md,
// "Subject model from a static trial (legtrack-fit --static)".
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>

#include "capture/c3d.h"
#include "capture/marker_set.h"
#include "capture/osim_model.h"
#include "model/kinematics.h"
#include "model/model_io.h"
#include "tests/test_util.h"
#include "track/fit_stage.h"

namespace legtrack {
namespace {

namespace fs = std::filesystem;

// The static route's model, through the stage and read back from its output folder.
struct StaticFit {
  FitSummary summary;
  SegmentLengths lengths;  // of the written subject.yaml
  std::string fit_yaml;    // the written fit.yaml
};
StaticFit FitStatic(const fs::path& trial, const std::string& name) {
  FitRequest r;
  r.static_trial = trial;
  r.out = test::OutputPath(name);
  StaticFit f;
  f.summary = RunFit(r);
  f.lengths = SegmentLengthsOf(ReadLegModel(r.out / "subject.yaml"));
  f.fit_yaml = test::ReadBytes(r.out / "fit.yaml");
  return f;
}

// A reference model's foot: the horizontal distance between its heel and toe markers at its zero
// pose (ours: the foot segment's length, the static trial's heel to toe distance); 0 without them.
double FootLength(const LegModel& model, const std::string& heel, const std::string& toe) {
  const int h = model.MarkerIndex(heel), t = model.MarkerIndex(toe);
  if (h < 0 || t < 0) return 0.0;
  LegState state(model);
  UpdateKinematics(model, model.StandingPose(), &state);
  return (MarkerInWorld(model, state, t) - MarkerInWorld(model, state, h)).head<2>().norm();
}

void Print(const char* what, const SegmentLengths& l) {
  std::printf("%-44s thigh %.4f %.4f  shank %.4f %.4f  foot %.4f %.4f  hip width %.4f\n", what, l.thigh_r, l.thigh_l,
              l.shank_r, l.shank_l, l.foot_r, l.foot_l, l.hip_width);
}

// How close ours must be to a reference, m: each side's thigh, shank and leg (their sum, hip to ankle
// centre), the hip width and (where the reference has one) the foot. Set from the measured
// differences (docs/VALIDATION.md) with a few millimetres of margin: a regression guard, and the
// spread between two trusted scalings of one subject is of the same size.
struct Tolerance {
  double thigh, shank, leg, hip_width, foot;
};
void ExpectAgreement(const SegmentLengths& ours, const SegmentLengths& ref, const Tolerance& t) {
  EXPECT_NEAR(ours.thigh_r, ref.thigh_r, t.thigh);
  EXPECT_NEAR(ours.thigh_l, ref.thigh_l, t.thigh);
  EXPECT_NEAR(ours.shank_r, ref.shank_r, t.shank);
  EXPECT_NEAR(ours.shank_l, ref.shank_l, t.shank);
  EXPECT_NEAR(ours.thigh_r + ours.shank_r, ref.thigh_r + ref.shank_r, t.leg);
  EXPECT_NEAR(ours.thigh_l + ours.shank_l, ref.thigh_l + ref.shank_l, t.leg);
  EXPECT_NEAR(ours.hip_width, ref.hip_width, t.hip_width);
  if (ref.foot_r > 0) {
    EXPECT_NEAR(ours.foot_r, ref.foot_r, t.foot);
  }
  if (ref.foot_l > 0) {
    EXPECT_NEAR(ours.foot_l, ref.foot_l, t.foot);
  }
}

SegmentLengths OsimLengths(const fs::path& osim, const std::string& heel_r, const std::string& toe_r,
                           const std::string& heel_l, const std::string& toe_l) {
  const LegModel model = ReadOsimLegModel(osim);
  SegmentLengths l = SegmentLengthsOf(model);
  l.foot_r = FootLength(model, heel_r, toe_r);
  l.foot_l = FootLength(model, heel_l, toe_l);
  return l;
}

void ExpectResidualsWithinOpenSimGuideline(const FitSummary& s) {
  ASSERT_TRUE(s.scaling.has_value());
  std::printf("  %s\n", s.scaling->BriefReport().c_str());
  EXPECT_TRUE(s.scaling->MeetsGuideline()) << s.scaling->BriefReport();
}

TEST(FitStaticReal, OpenSimSubject01AgainstItsScaledGait2354Model) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  const fs::path dir = mocap / "opensim_subject01_walk";
  const StaticFit ours = FitStatic(dir / "subject01_static.trc", "subject01");
  const SegmentLengths ref = OsimLengths(dir / "model/subject01_simbody.osim", "R.Heel", "R.Toe.Tip", "L.Heel", "L.Toe.Tip");
  Print("subject01 static, ours", ours.lengths);
  Print("subject01_simbody.osim (OpenSim Scale)", ref);
  ExpectResidualsWithinOpenSimGuideline(ours.summary);
  // OpenSim's knee centre (gait2354's, scaled) sits 1-1.5 cm above ours (the epicondyle midpoint):
  // thigh -1.5 / -1.1 cm, shank +3.2 / +1.4 cm, the leg +1.6 / +0.3 cm; hip width +1.7 cm.
  ExpectAgreement(ours.lengths, ref, {0.02, 0.035, 0.02, 0.02, 0.01});
}

TEST(FitStaticReal, AddBiomechanicsSubject4AgainstItsTwoScaledModels) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  const fs::path dir = mocap / "addbio_opencap_subject4";
  const StaticFit ours = FitStatic(dir / "MarkerData/static1.trc", "subject4");
  const SegmentLengths optimised =
      OsimLengths(dir / "Models/optimized_scale_and_markers.osim", "r_calc", "r_toe", "L_calc", "L_toe");
  const SegmentLengths manual = OsimLengths(dir / "Models/manually_scaled.osim", "r_calc", "r_toe", "L_calc", "L_toe");
  Print("subject4 static1, ours", ours.lengths);
  Print("optimized_scale_and_markers.osim (AddBio)", optimised);
  Print("manually_scaled.osim (OpenSim Scale)", manual);
  ExpectResidualsWithinOpenSimGuideline(ours.summary);
  // The two references differ from each other by up to 1.9 cm in the shank and 3.3 cm in hip width;
  // ours is within about 1 cm of the manual scaling everywhere.
  ExpectAgreement(ours.lengths, optimised, {0.02, 0.035, 0.025, 0.03, 0.01});
  ExpectAgreement(ours.lengths, manual, {0.015, 0.015, 0.01, 0.01, 0.01});
}

// Plug-in Gait's joint centres in the calibration C3D, averaged over its frames: the femur's
// proximal point and origin (hip and knee centres), the tibia's origin (ankle centre).
struct PlugInGaitCentres {
  Eigen::Vector3d hip[2], knee[2], ankle[2], pelvis_origin;
  SegmentLengths lengths;
};
PlugInGaitCentres ReadPlugInGaitCentres(const fs::path& c3d) {
  const MarkerRecording r = ReadC3d(c3d);
  auto mean = [&](const std::string& name) {
    const int m = r.RequireMarker(name);
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    int n = 0;
    for (int f = 0; f < r.NumFrames(); ++f) {
      if (!r.IsValid(f, m)) continue;
      sum += r.Position(f, m);
      ++n;
    }
    return Eigen::Vector3d(sum / std::max(n, 1));
  };
  PlugInGaitCentres c;
  for (int side = 0; side < 2; ++side) {
    const std::string s = side == 0 ? "R" : "L";
    c.hip[side] = mean(s + "FEP");
    c.knee[side] = mean(s + "FEO");
    c.ankle[side] = mean(s + "TIO");
  }
  c.pelvis_origin = mean("PELO");
  c.lengths.thigh_r = (c.hip[0] - c.knee[0]).norm();
  c.lengths.thigh_l = (c.hip[1] - c.knee[1]).norm();
  c.lengths.shank_r = (c.knee[0] - c.ankle[0]).norm();
  c.lengths.shank_l = (c.knee[1] - c.ankle[1]).norm();
  c.lengths.hip_width = (c.hip[0] - c.hip[1]).norm();
  return c;
}

TEST(FitStaticReal, ViconPlugInGaitCalibrationsAgainstNexusJointCentres) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  for (const char* trial : {"vicon_pig_BELT_C/PiG_Calibration-FlatFoot-Full.c3d", "vicon_pig_flatFoot/PiG_Calibration3_FF.c3d"}) {
    SCOPED_TRACE(trial);
    const StaticFit ours = FitStatic(mocap / trial, fs::path(trial).parent_path().string());
    const PlugInGaitCentres ref = ReadPlugInGaitCentres(mocap / trial);
    // The reading: Plug-in Gait's pelvis origin is the midpoint of its hip centres.
    EXPECT_LT((ref.pelvis_origin - 0.5 * (ref.hip[0] + ref.hip[1])).norm(), 1e-3);
    Print((fs::path(trial).parent_path().string() + ", ours").c_str(), ours.lengths);
    Print("  Nexus Plug-in Gait joint centres", ref.lengths);
    ExpectResidualsWithinOpenSimGuideline(ours.summary);
    // The operator's measured knee and ankle widths (PROCESSING group) place our knee and ankle
    // centres as Plug-in Gait does, and the trial's body mass sizes the girths.
    EXPECT_EQ(ours.summary.scaling->knee_centre_method, "lateral marker + knee width (measured)");
    EXPECT_EQ(ours.summary.scaling->ankle_centre_method, "lateral marker + ankle width (measured)");
    EXPECT_NE(ours.fit_yaml.find("mass_source: the trial's PROCESSING:Bodymass"), std::string::npos) << ours.fit_yaml;
    // Our hip centres (Harrington 2007) sit 1.8-2.0 cm from Plug-in Gait's (Davis 1991), about 1.3 cm
    // higher and further apart; so thigh +1.7-1.9 cm, shank -0.2 to -0.4 cm, hip width +1.8-2.0 cm.
    const double hip_r = (ours.summary.scaling->hip_centre_r - ref.hip[0]).norm();
    const double hip_l = (ours.summary.scaling->hip_centre_l - ref.hip[1]).norm();
    std::printf("  hip centres ours - Plug-in Gait's: right %.1f mm, left %.1f mm\n", 1e3 * hip_r, 1e3 * hip_l);
    EXPECT_LT(hip_r, 0.025);
    EXPECT_LT(hip_l, 0.025);
    ExpectAgreement(ours.lengths, ref.lengths, {0.025, 0.01, 0.02, 0.025, 0.0});
  }
}

// Two static trials of one subject (Rajagopal's subject 11; no scaled model is shipped beside them):
// the first with medial knee and ankle markers, the second without (default widths).
TEST(FitStaticReal, RajagopalSubject11TwoStaticTrialsAgree) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  const fs::path dir = mocap / "rajagopal_walk_subject11";
  const StaticFit first = FitStatic(dir / "static_walk_1.trc", "static_walk_1");
  const StaticFit second = FitStatic(dir / "static_walk_2.trc", "static_walk_2");
  Print("static_walk_1 (medial markers)", first.lengths);
  Print("static_walk_2 (default widths)", second.lengths);
  ExpectResidualsWithinOpenSimGuideline(first.summary);
  ExpectResidualsWithinOpenSimGuideline(second.summary);
  ExpectAgreement(first.lengths, second.lengths, {0.01, 0.012, 0.015, 0.005, 0.01});
}

// A walking trial given as the static one is refused, naming the motion, and nothing is written.
TEST(FitStaticReal, AWalkingTrialGivenAsTheStaticOneIsRefused) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  FitRequest r;
  r.static_trial = mocap / "vicon_pig_flatFoot/PiG_Motion3_FF.c3d";
  r.out = test::OutputPath("walking");
  test::ExpectRefusedLeavingNothing([&] { RunFit(r); }, r.out, "PiG_Motion3_FF.c3d: is not a static trial");
}

}  // namespace
}  // namespace legtrack
