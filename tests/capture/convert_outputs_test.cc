// legtrack-convert's outputs: scaling from lateral markers, every output for simulated trials, the run
// record, excluded markers, and the --reference comparison written by RunConvert.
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
using test::TempDir;
using test::NoiseFreeMotion;
using test::SimulateMarkers;
using test::kDeg;
using test::Find;
using test::ExpectTierB;
using test::Convert;

// ---- Bad input: clear InputError, nothing written ----------------------------------------------

// Scaling with lateral knee and ankle markers only (Plug-in Gait: the centres placed medially of the
// lateral marker by half the knee / ankle width) on a symmetric generated subject standing in its zero
// pose: both sides' centres where the model has them, mirror images of each other. (The left knee
// centre was once put laterally of its marker, 12 cm off, which turned the left hip 17 deg into
// abduction and the left subtalar joint 14 deg on the demo's simulated session.)
TEST(Scaling, LateralMarkerAndWidthCentresAreMedialOnBothSides) {
  const LegModel truth = GenerateLegModel({});
  Motion standing;
  standing.sample_rate = 100.0;
  for (int f = 0; f < 20; ++f) {
    LegPose pose;
    pose.world_from_pelvis.translation = Eigen::Vector3d(0.2, -0.1, truth.definition().standing_height);
    standing.times.push_back(f / standing.sample_rate);
    standing.poses.push_back(pose);
  }
  const MarkerRecording st = SimulateMarkers(truth, standing);
  ScalingOptions options;
  options.knee_width = 0.0;  // set from the generated model below
  LegState true_state(truth);
  UpdateKinematics(truth, standing.poses[0], &true_state);
  // The generated subject's own knee and ankle widths: twice the lateral marker's distance from the
  // joint centre, less the marker radius on each side.
  const auto width = [&](const char* marker, const char* segment) {
    const Eigen::Vector3d centre = true_state.world_from_segment(truth.SegmentIndex(segment)).translation;
    const Eigen::Vector3d lateral = MarkerInWorld(truth, true_state, truth.MarkerIndex(marker));
    return 2.0 * (std::abs((lateral - centre).y()) - options.marker_radius);
  };
  options.knee_width = width("RKNE", "shank_r");
  options.ankle_width = width("RANK", "talus_r");
  const SubjectScaling scaled = ScaleSubject(st, BuiltinMarkerSet("plug_in_gait"), options);
  EXPECT_EQ(scaled.summary.knee_centre_method, "lateral marker + knee width (default)");
  LegState state(scaled.model);
  UpdateKinematics(scaled.model, scaled.static_pose, &state);
  const auto centre = [](const LegModel& model, const LegState& s, const char* segment) {
    return s.world_from_segment(model.SegmentIndex(segment)).translation;
  };
  for (const char* segment : {"shank_r", "shank_l", "talus_r", "talus_l"}) {
    const Eigen::Vector3d ours = centre(scaled.model, state, segment), theirs = centre(truth, true_state, segment);
    const Eigen::Vector3d d = 1e3 * (ours - theirs);
    std::printf("%s origin in the static pose: (%+.1f, %+.1f, %+.1f) mm from the generated model's\n", segment, d.x(), d.y(), d.z());
    if (std::string(segment).rfind("shank", 0) == 0) {
      // The knee centre: medial-lateral within 1.1 mm (measured), 5.7-6.5 mm low (the lateral marker's
      // height on the thigh surface).
      EXPECT_LT(std::abs(d.y()), 2.0) << segment;
      EXPECT_LT(d.norm(), 10.0) << segment;
    } else {
      // The ankle centre is placed right too, but the scaled model's straight shank on a hinge knee
      // cannot take the generated leg's frontal-plane angle between thigh and shank: the static pose
      // fit leaves its talus 17 mm lateral on both sides (measured).
      EXPECT_LT(d.norm(), 25.0) << segment;
    }
  }
  const double y_mid = standing.poses[0].world_from_pelvis.translation.y();
  for (const char* side : {"shank", "talus"}) {
    const Eigen::Vector3d r = centre(scaled.model, state, (std::string(side) + "_r").c_str());
    const Eigen::Vector3d l = centre(scaled.model, state, (std::string(side) + "_l").c_str());
    const double tolerance = std::string(side) == "shank" ? 0.001 : 0.003;  // measured 0.2 / 2.1 mm
    EXPECT_NEAR(r.y() - y_mid, -(l.y() - y_mid), tolerance) << side;
    EXPECT_NEAR(r.x(), l.x(), tolerance) << side;
    EXPECT_NEAR(r.z(), l.z(), tolerance) << side;
  }
}

TEST(ConvertBadInput, StaticTrialWithoutAHipMarkerNamesIt) {
  const LegModel model = GenerateLegModel({});
  MarkerRecording rec = test::ShortWalkingMarkers(model);
  for (int f = 0; f < rec.NumFrames(); ++f) rec.SetMissing(f, rec.MarkerIndex("RASI"));
  const std::string error = ErrorOf([&] { ScaleSubject(rec, BuiltinMarkerSet("plug_in_gait")); });
  EXPECT_NE(error.find("RASI"), std::string::npos) << error;
  EXPECT_NE(error.find("hip joint centre"), std::string::npos) << error;
}

