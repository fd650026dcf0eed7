// The subject fit from a surface scan (model/scan_fit.h) on scans the tests simulate
// (sim/scan.h) of a known subject whose shape differs from the generic model the fit starts from.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <filesystem>
#include <iostream>
#include <limits>
#include <random>

#include "core/error.h"
#include "model/kinematics.h"
#include "model/mesh_ply.h"
#include "model/model_io.h"
#include "model/motion_io.h"
#include "model/scan_fit_outputs.h"
#include "core/image_file.h"
#include "model/model_generator.h"
#include "model/scan_cloud.h"
#include "model/scan_fit.h"
#include "model/shaped_model.h"
#include "sim/scan.h"
#include "sim/scenario.h"
#include "sim/session_simulator.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

using ::legtrack::test::ErrorOf;
using ::legtrack::test::TempDir;
using ::testing::HasSubstr;
namespace fs = std::filesystem;

// The fit starts from the generic model (1.75 m, 70 kg).
const LegModel& Generic() {
  static const LegModel model = GenerateLegModel(AnthropometricMeasures{});
  return model;
}

// The subject: shorter, lighter, with a long thigh and a short shank for the height.
const LegModel& Subject() {
  static const LegModel model = [] {
    AnthropometricMeasures m;
    m.height = 1.66;
    m.mass = 58.0;
    m.thigh_length = 0.43;
    m.shank_length = 0.39;
    m.thigh_girth = 0.50;
    return GenerateLegModel(m);
  }();
  return model;
}

// The subject standing at 30 degrees heading, off the origin.
LegPose SubjectPose() {
  LegPose pose = Subject().StandingPose();
  pose.world_from_pelvis.rotation = ExpSO3(Eigen::Vector3d(0.0, 0.0, 30.0 * M_PI / 180.0));
  pose.world_from_pelvis.translation.x() = 0.4;
  pose.world_from_pelvis.translation.y() = -0.25;
  return pose;
}

ScanCloud ScanOf(const std::vector<ScanPoint>& points, const std::string& name = "scan.ply") {
  ScanCloud cloud;
  cloud.source = name;
  for (const auto& p : points) {
    cloud.points.push_back(p.position);
    cloud.normals.push_back(p.normal);
  }
  return cloud;
}

const std::vector<ScanPoint>& SubjectScan() {
  static const std::vector<ScanPoint> points = [] {
    ScanOptions options;
    options.num_points = 20000;
    options.noise_sd = 0.001;
    return SimulateSurfaceScan(Subject(), SubjectPose().world_from_pelvis, options, 7);
  }();
  return points;
}

// The largest joint centre error (m) of the fitted pose and shape against the subject's truth.
double MaxJointCentreError(const ScanFitResult& fit, const LegModel& truth_model = Subject(),
                           const LegPose& truth_pose = SubjectPose()) {
  LegState fitted(Generic()), truth(truth_model);
  UpdateKinematics(Generic(), fit.pose, fit.shape, &fitted);
  UpdateKinematics(truth_model, truth_pose, &truth);
  double worst = 0.0;
  for (const char* name : {"thigh_r", "shank_r", "talus_r", "foot_r", "thigh_l", "shank_l", "talus_l", "foot_l"}) {
    const int k = Generic().SegmentIndex(name);
    const double e = (fitted.joint_centre_in_world(k) - truth.joint_centre_in_world(truth_model.SegmentIndex(name))).norm();
    std::cout << "  joint centre " << name << ": " << 1000.0 * e << " mm\n";
    worst = std::max(worst, e);
  }
  return worst;
}

// The largest relative error of the segment lengths (the shape parameters named *.length) whose
// segment name starts with `prefix` ("" for all), against `truth`'s.
double MaxLengthError(const ScanFitResult& fit, const std::string& prefix = "", const LegModel& truth_model = Subject()) {
  double worst = 0.0;
  const auto& names = Generic().shape_parameter_names();
  for (size_t i = 0; i < names.size(); ++i) {
    if (names[i].find(".length") == std::string::npos || names[i].rfind(prefix, 0) != 0) continue;
    const double truth = truth_model.reference_shape()[i];
    const double e = std::abs(fit.shape[i] / truth - 1.0);
    std::cout << "  " << names[i] << ": fitted " << fit.shape[i] << " m, truth " << truth << " m (" << 100.0 * e
              << "%)\n";
    worst = std::max(worst, e);
  }
  return worst;
}

