// The convert command's declared options: one list serves convert.yaml's `options`, a YAML
// configuration and legtrack-convert's flags; the request's checks come before any file is read.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "capture/convert_command.h"
#include "core/atomic_file.h"
#include "core/option_cli.h"
#include "core/option_yaml.h"
#include "core/yaml_io.h"
#include "tests/option_flags.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

using test::ErrorOf;
using test::TempDir;

std::string OptionsYaml(const ConvertOptions& options) {
  YAML::Emitter out;
  out << YAML::BeginMap;
  EmitOptions(out, options);
  out << YAML::EndMap;
  return out.c_str();
}

// A command line parsed as legtrack-convert's main parses it.
ConvertRequest FromArgs(std::vector<std::string> args) { return test::ParseOptionFlags<ConvertRequest>(std::move(args)); }

// Every declared option written and read back gives the same options, under convert.yaml's keys.
TEST(ConvertCommand, OptionsReadBackFromTheirYamlAsWritten) {
  ConvertOptions o;
  o.marker_set = "plug_in_gait";
  o.ik_setup = "setup.xml";
  o.read.trc.up_axis = UpAxis::kZ;
  o.read.c3d.up_axis = UpAxis::kY;
  o.scaling.hip_centre = HipCentreMethod::kFunctional;
  o.scaling.functional.min_frames = 31;
  o.scaling.widths_from_static_trial = false;
  o.scaling.static_ik.max_iterations = 40;
  o.ik.joint_targets.estimator = JointTargetEstimator::kFunctional;
  o.ik.joint_targets.fit.iterations = 321;
  o.ik.joint_targets.estimate.min_conditioning = 0.03;
  o.ik.filter.cutoff_hz = 8.0;
  o.ik.gap_outliers.window_frames = 11;
  o.ik.locked_joints = {"subtalar_angle_r"};
  o.training.sample_rate = 50.0;
  o.training.joints = {"knee_angle_r"};
  o.sigma_rule = SigmaRule::kSilverman;
  o.kernel_width.leave_one_trial_out_options.random_seed = 7;
  o.write_prior = false;
  o.reference_model = "gait2354";
  o.added_set_markers = {"C7"};
  const std::string text = OptionsYaml(o);
  ConvertOptions back;
  ReadOptions(YamlFile::Parse(text, "convert.yaml").RootMap(), &back);
  EXPECT_EQ(OptionsYaml(back), text);
  EXPECT_EQ(back.scaling.functional.min_frames, 31);
  EXPECT_EQ(back.ik.joint_targets.estimate.min_conditioning, 0.03);
  EXPECT_EQ(back.ik.locked_joints, o.ik.locked_joints);
  const YAML::Node root = YAML::Load(text);
  EXPECT_EQ(root["scaling"]["functional_min_frames"].as<int>(), 31);
  EXPECT_EQ(root["scaling"]["static_ik"]["max_iterations"].as<int>(), 40);
  EXPECT_EQ(root["ik"]["filter_cutoff_hz"].as<double>(), 8.0);
  EXPECT_EQ(root["ik"]["joint_targets"]["estimate_min_conditioning"].as<double>(), 0.03);
  EXPECT_EQ(root["training_sample_rate"].as<double>(), 50.0);
  EXPECT_EQ(root["kernel_width"]["random_seed"].as<int>(), 7);
  // No marker set named: "auto", read back as none.
  EXPECT_EQ(YAML::Load(OptionsYaml(ConvertOptions{}))["marker_set"].as<std::string>(), "auto");
  ReadOptions(YamlFile::Parse("marker_set: auto\n", "c.yaml").RootMap(), &back);
  EXPECT_EQ(back.marker_set, "");
}