TEST(ConvertBadInput, NothingIsWrittenWhenOneTrialIsBad) {
  const auto dir = TempDir("convert_bad");
  const LegModel model = GenerateLegModel({});
  const MarkerRecording good = SimulateMarkers(model, NoiseFreeMotion(MotionKind::kWalking, model));
  WriteTrc(dir / "good.trc", good);
  MarkerRecording other({"A", "B", "C"}, 100, 3, "other.trc");
  for (int f = 0; f < 3; ++f)
    for (int m = 0; m < 3; ++m) other.SetPosition(f, m, Eigen::Vector3d(m, f, 1));
  WriteTrc(dir / "other.trc", other);
  ConvertOptions options;
  options.out_dir = dir / "out";
  const std::string error = ErrorOf([&] { RunConvert({{dir / "good.trc", {}}, {dir / "other.trc", {}}}, options); });
  EXPECT_NE(error.find("match no marker set"), std::string::npos) << error;
  EXPECT_NE(error.find("RTHI"), std::string::npos) << error;
  EXPECT_FALSE(std::filesystem::exists(dir / "out"));
}

TEST(Convert, WritesEveryOutputForSimulatedTrials) {
  const auto dir = TempDir("convert_ok");
  const LegModel model = GenerateLegModel({});
  WriteTrc(dir / "walk.trc", SimulateMarkers(model, NoiseFreeMotion(MotionKind::kWalking, model)));
  WriteTrc(dir / "jack.trc", SimulateMarkers(model, NoiseFreeMotion(MotionKind::kJumpingJack, model)));
  ConvertOptions options;
  options.out_dir = dir / "out";
  const ConvertSummary summary = RunConvert({{dir / "walk.trc", {}}, {dir / "jack.trc", {}}}, options);
  std::printf("%s\n", summary.Table().c_str());
  for (const char* f : {"walk.mot", "walk_markers.csv", "jack.mot", "jack_markers.csv", "walk_model.yaml",
                        "training.csv", "prior.yaml", "prior.samples.csv", "convert.yaml"}) {
    EXPECT_TRUE(std::filesystem::exists(dir / "out" / f)) << f;
  }
  EXPECT_GT(summary.sigma, 0.0);
  EXPECT_GT(summary.num_training_samples, 200);
  // The files say legtrack wrote them: read back for a prior, training.csv and the .mot are taken in
  // our names and signs without a guess, and the recordings say so.
  const TrainingSet again = BuildTrainingSet({dir / "out" / "training.csv", dir / "out" / "walk.mot"}, {});
  ASSERT_EQ(again.num_trials(), 3);  // training.csv's two trials, walk.mot
  for (const RecordingInfo& r : again.recordings) EXPECT_EQ(r.source_model, "legtrack") << r.path;
  EXPECT_EQ(again.recordings[0].path, (dir / "out" / "training.csv").string() + "#trial=0");
  // convert.yaml records the options that shape the angles, the IK's joint terms and widths included.
  const std::string yaml = test::ReadBytes(dir / "out" / "convert.yaml");
  for (const char* key : {"widths_from_static_trial: true", "excluded_markers: []", "joint_targets:", "enabled: false",
                          "estimator: sphere_cylinder", "hip_centre_weight: 0.3"}) {
    EXPECT_NE(yaml.find(key), std::string::npos) << key << "\n" << yaml;
  }
  std::ifstream markers_csv(dir / "out" / "walk_markers.csv");
  std::string header;
  std::getline(markers_csv, header);
  EXPECT_EQ(header.substr(0, 47), "frame,time,flagged,num_markers,rms_error,max_er");
  EXPECT_EQ(header.substr(header.size() - 9), ",rejected");  // the rejected gap-edge samples, by name
}