TEST(ScanFit, RecoversTheSubjectsJointCentresAndLengthsFromTheGenericModel) {
  const ScanFitResult fit = FitModelToScan(Generic(), ScanOf(SubjectScan()));
  std::cout << fit.summary.BriefReport();
  EXPECT_LT(MaxJointCentreError(fit), 0.01);
  // The lengths between joint centres: the hip width (pelvis) and the thighs and shanks.
  EXPECT_LT(MaxLengthError(fit, "pelvis"), 0.01);
  EXPECT_LT(MaxLengthError(fit, "thigh"), 0.01);
  EXPECT_LT(MaxLengthError(fit, "shank"), 0.01);
  // The foot (heel to toe): the generic model's talus is not scaled (model/model_generator.h), so
  // its subtalar centre sits about 2.5 mm off the subject's and the fit stretches the foot over
  // heel and toe: about 1% (the joint centres stay within a few mm).
  EXPECT_LT(MaxLengthError(fit, "foot"), 0.015);
  // Noise 1 mm per coordinate: |N(0, 1 mm)| along the normal has mean 0.8 mm.
  EXPECT_LT(fit.summary.mean_residual, 0.0015);
  EXPECT_EQ(fit.summary.floor_points, 0);
  EXPECT_TRUE(fit.summary.conversion.empty());
  EXPECT_EQ(fit.summary.scan_points, static_cast<int>(SubjectScan().size()));
  // The subject model carries the shape: posed at its reference shape it is the fitted surface.
  const LegModel subject = LegModel::FromDefinition(fit.subject);
  LegState a(Generic()), b(subject);
  UpdateKinematics(Generic(), fit.pose, fit.shape, &a);
  UpdateKinematics(subject, fit.pose, &b);
  PoseVertices(Generic(), &a);
  PoseVertices(subject, &b);
  for (int v = 0; v < subject.num_vertices(); v += 97) {
    EXPECT_LT((a.vertices_in_world()[v] - b.vertices_in_world()[v]).norm(), 1e-5) << v;
  }
}

TEST(ScanFit, RecoversAShapeTheModelCanTakeExactly) {
  // The subject as the generic model re-based at a shape 6% shorter, thighs 3% longer, girths 8% larger.
  Eigen::VectorXd shape = Generic().reference_shape();
  const auto& names = Generic().shape_parameter_names();
  for (size_t i = 0; i < names.size(); ++i) {
    shape[i] *= names[i].find(".girth") != std::string::npos ? 1.08 : names[i].rfind("thigh", 0) == 0 ? 0.97 : 0.94;
  }
  const LegModel subject = LegModel::FromDefinition(DefinitionWithShape(Generic(), shape));
  LegPose pose = subject.StandingPose();
  pose.world_from_pelvis.rotation = ExpSO3(Eigen::Vector3d(0.0, 0.0, -2.0));
  ScanOptions scan_options;
  scan_options.num_points = 20000;
  const ScanFitResult fit =
      FitModelToScan(Generic(), ScanOf(SimulateSurfaceScan(subject, pose.world_from_pelvis, scan_options, 9)));
  std::cout << fit.summary.BriefReport();
  EXPECT_LT(MaxLengthError(fit, "", subject), 0.005);
  for (int i = 0; i < shape.size(); ++i) EXPECT_NEAR(fit.shape[i] / shape[i], 1.0, 0.01) << names[i];
  EXPECT_LT(fit.summary.mean_residual, 0.0012);
}