// legtrack-convert's flags set the fields they always set, the few that set several fields or
// invert one included.
TEST(ConvertCommand, FlagsSetTheOptionsTheyName) {
  const ConvertRequest r = FromArgs(
      {"--out", "o", "--model", "m.osim", "--osim-reading", "nimble", "--addbio-ik", "--lock-lumbar", "--no-pictures",
       "--marker-set", "plug_in_gait", "--ik-setup", "s.xml", "--hip-centre", "functional", "--knee-width", "0.11",
       "--ankle-width", "0.08", "--ignore-measured-widths", "--functional-knee-axis", "--lock",
       "subtalar_angle_r,subtalar_angle_l", "--joint-targets", "functional", "--cutoff", "10", "--rate", "50",
       "--no-prior", "--reference-model", "hamner"});
  EXPECT_EQ(r.options.out_dir, "o");
  EXPECT_EQ(r.model, "m.osim");
  EXPECT_EQ(r.osim_reading, OsimFunctionReading::kNimble);
  EXPECT_TRUE(r.addbio_ik);
  EXPECT_TRUE(r.lock_lumbar);
  EXPECT_FALSE(r.free_lumbar);
  EXPECT_FALSE(r.pictures);
  const ConvertOptions& o = r.options;
  EXPECT_EQ(o.marker_set, "plug_in_gait");
  EXPECT_EQ(o.ik_setup, "s.xml");
  EXPECT_EQ(o.scaling.hip_centre, HipCentreMethod::kFunctional);
  EXPECT_EQ(o.scaling.knee_width, 0.11);
  EXPECT_EQ(o.scaling.ankle_width, 0.08);
  EXPECT_FALSE(o.scaling.widths_from_static_trial);
  EXPECT_TRUE(o.scaling.knee_axis_from_motion);
  EXPECT_EQ(o.ik.locked_joints, (std::vector<std::string>{"subtalar_angle_r", "subtalar_angle_l"}));
  EXPECT_EQ(o.ik.joint_targets.estimator, JointTargetEstimator::kFunctional);
  EXPECT_EQ(o.ik.filter.cutoff_hz, 10.0);
  EXPECT_EQ(o.scaling.static_ik.filter.cutoff_hz, 0.0);  // the static trial's IK has no flags
  EXPECT_EQ(o.training.sample_rate, 50.0);
  EXPECT_FALSE(o.write_prior);
  EXPECT_EQ(o.reference_model, "hamner");
  // None given: the defaults.
  const ConvertRequest d = FromArgs({});
  EXPECT_TRUE(d.pictures);
  EXPECT_TRUE(d.options.write_prior);
  EXPECT_TRUE(d.options.scaling.widths_from_static_trial);
  EXPECT_EQ(d.options.marker_set, "");
  // A bad value is named by its flag.
  const std::string error = ErrorOf([] { FromArgs({"--hip-centre", "guess"}); });
  EXPECT_NE(error.find("--hip-centre"), std::string::npos) << error;
  EXPECT_NE(error.find("'guess'"), std::string::npos) << error;
}

// A YAML configuration sets what the flags set and more; flags given as well override it.
TEST(ConvertCommand, ConfigFileSetsTheOptionsAndFlagsOverrideIt) {
  const auto dir = TempDir("convert_command_config");
  const std::filesystem::path config = dir / "convert_options.yaml";
  WriteFileAtomically(config,
                      "addbio_ik: true\n"
                      "options:\n"
                      "  scaling: {knee_width: 0.12, body_mass: 80}\n"
                      "  ik: {filter_cutoff_hz: 9, gap_outliers: {threshold: 0.04}}\n");
  const ConvertRequest r = FromArgs({"--config", config.string(), "--cutoff", "12"});
  EXPECT_TRUE(r.addbio_ik);
  EXPECT_EQ(r.options.scaling.knee_width, 0.12);
  EXPECT_EQ(r.options.scaling.body_mass, 80.0);
  EXPECT_EQ(r.options.ik.gap_outliers.threshold, 0.04);
  EXPECT_EQ(r.options.ik.filter.cutoff_hz, 12.0);
}

// The request's combinations are refused before anything is read (no file named exists) and
// nothing is written.
TEST(ConvertCommand, BadCombinationsAreRefusedBeforeAnyFileIsRead) {
  const auto dir = TempDir("convert_command_checks");
  ConvertRequest base;
  base.options.out_dir = dir / "out";
  base.trials = {dir / "walk.trc", dir / "run.trc"};
  const auto error_of = [&](const std::function<void(ConvertRequest*)>& change) {
    ConvertRequest r = base;
    change(&r);
    return ErrorOf([&] { RunConvertRequest(r); });
  };
  EXPECT_NE(error_of([](ConvertRequest* r) { r->lock_lumbar = true; }).find("--lock-lumbar requires --addbio-ik"),
            std::string::npos);
  EXPECT_NE(error_of([](ConvertRequest* r) {
              r->addbio_ik = r->lock_lumbar = r->free_lumbar = true;
            }).find("--lock-lumbar excludes --free-lumbar"),
            std::string::npos);
  EXPECT_NE(error_of([](ConvertRequest* r) { r->options.out_dir.clear(); }).find("--out: an output folder is required"),
            std::string::npos);
  EXPECT_NE(error_of([](ConvertRequest* r) { r->trials.clear(); }).find("command line: no trial given"), std::string::npos);
  EXPECT_NE(error_of([&](ConvertRequest* r) {
              r->static_trials = {dir / "a.trc", dir / "b.trc", dir / "c.trc"};
            }).find("--static: given 3 times for 2 trials"),
            std::string::npos);
  EXPECT_NE(error_of([&](ConvertRequest* r) { r->references = {dir / "a.mot"}; }).find("--reference: given 1 time for 2 trials"),
            std::string::npos);
  EXPECT_NE(error_of([](ConvertRequest* r) { r->free_lumbar = true; }).find("--free-lumbar: needs an .osim model"),
            std::string::npos);
  EXPECT_NE(error_of([&](ConvertRequest* r) {
              r->addbio_ik = true;
              r->model = dir / "model.yaml";
            }).find("--addbio-ik: needs an .osim model"),
            std::string::npos);
  EXPECT_NE(error_of([](ConvertRequest* r) { r->osim_reading = OsimFunctionReading::kNimble; })
                .find("--osim-reading: applies to an .osim model only"),
            std::string::npos);
  EXPECT_NE(error_of([](ConvertRequest* r) { r->options.scaling.knee_width = 2; }).find("scaling.knee_width"),
            std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(dir / "out"));
}

}  // namespace
}  // namespace legtrack