// Each file is read once. ReadConvertTrials reads the trials, the references and a static trial
// shared by two trials (once: one recording for both), with their SHA-256 (each file opened once: the
// hash is of the bytes parsed); RunConvert on what it read reads none of them again (they are gone
// when it runs) and writes, byte for byte, what RunConvert on the paths writes, the hashes in
// convert.yaml included; ConvertOneTrial likewise.
TEST(Convert, TrialsReadOnceGiveWhatThePathsGive) {
  const auto dir = TempDir("convert_read_once");
  const LegModel model = GenerateLegModel({});
  const Motion walk = NoiseFreeMotion(MotionKind::kWalking, model);
  Motion standing = walk;
  standing.poses.resize(10);
  standing.times.resize(10);
  const auto files = dir / "files";
  std::filesystem::create_directories(files);
  WriteTrc(files / "static.trc", SimulateMarkers(model, standing));
  WriteTrc(files / "walk.trc", SimulateMarkers(model, walk));
  WriteTrc(files / "jack.trc", SimulateMarkers(model, NoiseFreeMotion(MotionKind::kJumpingJack, model)));
  WriteMotionMot(files / "truth.mot", walk);
  const std::vector<ConvertTrial> trials = {{files / "walk.trc", files / "static.trc", files / "truth.mot"},
                                            {files / "jack.trc", files / "static.trc"}};
  ConvertOptions options;
  options.out_dir = dir / "by_path";
  const ConvertSummary by_path = RunConvert(trials, options);
  const ConvertedTrial one_by_path = ConvertOneTrial(trials[0], options);

  const int jack_frames = ReadMarkerRecording(files / "jack.trc").NumFrames();
  const std::vector<std::filesystem::path> read_files = {files / "walk.trc", files / "static.trc", files / "truth.mot",
                                                         files / "jack.trc"};
  test::FileOpenCounter opens(read_files);
  const std::vector<ConvertTrialInput> inputs = ReadConvertTrials(trials, options.read);
  if (opens.ok()) {
    for (const auto& file : read_files) EXPECT_EQ(opens.Opens(file), 1) << file;  // the static one too
  } else {
    ADD_FAILURE() << "inotify unavailable: the count of opens is not checked";
  }
  ASSERT_EQ(inputs.size(), 2u);
  ASSERT_TRUE(inputs[0].static_recording && inputs[0].reference && !inputs[1].reference);
  EXPECT_EQ(inputs[0].static_recording.get(), inputs[1].static_recording.get());  // read once for both
  EXPECT_EQ(inputs[0].static_recording->NumFrames(), 10);
  EXPECT_EQ(inputs[1].recording.NumFrames(), jack_frames);
  // Sha256OfFile: core/hash's own read of the file, checked against a known vector in io_test.
  EXPECT_EQ(inputs[0].sha256, Sha256OfFile(files / "walk.trc"));
  EXPECT_EQ(inputs[1].sha256, Sha256OfFile(files / "jack.trc"));
  EXPECT_EQ(inputs[0].reference_sha256, Sha256OfFile(files / "truth.mot"));
  const std::string static_sha256 = Sha256OfFile(files / "static.trc");
  EXPECT_EQ(inputs[0].static_sha256, static_sha256);
  EXPECT_EQ(inputs[1].static_sha256, static_sha256);
  EXPECT_NE(inputs[0].sha256, inputs[1].sha256);
  std::filesystem::remove_all(files);  // nothing is read from here on
  options.out_dir = dir / "by_input";
  const ConvertSummary by_input = RunConvert(inputs, options);
  // convert.yaml names each trial's static trial and its hash.
  const YAML::Node record = YAML::LoadFile((dir / "by_input" / "convert.yaml").string())["trials"];
  ASSERT_EQ(record.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(record[i]["static_trial"].as<std::string>(), (files / "static.trc").string());
    EXPECT_EQ(record[i]["static_sha256"].as<std::string>(), static_sha256);
    EXPECT_EQ(record[i]["sha256"].as<std::string>(), inputs[i].sha256);
  }
  EXPECT_EQ(record[0]["reference"]["sha256"].as<std::string>(), inputs[0].reference_sha256);
  const ConvertedTrial one_by_input = ConvertOneTrial(inputs[0], options);
  // Byte for byte, but for the IK's speed (convert.yaml's summaries say it).
  const auto without_speed = [](const std::string& text) {
    return std::regex_replace(text, std::regex("[0-9]+ frames/s"), "- frames/s");
  };
  int compared = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir / "by_path")) {
    const auto name = entry.path().filename();
    ASSERT_TRUE(std::filesystem::exists(dir / "by_input" / name)) << name;
    EXPECT_EQ(without_speed(test::ReadBytes(dir / "by_input" / name)), without_speed(test::ReadBytes(entry.path())))
        << name;
    ++compared;
  }
  EXPECT_NE(test::ReadBytes(dir / "by_path" / "convert.yaml").find(" frames/s"), std::string::npos);
  EXPECT_EQ(compared, 11);  // 2 x (.mot, _markers.csv), _vs_reference.csv, static_model.yaml/.ply, training,
                            // prior.yaml, prior.samples.csv, convert.yaml
  ASSERT_EQ(one_by_input.ik.frames.size(), one_by_path.ik.frames.size());
  for (size_t f = 0; f < one_by_path.ik.frames.size(); ++f) {
    EXPECT_TRUE(one_by_input.ik.frames[f].pose.angles == one_by_path.ik.frames[f].pose.angles) << f;
  }
  EXPECT_EQ(one_by_input.reference_model, one_by_path.reference_model);
}