TEST(ScanFit, ASimulatedSessionsTruthScanGivesItsSubject) {
  // legtrack-simulate's truth/scan.ply (40,000 points asked, 1 mm noise) of its default subject
  // (1.66 m, 60 kg, fuller thighs, slimmer calves, a finer mesh than the generic model's), read from
  // the file as the fit stage reads it.
  ScenarioOptions scenario = ScenarioForPreset(ScenarioPreset::kClean);
  scenario.num_frames = 1;
  scenario.num_threads = 1;
  scenario.outputs = {};
  scenario.outputs.images = scenario.outputs.truth_buffers = scenario.outputs.markers = false;
  scenario.outputs.calibration = scenario.outputs.preview = false;
  SimulateRunOptions run;
  run.progress.mode = ProgressOptions::Mode::kNever;
  const fs::path dir = test::OutputPath("session");
  SimulateSession(scenario, dir, run);
  const LegModel truth = ReadLegModel(dir / "truth" / "subject.yaml");
  LegPose pose = truth.StandingPose();
  pose.world_from_pelvis.translation.head<2>() += scenario.ring.ring_centre.head<2>();
  const ScanFitResult fit = FitScanFile(dir / "truth" / "scan.ply", Generic());
  std::cout << fit.summary.BriefReport();
  for (const auto& seg : fit.summary.segments) {
    std::cout << "  " << seg.segment << ": " << seg.points << " points, mean " << 1000.0 * seg.mean << " mm, max "
              << 1000.0 * seg.max << " mm\n";
  }
  EXPECT_LT(MaxJointCentreError(fit, truth, pose), 0.01);
  EXPECT_LT(MaxLengthError(fit, "thigh", truth), 0.01);
  EXPECT_LT(MaxLengthError(fit, "shank", truth), 0.01);
  // Not within 1%: the hip width and the foot. This subject's pelvis is wider for its hip width
  // than the generic model's (the generator draws the pelvis's width from the hip girth, while the
  // model's shape scales it with the hip width, model/leg_model.h), so no shape of the generic model
  // has this pelvis and the fit widens the hips by about 2% to cover it; the foot as in the first
  // test. The shanks and feet, whose shape the model can take, fit to the noise.
  EXPECT_LT(MaxLengthError(fit, "pelvis", truth), 0.025);
  EXPECT_LT(MaxLengthError(fit, "foot", truth), 0.02);
  for (const auto& seg : fit.summary.segments) {
    if (seg.segment.rfind("shank", 0) == 0 || seg.segment.rfind("foot", 0) == 0) {
      EXPECT_LT(seg.mean, 0.0012) << seg.segment;
    }
  }
  EXPECT_LT(fit.summary.mean_residual, 0.003);
}

// A smaller scan for the refusals and conversions (fewer points: quicker).
const std::vector<ScanPoint>& SmallScan() {
  static const std::vector<ScanPoint> points = [] {
    ScanOptions options;
    options.num_points = 8000;
    return SimulateSurfaceScan(Subject(), SubjectPose().world_from_pelvis, options, 11);
  }();
  return points;
}

ScanFitOptions Quick() {
  ScanFitOptions options;
  options.coarse_points = 2000;
  options.heading_candidates = 2;
  return options;
}

TEST(ScanFit, AScanInMillimetresIsRefusedAndConvertedWithTheOption) {
  ScanCloud scan = ScanOf(SmallScan(), "scan_mm.ply");
  for (auto& p : scan.points) p *= 1000.0;
  const std::string error = ErrorOf([&] { FitModelToScan(Generic(), scan, Quick()); });
  std::cout << error << "\n";
  EXPECT_THAT(error, HasSubstr("scan_mm.ply: the scan looks like mm, not m"));
  EXPECT_THAT(error, HasSubstr("Set scan_units: mm"));
  ScanFitOptions options = Quick();
  options.scan_units = ScanUnits::kMillimetre;
  const ScanFitResult fit = FitModelToScan(Generic(), scan, options);
  EXPECT_THAT(fit.summary.conversion, HasSubstr("mm to m"));
  EXPECT_THAT(fit.summary.BriefReport(), HasSubstr("converted: mm to m"));
  EXPECT_LT(MaxJointCentreError(fit), 0.015);
  // A scan in metres declared as centimetres is refused too (never rescaled silently).
  options.scan_units = ScanUnits::kCentimetre;
  EXPECT_THAT(ErrorOf([&] { FitModelToScan(Generic(), ScanOf(SmallScan()), options); }),
              HasSubstr("looks like m, not cm"));
}