// convert.yaml records every option that changes the results: each set to a value other than its
// default, the run's record parsed back gives the same values (the dynamic IK's and the static
// trial's IK alike).
TEST(Convert, RunRecordGivesBackEveryOptionThatChangesResults) {
  const auto dir = TempDir("convert_record");
  const LegModel model = GenerateLegModel({});
  WriteTrc(dir / "walk.trc", SimulateMarkers(model, NoiseFreeMotion(MotionKind::kWalking, model)));
  ConvertOptions o;
  o.out_dir = dir / "out";
  o.marker_set = "plug_in_gait";
  o.read.trc.up_axis = UpAxis::kZ;
  o.read.trc.allow_short_rows = false;
  o.read.c3d.up_axis = UpAxis::kY;
  ScalingOptions& sc = o.scaling;
  sc.hip_centre = HipCentreMethod::kVirtualMarkers;
  sc.functional.min_frames = 31;
  sc.functional.min_conditioning = 0.02;
  sc.use_virtual_joint_centres = false;
  sc.end_time = 0.5;
  sc.knee_width = 0.11;
  sc.ankle_width = 0.08;
  sc.widths_from_static_trial = false;
  sc.marker_radius = 0.008;
  sc.ankle_axis_from_malleoli = false;
  sc.knee_axis_from_motion = true;
  sc.knee_axis_min_range = 0.6;
  sc.joint_limit_margin = 0.3;
  sc.body_mass = 71.5;
  sc.static_ik.max_iterations = 40;
  sc.static_ik.excluded_markers = {"LTOE"};
  InverseKinematicsOptions& ik = o.ik;
  ik.max_iterations = 45;
  ik.function_tolerance = 2e-7;
  ik.parameter_tolerance = 3e-7;
  ik.gradient_tolerance = 4e-12;
  ik.min_markers_pelvis = 4;
  ik.min_markers_per_segment = 1;
  ik.use_joint_limits = false;
  ik.locked_joints = {"subtalar_angle_r"};
  ik.excluded_markers = {"LPSI"};
  ik.joint_targets.estimator = JointTargetEstimator::kFunctional;
  ik.joint_targets.cylinder_start = CylinderStartAxis::kWorld;
  ik.joint_targets.fit.iterations = 321;
  ik.joint_targets.fit.sphere_smoothing = 0.2;
  ik.joint_targets.fit.cylinder_keep_centre = 0.02;
  ik.joint_targets.fit.cylinder_axis_smoothing = 1.5;
  ik.joint_targets.fit.cylinder_point_smoothing = 0.25;
  ik.joint_targets.fit.sphere_score = 0.03;
  ik.joint_targets.fit.cylinder_score = 0.004;
  ik.joint_targets.fit.max_sphere_weight = 0.9;
  ik.joint_targets.fit.max_cylinder_weight = 0.45;
  ik.joint_targets.fit.min_variability = 2.5;
  ik.joint_targets.hip_centre_weight = 0.25;
  ik.joint_targets.knee_axis_weight = 0.35;
  ik.joint_targets.ankle_centre_weight = 0.05;
  ik.joint_targets.min_knee_rotation_range = 0.4;
  ik.joint_targets.prior_weight = 0.02;
  ik.joint_targets.estimate.min_frames = 32;
  ik.joint_targets.estimate.min_conditioning = 0.03;
  ik.filter.cutoff_hz = 8.0;
  ik.filter.min_run_frames = 14;
  ik.gap_outliers.enabled = false;
  ik.gap_outliers.threshold = 0.04;
  ik.gap_outliers.window_frames = 11;
  o.training.sample_rate = 50.0;
  o.training.joints = {"hip_flexion_r", "knee_angle_r"};
  o.training.locked_range = 2e-6;
  o.sigma_rule = SigmaRule::kSilverman;
  o.kernel_width.leave_one_trial_out_options.max_evaluation_samples = 300;
  o.kernel_width.leave_one_trial_out_options.random_seed = 7;
  o.kernel_width.leave_one_trial_out_options.relative_tolerance = 2e-3;
  o.kernel_width.isolated_ratio_threshold = 2.5;
  o.reference_model = "gait2354";
  o.lumbar = LumbarChoice{false, "the lumbar as chosen"};  // locked: the model's own chain has no extra coordinates
  RunConvert({{dir / "walk.trc", {}}}, o, &model);
  const YAML::Node root = YAML::LoadFile((dir / "out" / "convert.yaml").string())["options"];
  const YAML::Node read = root["read"], s = root["scaling"];
  EXPECT_EQ(root["marker_set"].as<std::string>(), "plug_in_gait");
  EXPECT_EQ(read["trc_up_axis"].as<std::string>(), UpAxisToString(UpAxis::kZ));
  EXPECT_FALSE(read["trc_allow_short_rows"].as<bool>());
  EXPECT_TRUE(read["trc_require_header_frame_count"].as<bool>());
  EXPECT_EQ(read["c3d_up_axis"].as<std::string>(), UpAxisToString(UpAxis::kY));
  EXPECT_EQ(StringToHipCentreMethod(s["hip_centre"].as<std::string>()), sc.hip_centre);
  EXPECT_EQ(s["functional_min_frames"].as<int>(), 31);
  EXPECT_EQ(s["functional_min_conditioning"].as<double>(), 0.02);
  EXPECT_FALSE(s["use_virtual_joint_centres"].as<bool>());
  EXPECT_EQ(s["start_time"].as<double>(), 0.0);
  EXPECT_EQ(s["end_time"].as<double>(), 0.5);
  EXPECT_EQ(s["knee_width"].as<double>(), 0.11);
  EXPECT_EQ(s["ankle_width"].as<double>(), 0.08);
  EXPECT_FALSE(s["widths_from_static_trial"].as<bool>());
  EXPECT_EQ(s["marker_radius"].as<double>(), 0.008);
  EXPECT_FALSE(s["ankle_axis_from_malleoli"].as<bool>());
  EXPECT_TRUE(s["knee_axis_from_motion"].as<bool>());
  EXPECT_EQ(s["knee_axis_min_range"].as<double>(), 0.6);
  EXPECT_EQ(s["joint_limit_margin"].as<double>(), 0.3);
  EXPECT_EQ(s["body_mass"].as<double>(), 71.5);
  EXPECT_EQ(s["static_ik"]["max_iterations"].as<int>(), 40);
  EXPECT_EQ(s["static_ik"]["excluded_markers"].as<std::vector<std::string>>(), sc.static_ik.excluded_markers);
  EXPECT_EQ(s["static_ik"]["filter_cutoff_hz"].as<double>(), 0.0);
  const YAML::Node i = root["ik"], t = i["joint_targets"], g = i["gap_outliers"];
  EXPECT_EQ(i["max_iterations"].as<int>(), 45);
  EXPECT_EQ(i["function_tolerance"].as<double>(), 2e-7);
  EXPECT_EQ(i["parameter_tolerance"].as<double>(), 3e-7);
  EXPECT_EQ(i["gradient_tolerance"].as<double>(), 4e-12);
  EXPECT_EQ(i["min_markers_pelvis"].as<int>(), 4);
  EXPECT_EQ(i["min_markers_per_segment"].as<int>(), 1);
  EXPECT_FALSE(i["use_joint_limits"].as<bool>());
  EXPECT_EQ(i["locked_joints"].as<std::vector<std::string>>(), ik.locked_joints);
  EXPECT_EQ(i["excluded_markers"].as<std::vector<std::string>>(), ik.excluded_markers);
  EXPECT_FALSE(t["enabled"].as<bool>());
  EXPECT_EQ(StringToJointTargetEstimator(t["estimator"].as<std::string>(), "estimator"), JointTargetEstimator::kFunctional);
  EXPECT_EQ(StringToCylinderStartAxis(t["cylinder_start"].as<std::string>()), CylinderStartAxis::kWorld);
  const YAML::Node fit = t["fit"];
  EXPECT_EQ(fit["iterations"].as<int>(), 321);
  EXPECT_EQ(fit["sphere_smoothing"].as<double>(), 0.2);
  EXPECT_EQ(fit["cylinder_keep_centre"].as<double>(), 0.02);
  EXPECT_EQ(fit["cylinder_axis_smoothing"].as<double>(), 1.5);
  EXPECT_EQ(fit["cylinder_point_smoothing"].as<double>(), 0.25);
  EXPECT_EQ(fit["sphere_score"].as<double>(), 0.03);
  EXPECT_EQ(fit["cylinder_score"].as<double>(), 0.004);
  EXPECT_EQ(fit["max_sphere_weight"].as<double>(), 0.9);
  EXPECT_EQ(fit["max_cylinder_weight"].as<double>(), 0.45);
  EXPECT_EQ(fit["min_variability"].as<double>(), 2.5);
  EXPECT_EQ(t["hip_centre_weight"].as<double>(), 0.25);
  EXPECT_EQ(t["knee_axis_weight"].as<double>(), 0.35);
  EXPECT_EQ(t["ankle_centre_weight"].as<double>(), 0.05);
  EXPECT_EQ(t["min_knee_rotation_range"].as<double>(), 0.4);
  EXPECT_EQ(t["prior_weight"].as<double>(), 0.02);
  EXPECT_EQ(t["estimate_min_frames"].as<int>(), 32);
  EXPECT_EQ(t["estimate_min_conditioning"].as<double>(), 0.03);
  EXPECT_EQ(i["filter_cutoff_hz"].as<double>(), 8.0);
  EXPECT_EQ(i["filter_min_run_frames"].as<int>(), 14);
  EXPECT_FALSE(g["enabled"].as<bool>());
  EXPECT_EQ(g["threshold"].as<double>(), 0.04);
  EXPECT_EQ(g["window_frames"].as<int>(), 11);
  EXPECT_EQ(root["training_sample_rate"].as<double>(), 50.0);
  EXPECT_EQ(root["training_joints"].as<std::vector<std::string>>(), o.training.joints);
  EXPECT_EQ(root["training_locked_range"].as<double>(), 2e-6);
  EXPECT_EQ(root["sigma_rule"].as<std::string>(), SigmaRuleToString(SigmaRule::kSilverman));
  const YAML::Node k = root["kernel_width"];
  EXPECT_FALSE(k["leave_one_trial_out"].as<bool>());
  EXPECT_EQ(k["max_evaluation_samples"].as<int>(), 300);
  EXPECT_EQ(k["random_seed"].as<int>(), 7);
  EXPECT_EQ(k["relative_tolerance"].as<double>(), 2e-3);
  EXPECT_EQ(k["isolated_ratio_threshold"].as<double>(), 2.5);
  EXPECT_TRUE(root["write_prior"].as<bool>());
  EXPECT_EQ(root["reference_model"].as<std::string>(), "gait2354");
  EXPECT_EQ(root["model"].as<std::string>(), model.name());
  EXPECT_EQ(root["ik_kinematics"].as<std::string>(), "leg model twist chain");
  EXPECT_FALSE(root["osim"]);  // no .osim chain given
  EXPECT_FALSE(root["lumbar"]["free"].as<bool>());
  EXPECT_EQ(root["lumbar"]["reason"].as<std::string>(), "the lumbar as chosen");
}

// Markers excluded from the fit (InverseKinematicsOptions::excluded_markers) are reported apart: one
// pelvis marker moved 2 cm off its model place in every frame and excluded, the fitted markers still
// meet the model exactly (noise-free, the generating model), so the fit's RMS and max are ~0 and the
// 2 cm shows only in the excluded markers' figures, in the summary, the table and the CSV.
TEST(Convert, ExcludedMarkersAreReportedApartFromTheFit) {
  const auto dir = TempDir("convert_excluded");
  const LegModel model = GenerateLegModel({});
  MarkerRecording rec = SimulateMarkers(model, NoiseFreeMotion(MotionKind::kWalking, model), "walk.trc");
  test::ShiftMarker(&rec, "LPSI", Eigen::Vector3d(0.0, 0.0, 0.02));
  WriteTrc(dir / "walk.trc", rec);
  ConvertOptions options;
  options.out_dir = dir / "out";
  options.write_prior = false;
  options.ik.filter.cutoff_hz = 0.0;
  options.marker_set = "plug_in_gait";
  options.ik.excluded_markers = {"LPSI"};
  const ConvertSummary summary = RunConvert({{dir / "walk.trc", {}}}, options, &model);
  const IkSummary& ik = summary.trials[0].ik;
  std::printf("%s\n%s\n", ik.BriefReport().c_str(), summary.Table().c_str());
  EXPECT_EQ(ik.num_flagged, 0);
  EXPECT_EQ(ik.num_excluded_markers, 1);
  EXPECT_LT(ik.mean_rms_error, 1e-5);  // the fit: the fitted markers only
  EXPECT_LT(ik.max_error, 1e-5);
  EXPECT_NEAR(ik.excluded_mean_rms_error, 0.02, 1e-5);
  EXPECT_NEAR(ik.excluded_max_error, 0.02, 1e-5);
  EXPECT_EQ(ik.excluded_max_error_marker.rfind("LPSI @ t=", 0), 0u) << ik.excluded_max_error_marker;
  EXPECT_NE(ik.BriefReport().find("1 excluded (not fitted) marker: RMS mean 20.00 mm, max 20.00 mm (LPSI"),
            std::string::npos)
      << ik.BriefReport();
  EXPECT_NE(summary.Table().find("excl max"), std::string::npos);
  // The CSV: the fit's columns, the excluded markers' columns, LPSI's own column named as excluded.
  std::ifstream csv(dir / "out" / "walk_markers.csv");
  std::string line;
  std::getline(csv, line);
  const std::vector<std::string> header = SplitTrimmed(line, ',');
  ASSERT_GE(header.size(), 8u);
  EXPECT_EQ(header[4], "rms_error");
  EXPECT_EQ(header[6], "excluded_rms_error");
  EXPECT_EQ(header[7], "excluded_max_error");
  const auto column = [&](const std::string& name) { return std::find(header.begin(), header.end(), name) - header.begin(); };
  const size_t lpsi_column = column("LPSI_excluded_error");
  ASSERT_LT(lpsi_column, header.size()) << line;
  EXPECT_EQ(static_cast<size_t>(column("LPSI_error")), header.size());
  ASSERT_LT(static_cast<size_t>(column("RPSI_error")), header.size()) << line;
  int rows = 0;
  while (std::getline(csv, line)) {
    const std::vector<std::string> f = SplitTrimmed(line, ',');
    ASSERT_EQ(f.size(), header.size()) << line;
    EXPECT_LT(std::stod(f[4]), 1e-5) << line;
    EXPECT_LT(std::stod(f[5]), 1e-5) << line;
    EXPECT_NEAR(std::stod(f[6]), 0.02, 1e-5) << line;
    EXPECT_NEAR(std::stod(f[7]), 0.02, 1e-5) << line;
    EXPECT_NEAR(std::stod(f[lpsi_column]), 0.02, 1e-5) << line;
    ++rows;
  }
  EXPECT_EQ(rows, rec.NumFrames());
}