TEST(ScanFit, AScanWithYUpIsRefusedAndTurnedWithTheOption) {
  ScanCloud scan = ScanOf(SmallScan(), "scan_yup.pcd");
  const Eigen::Matrix3d file_from_world = WorldFromScanAxes(ScanUpAxis::kY).transpose();
  for (auto& p : scan.points) p = file_from_world * p;
  for (auto& n : scan.normals) n = file_from_world * n;
  const std::string error = ErrorOf([&] { FitModelToScan(Generic(), scan, Quick()); });
  std::cout << error << "\n";
  EXPECT_THAT(error, HasSubstr("scan_yup.pcd: the scan's up axis looks like y, not z"));
  EXPECT_THAT(error, HasSubstr("Set scan_up_axis: y"));
  ScanFitOptions options = Quick();
  options.scan_up_axis = ScanUpAxis::kY;
  const ScanFitResult fit = FitModelToScan(Generic(), scan, options);
  EXPECT_EQ(fit.summary.conversion, "y up to z up");
  EXPECT_LT(MaxJointCentreError(fit), 0.015);
}

TEST(ScanFit, FloorAndClutterAreCroppedCountedAndLeaveTheFitAccurate) {
  ScanCloud scan = ScanOf(SmallScan());
  std::mt19937 random(3);
  std::uniform_real_distribution<double> across(-1.0, 1.0);
  std::normal_distribution<double> noise(0.0, 0.001);
  const Eigen::Vector3d centre = SubjectPose().world_from_pelvis.translation;
  const int floor_points = 4000;
  for (int i = 0; i < floor_points; ++i) {
    scan.points.emplace_back(centre.x() + across(random), centre.y() + across(random), noise(random));
    scan.normals.emplace_back(0.0, 0.0, 1.0);
  }
  // A box 30 cm beside the subject (a chair, a bag): outliers.
  const int clutter = 300;
  for (int i = 0; i < clutter; ++i) {
    scan.points.emplace_back(centre.x() + 0.1 * across(random), centre.y() + 0.6 + 0.1 * across(random),
                             0.5 + 0.1 * across(random));
    scan.normals.emplace_back(Eigen::Vector3d::Zero());
  }
  const ScanFitResult fit = FitModelToScan(Generic(), scan, Quick());
  std::cout << fit.summary.BriefReport();
  EXPECT_GE(fit.summary.floor_points, floor_points * 95 / 100);
  EXPECT_LE(fit.summary.floor_points, floor_points + 200);
  EXPECT_GE(fit.summary.outlier_points, clutter);
  EXPECT_LE(fit.summary.outlier_points, clutter + 100);
  EXPECT_THAT(fit.summary.BriefReport(), HasSubstr(std::to_string(fit.summary.floor_points) + " floor"));
  EXPECT_LT(MaxJointCentreError(fit), 0.015);
  EXPECT_LT(fit.summary.mean_residual, 0.002);
}

TEST(ScanFit, HolesInTheScanLeaveTheFitAccurate) {
  // The front of the right thigh and the whole left foot missing (a scanner's shadow, a sock).
  const Rigid3d pelvis_from_world = SubjectPose().world_from_pelvis.Inverse();
  std::vector<ScanPoint> holed;
  for (const auto& p : SmallScan()) {
    const std::string& name = Subject().segment_name(p.segment);
    if (name == "foot_l") continue;
    if (name == "thigh_r" && (pelvis_from_world * p.position).x() > 0.0) continue;
    holed.push_back(p);
  }
  const ScanFitResult fit = FitModelToScan(Generic(), ScanOf(holed), Quick());
  std::cout << fit.summary.BriefReport();
  EXPECT_LT(MaxJointCentreError(fit), 0.01);
  EXPECT_LT(MaxLengthError(fit, "thigh"), 0.01);
  // The left foot's shape rests on the priors (symmetry; the ankle held by the pull to standing):
  // the summary says so.
  EXPECT_THAT(fit.summary.BriefReport(), HasSubstr("warning: foot_l: "));
  EXPECT_THAT(fit.summary.BriefReport(), HasSubstr("its shape rests on the priors"));
}