// ---- --reference: the comparison written by RunConvert ------------------------------------------

// The rows of a <stem>_vs_reference.csv.
std::vector<JointComparison> ReadComparisonCsv(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "joint,num_rows,rmse,rmse_offset_removed,offset,max_abs_difference");
  std::vector<JointComparison> rows;
  while (std::getline(in, line)) {
    const std::vector<std::string> f = SplitTrimmed(line, ',');
    if (f.size() != 6) {
      ADD_FAILURE() << path << ": " << line;
      continue;
    }
    JointComparison c;
    c.joint = f[0];
    c.num_samples = std::stoi(f[1]);
    c.rmse = std::stod(f[2]);
    c.rmse_offset_removed = std::stod(f[3]);
    c.offset = std::stod(f[4]);
    c.max_abs_difference = std::stod(f[5]);
    rows.push_back(c);
  }
  return rows;
}

void ExpectSameComparison(const std::vector<JointComparison>& a, const std::vector<JointComparison>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].joint, b[i].joint);
    EXPECT_EQ(a[i].num_samples, b[i].num_samples) << a[i].joint;
    EXPECT_EQ(a[i].rmse, b[i].rmse) << a[i].joint;  // the CSV's numbers read back exactly
    EXPECT_EQ(a[i].rmse_offset_removed, b[i].rmse_offset_removed) << a[i].joint;
    EXPECT_EQ(a[i].offset, b[i].offset) << a[i].joint;
    EXPECT_EQ(a[i].max_abs_difference, b[i].max_abs_difference) << a[i].joint;
  }
}