TEST(ScanFit, AScanOfOneLegIsRefusedNamingTheMissingLeg) {
  std::vector<ScanPoint> one_leg;
  for (const auto& p : SmallScan()) {
    const std::string& name = Subject().segment_name(p.segment);
    if (name.size() > 2 && name.substr(name.size() - 2) == "_l") continue;
    one_leg.push_back(p);
  }
  const std::string error = ErrorOf([&] { FitModelToScan(Generic(), ScanOf(one_leg, "one_leg.ply"), Quick()); });
  std::cout << error << "\n";
  EXPECT_THAT(error, HasSubstr("one_leg.ply: the scan covers the left leg with"));
  EXPECT_THAT(error, HasSubstr("Scan both legs"));
}

TEST(ScanFit, AScanOfSomethingElseIsRefused) {
  // A box of random points the size of a lower body: nothing near the model after the start.
  ScanCloud scan;
  scan.source = "box.ply";
  std::mt19937 random(5);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int i = 0; i < 5000; ++i) scan.points.emplace_back(0.6 * unit(random), 0.6 * unit(random), unit(random));
  scan.normals.assign(scan.points.size(), Eigen::Vector3d::Zero());
  const std::string error = ErrorOf([&] { FitModelToScan(Generic(), scan, Quick()); });
  std::cout << error << "\n";
  EXPECT_THAT(error, HasSubstr("box.ply: after the start alignment only"));
  EXPECT_THAT(error, HasSubstr("(min_near_fraction)"));
  // And one the size of a house is not a lower body in any unit.
  for (auto& p : scan.points) p *= 20.0;
  EXPECT_THAT(ErrorOf([&] { FitModelToScan(Generic(), scan, Quick()); }),
              HasSubstr("box.ply: the scan is not the size of a lower body in m, cm or mm"));
}

TEST(ScanCloud, ReadsPlyCloudsMeshesAndPcdAndRefusesBadFiles) {
  const fs::path dir = TempDir("scan_cloud");
  WriteScanPly(dir / "scan.ply", SmallScan());
  const ScanCloud ply = ReadScanCloud(dir / "scan.ply");
  ASSERT_EQ(ply.points.size(), SmallScan().size());
  EXPECT_EQ(ply.normals_from, "file");
  EXPECT_LT((ply.points[5] - SmallScan()[5].position).norm(), 1e-6);
  EXPECT_NEAR(std::abs(ply.normals[5].dot(SmallScan()[5].normal)), 1.0, 1e-6);

  // A mesh PLY without normals: its vertices, normals from its faces (outward, as the mesh's winding).
  LegState state(Subject());
  UpdateKinematics(Subject(), SubjectPose(), &state);
  TriMesh posed;
  PoseMeshInto(Subject(), state, &posed);
  WritePlyMesh(dir / "mesh.ply", posed.vertices, posed.triangles, {});
  const ScanCloud mesh = ReadScanCloud(dir / "mesh.ply");
  EXPECT_EQ(mesh.points.size(), posed.vertices.size());
  EXPECT_EQ(mesh.normals_from, "faces");
  const ScanFitResult fit = FitModelToScan(Generic(), mesh, Quick());
  EXPECT_LT(MaxJointCentreError(fit), 0.015);

  // A PCD cloud without normals: estimated.
  {
    std::ofstream pcd(dir / "cloud.pcd");
    pcd << "VERSION .7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2000\nHEIGHT 1\n"
           "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2000\nDATA ascii\n";
    for (int i = 0; i < 2000; ++i) {
      const Eigen::Vector3d& p = SmallScan()[i * 3].position;
      pcd << p.x() << " " << p.y() << " " << p.z() << "\n";
    }
  }
  const ScanCloud pcd = ReadScanCloud(dir / "cloud.pcd");
  EXPECT_EQ(pcd.points.size(), 2000u);
  EXPECT_EQ(pcd.normals_from, "estimated");
  int close = 0;
  for (int i = 0; i < 2000; ++i) close += std::abs(pcd.normals[i].dot(SmallScan()[i * 3].normal)) > 0.8;
  EXPECT_GT(close, 1600);
  // The fit runs on estimated normals (their sign is not used).
  EXPECT_LT(MaxJointCentreError(FitModelToScan(Generic(), pcd, Quick())), 0.015);

  EXPECT_THAT(ErrorOf([&] { ReadScanCloud(dir / "missing.ply"); }), HasSubstr("missing.ply: no such scan file"));
  test::WriteBytes(dir / "garbage.ply", "this is not a ply file\n");
  EXPECT_THAT(ErrorOf([&] { ReadScanCloud(dir / "garbage.ply"); }), HasSubstr("garbage.ply: cannot read"));
  test::WriteBytes(dir / "scan.xyz", "0 0 0\n");
  EXPECT_THAT(ErrorOf([&] { ReadScanCloud(dir / "scan.xyz"); }), HasSubstr("unknown scan format '.xyz'"));
  test::WriteBytes(dir / "empty.ply",
                   "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\nproperty float z\n"
                   "end_header\n");
  EXPECT_THAT(ErrorOf([&] { ReadScanCloud(dir / "empty.ply"); }), HasSubstr("empty.ply"));
  std::vector<ScanPoint> with_nan = {SmallScan()[0], SmallScan()[1], SmallScan()[2]};
  with_nan[1].position.y() = std::nan("");
  WriteScanPly(dir / "nan.ply", with_nan);
  EXPECT_THAT(ErrorOf([&] { ReadScanCloud(dir / "nan.ply"); }),
              HasSubstr("nan.ply: point 1 has a coordinate that is not finite"));
  ScanCloud in_memory = ScanOf(SmallScan(), "caller's cloud");
  in_memory.points[17].z() = std::numeric_limits<double>::infinity();
  EXPECT_THAT(ErrorOf([&] { FitModelToScan(Generic(), in_memory, Quick()); }),
              HasSubstr("caller's cloud: point 17 has a coordinate that is not finite"));
}

TEST(ScanFitOptions, ValidateNamesTheField) {
  ScanFitOptions options;
  options.huber_scale = -1.0;
  EXPECT_THAT(ErrorOf([&] { options.Validate("fit.yaml"); }), HasSubstr("fit.yaml: ScanFitOptions.huber_scale = -1"));
  options = {};
  options.max_points = 50;
  EXPECT_THAT(ErrorOf([&] { options.Validate(); }), HasSubstr("ScanFitOptions.max_points = 50"));
  options = {};
  options.heading_candidates = 0;
  EXPECT_THAT(ErrorOf([&] { FitModelToScan(Generic(), ScanOf(SmallScan()), options); }),
              HasSubstr("ScanFitOptions.heading_candidates = 0"));
  test::ExpectEnumNamesRoundTrip({ScanUnits::kMetre, ScanUnits::kCentimetre, ScanUnits::kMillimetre},
                                 ScanUnitsToString, StringToScanUnits);
  test::ExpectEnumNamesRoundTrip({ScanUpAxis::kZ, ScanUpAxis::kY, ScanUpAxis::kX}, ScanUpAxisToString,
                                 StringToScanUpAxis);
}