// legtrack-convert --reference on the OpenSim subject01 walk: the table and the CSV hold the figures
// ConvertReal.Subject01WalkAgainstOpenSimGait2354Reference computes (same options), the gait2354
// knee sign found by itself.
TEST(ConvertReal, ReferenceComparisonOfSubject01MatchesCompareWithStorage) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  const auto dir = mocap / "opensim_subject01_walk";
  const auto out = TempDir("convert_reference");
  const auto reference = dir / "reference_ik/gait2354_OutputReference_subject01_walk1_ik.mot";
  ConvertOptions options;
  options.ik.locked_joints = {"subtalar_angle_r", "subtalar_angle_l"};
  options.scaling.knee_axis_from_motion = true;
  options.write_prior = false;
  options.out_dir = out / "out";
  const ConvertSummary summary =
      RunConvert({{dir / "subject01_walk1.trc", dir / "subject01_static.trc", reference}}, options);
  std::printf("%s\n", summary.Table().c_str());
  // The existing comparison, computed the way the tier (b) test does.
  const ConvertedTrial c = Convert(dir / "subject01_walk1.trc", dir / "subject01_static.trc", options);
  const auto expected =
      CompareWithStorage(c.ik, ReadOpenSimStorage(reference), /*knee_flexion_negative=*/true, 0.4, 1.6);
  ASSERT_EQ(summary.trials.size(), 1u);
  const ConvertTrialSummary& t = summary.trials[0];
  EXPECT_EQ(t.reference, reference.filename().string());
  // auto: the median knee angle is negative, and the label says so rather than naming a model.
  EXPECT_EQ(t.reference_model.rfind("auto: negative in flexion, median knee angle -", 0), 0u) << t.reference_model;
  ExpectSameComparison(t.reference_comparison, expected);
  ExpectSameComparison(ReadComparisonCsv(out / "out" / "subject01_walk1_vs_reference.csv"), expected);
  ExpectTierB(t.reference_comparison, "subject01_walk1 via --reference");
  // Every joint of the reference (subtalar locked in both), each over all 73 rows; max >= rmse.
  ASSERT_EQ(t.reference_comparison.size(), 12u);
  for (const JointComparison& j : t.reference_comparison) {
    EXPECT_EQ(j.num_samples, 73) << j.joint;
    EXPECT_GE(j.max_abs_difference, j.rmse) << j.joint;
  }
  // The terminal table names the reference and prints the figures in degrees.
  const std::string table = summary.Table();
  EXPECT_NE(table.find("subject01_walk1.trc vs " + reference.filename().string() +
                       " (knee sign auto: negative in flexion, median knee angle -"),
            std::string::npos)
      << table;
  const JointComparison* knee = Find(expected, "knee_angle_r");
  char knee_row[128];
  std::snprintf(knee_row, sizeof(knee_row), "%9.2f%13.2f%9.2f%9.2f", knee->rmse / kDeg,
                knee->rmse_offset_removed / kDeg, knee->offset / kDeg, knee->max_abs_difference / kDeg);
  const std::string knee_line = "knee_angle_r" + std::string(20 - 12, ' ') + "     73" + knee_row;
  EXPECT_NE(table.find(knee_line), std::string::npos) << table;
  // The library alone draws no pictures (ConvertOptions::chart_png empty); convert.yaml records the reference.
  EXPECT_FALSE(std::filesystem::exists(out / "out" / "subject01_walk1_angles.png"));
  const std::string yaml = test::ReadBytes(out / "out" / "convert.yaml");
  EXPECT_EQ(YAML::Load(yaml)["trials"][0]["reference"]["knee_sign_of"].as<std::string>(), t.reference_model);
  // It records the SHA-256 of the trial, its static trial and its reference: those SOURCES.md lists
  // ("sha256 (first 16 hex)", computed where the files were fetched), whole as Sha256OfFile gives them.
  const YAML::Node record = YAML::Load(yaml)["trials"][0];
  EXPECT_EQ(record["sha256"].as<std::string>().substr(0, 16), "b7ff1d0fee39a6b0");
  EXPECT_EQ(record["sha256"].as<std::string>(), Sha256OfFile(dir / "subject01_walk1.trc"));
  EXPECT_EQ(record["static_trial"].as<std::string>(), (dir / "subject01_static.trc").string());
  EXPECT_EQ(record["static_sha256"].as<std::string>().substr(0, 16), "8e55e20f0f468df9");
  EXPECT_EQ(record["static_sha256"].as<std::string>(), Sha256OfFile(dir / "subject01_static.trc"));
  EXPECT_EQ(record["reference"]["sha256"].as<std::string>().substr(0, 16), "00eeb2e669b9a054");
  EXPECT_EQ(record["reference"]["sha256"].as<std::string>(), Sha256OfFile(reference));
}

// A simulated trial against its own truth, written in our signs and in gait2354's (knee negated,
// radians): the knee sign is found either way and the comparison is exact (noise-free markers).
TEST(Convert, ReferenceOfASimulatedTrialInEitherKneeSignMatchesTheTruth) {
  const auto dir = TempDir("convert_reference_sim");
  const LegModel model = GenerateLegModel({});
  const Motion motion = NoiseFreeMotion(MotionKind::kWalking, model);
  WriteTrc(dir / "walk.trc", SimulateMarkers(model, motion));
  WriteMotionMot(dir / "truth.mot", motion);  // degrees, our signs
  std::vector<std::string> labels = {"time"};
  for (const auto& name : kJointNames) labels.emplace_back(name);
  std::vector<std::vector<double>> rows;
  for (size_t f = 0; f < motion.NumFrames(); ++f) {
    std::vector<double> row = {motion.times[f]};
    for (int j = 0; j < kNumJoints; ++j) {
      const bool knee = j == kKneeAngleR || j == kKneeAngleL;
      row.push_back((knee ? -1.0 : 1.0) * motion.poses[f].angles[j]);
    }
    rows.push_back(row);
  }
  WriteOpenSimMotion(dir / "truth_gait2354.mot", "Coordinates", labels, rows, /*in_degrees=*/false);
  for (const char* file : {"truth.mot", "truth_gait2354.mot"}) {
    ConvertOptions options;
    options.out_dir = dir / (std::string("out_") + file);
    options.write_prior = false;
    options.ik.filter.cutoff_hz = 0.0;
    options.marker_set = "plug_in_gait";
    // IK on the generating model itself: the angles are then exact (InverseKinematics.Recovers...).
    const ConvertSummary summary = RunConvert({{dir / "walk.trc", {}, dir / file}}, options, &model);
    const ConvertTrialSummary& t = summary.trials[0];
    // truth.mot's header says legtrack wrote it; the other is guessed from its knee angles.
    if (std::string(file) == "truth.mot") {
      EXPECT_EQ(t.reference_model, "legtrack");
    } else {
      EXPECT_EQ(t.reference_model.rfind("auto: negative in flexion, median knee angle -", 0), 0u) << t.reference_model;
    }
    ASSERT_EQ(t.reference_comparison.size(), 12u);
    for (const JointComparison& j : t.reference_comparison) {
      EXPECT_EQ(j.num_samples, static_cast<int>(motion.NumFrames())) << file << " " << j.joint;
      EXPECT_LT(j.max_abs_difference, 0.1 * kDeg) << file << " " << j.joint;
    }
  }
  // Named explicitly, the wrong sign shows: the knee differs by twice its flexion.
  ConvertOptions wrong;
  wrong.out_dir = dir / "out_wrong";
  wrong.write_prior = false;
  wrong.ik.filter.cutoff_hz = 0.0;
  wrong.reference_model = "rajagopal";
  wrong.marker_set = "plug_in_gait";
  const ConvertSummary summary = RunConvert({{dir / "walk.trc", {}, dir / "truth_gait2354.mot"}}, wrong, &model);
  EXPECT_GT(Find(summary.trials[0].reference_comparison, "knee_angle_r")->rmse, 20 * kDeg);
}

// Bad references: a clear InputError naming the file and what to do, nothing written.

}  // namespace
}  // namespace legtrack