TEST(ShapedModel, TheDefinitionWithAShapeIsTheModelPosedAtThatShape) {
  Eigen::VectorXd shape = Generic().reference_shape();
  for (int i = 0; i < shape.size(); ++i) shape[i] *= 1.0 + 0.03 * ((i % 5) - 2);
  const LegModel shaped = LegModel::FromDefinition(DefinitionWithShape(Generic(), shape));
  EXPECT_TRUE(shaped.reference_shape().isApprox(shape));
  LegPose pose = Generic().StandingPose();
  pose.angles[kKneeAngleR] = 0.6;
  pose.angles[kHipFlexionL] = 0.4;
  LegState a(Generic()), b(shaped);
  UpdateKinematics(Generic(), pose, shape, &a);
  UpdateKinematics(shaped, pose, &b);
  for (int k = 0; k < shaped.num_segments(); ++k) {
    EXPECT_LT((a.joint_centre_in_world(k) - b.joint_centre_in_world(k)).norm(), 1e-12) << shaped.segment_name(k);
  }
  for (int m = 0; m < shaped.num_markers(); ++m) {
    EXPECT_LT((MarkerInWorld(Generic(), a, m) - MarkerInWorld(shaped, b, m)).norm(), 1e-12) << shaped.marker(m).name;
  }
  for (int v = 0; v < shaped.num_vertices(); v += 13) {
    EXPECT_LT((VertexInWorld(Generic(), a, v) - VertexInWorld(shaped, b, v)).norm(), 1e-6) << v;
  }
  shape[0] = -1.0;
  EXPECT_THAT(ErrorOf([&] { DefinitionWithShape(Generic(), shape); }), HasSubstr("pelvis.length"));
}

TEST(ScanFitOutputs, TheRouteWritesTheSubjectPoseSummaryAndPictureOrNothing) {
  const fs::path dir = TempDir("scan_fit_route");
  WriteLegModel(dir / "generic.yaml", Generic());
  WriteScanPly(dir / "scan.ply", SmallScan());
  ScanFitRequest request;
  request.scan = dir / "scan.ply";
  request.model = dir / "generic.yaml";
  request.out = dir / "out";
  request.fit = Quick();
  const ScanFitSummary summary = RunScanFit(request);
  EXPECT_EQ(summary.scan, (dir / "scan.ply").string());
  for (const char* name : {"subject.yaml", "subject.ply", "scan_pose.yaml", "scan_fit.yaml", "scan_fit.png"}) {
    EXPECT_TRUE(fs::is_regular_file(dir / "out" / name)) << name;
  }
  // The written subject and pose put the joint centres where the fit found them.
  const LegModel subject = ReadLegModel(dir / "out" / "subject.yaml");
  const PoseFile pose = ReadPoseYaml(dir / "out" / "scan_pose.yaml");
  LegState fitted(subject), truth(Subject());
  UpdateKinematics(subject, pose.pose, &fitted);
  UpdateKinematics(Subject(), SubjectPose(), &truth);
  for (const char* name : {"thigh_r", "shank_r", "talus_l"}) {
    EXPECT_LT((fitted.joint_centre_in_world(subject.SegmentIndex(name)) -
               truth.joint_centre_in_world(Subject().SegmentIndex(name))).norm(), 0.015) << name;
  }
  const std::string yaml = test::ReadBytes(dir / "out" / "scan_fit.yaml");
  EXPECT_THAT(yaml, HasSubstr("floor_points: 0"));
  EXPECT_THAT(yaml, HasSubstr("conversion: none"));
  const ImageU8 picture = ReadImageU8(dir / "out" / "scan_fit.png");
  EXPECT_EQ(picture.width, 2 * 400 + 3 * 4);
  EXPECT_GT(picture.height, 600);

  // Refused inputs leave nothing: a scan in millimetres, a missing model, an earlier folder kept.
  std::vector<ScanPoint> scaled = SmallScan();
  for (auto& p : scaled) p.position *= 1000.0;
  WriteScanPly(dir / "scan_mm.ply", scaled);
  request.scan = dir / "scan_mm.ply";
  request.out = dir / "out_mm";
  test::ExpectRefusedLeavingNothing([&] { RunScanFit(request); }, request.out, "Set scan_units: mm");
  request.scan = dir / "scan.ply";
  request.model = dir / "missing.yaml";
  test::ExpectRefusedLeavingNothing([&] { RunScanFit(request); }, request.out, "missing.yaml");
  request.model = dir / "generic.yaml";
  request.out = dir / "out";
  const std::string before = test::ReadBytes(dir / "out" / "scan_fit.yaml");
  EXPECT_THAT(ErrorOf([&] { RunScanFit(request); }), HasSubstr("out"));
  EXPECT_EQ(test::ReadBytes(dir / "out" / "scan_fit.yaml"), before);
}

}  // namespace
}  // namespace legtrack
