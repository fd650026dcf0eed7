// The capture options structs' Validate: an InputError naming the field, its value and the rule, in
// one format ("<struct>.<field> = <value>: <rule>"), the struct named as in convert.yaml.
#include <gtest/gtest.h>

#include <limits>
#include <string>

#include "capture/convert.h"
#include "capture/functional_joint.h"
#include "capture/inverse_kinematics.h"
#include "capture/joint_fit.h"
#include "capture/marker_filter.h"
#include "capture/marker_outliers.h"
#include "capture/osim_model.h"
#include "capture/scaling.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

using test::ErrorOf;

template <typename Options>
std::string ErrorOfValidate(const Options& options) {
  return ErrorOf([&] { options.Validate(); });
}

TEST(CaptureOptions, DefaultsValidate) {
  EXPECT_EQ(ErrorOfValidate(ScalingOptions{}), "(no error)");
  EXPECT_EQ(ErrorOfValidate(InverseKinematicsOptions{}), "(no error)");
  EXPECT_EQ(ErrorOfValidate(FunctionalJointTargetOptions{}), "(no error)");
  EXPECT_EQ(ErrorOfValidate(SphereCylinderFitOptions{}), "(no error)");
  EXPECT_EQ(ErrorOfValidate(FunctionalJointOptions{}), "(no error)");
  EXPECT_EQ(ErrorOfValidate(MarkerFilterOptions{}), "(no error)");
  EXPECT_EQ(ErrorOfValidate(GapOutlierOptions{}), "(no error)");
  EXPECT_EQ(ErrorOfValidate(OsimReadOptions{}), "(no error)");
  ConvertOptions convert;
  convert.out_dir = "out";
  EXPECT_EQ(ErrorOfValidate(convert), "(no error)");
}

TEST(CaptureOptions, ValidateNamesTheFieldItsValueAndTheRule) {
  ScalingOptions scaling;
  scaling.knee_width = 0.5;
  EXPECT_EQ(ErrorOfValidate(scaling), "scaling.knee_width = 0.5: must be in (0, 0.3] m");
  scaling = {};
  scaling.end_time = std::numeric_limits<double>::infinity();
  EXPECT_EQ(ErrorOfValidate(scaling), "scaling.end_time = inf: must be finite");
  InverseKinematicsOptions ik;
  ik.max_iterations = 0;
  EXPECT_EQ(ErrorOfValidate(ik), "ik.max_iterations = 0: must be >= 1");
  ik = {};
  ik.locked_joints = {"knee"};
  EXPECT_EQ(ErrorOfValidate(ik), "ik.locked_joints = 'knee': unknown joint");
  FunctionalJointTargetOptions targets;
  targets.knee_axis_weight = -1;
  EXPECT_EQ(ErrorOfValidate(targets), "ik.joint_targets.knee_axis_weight = -1: must be a finite number >= 0");
  SphereCylinderFitOptions fit;
  fit.cylinder_score = 0;
  EXPECT_EQ(ErrorOfValidate(fit), "joint_fit.cylinder_score = 0: must be a finite number > 0");
  FunctionalJointOptions functional;
  functional.min_frames = 2;
  EXPECT_EQ(ErrorOfValidate(functional), "functional_joint.min_frames = 2: must be >= 3");
  MarkerFilterOptions filter;
  filter.cutoff_hz = -1;
  EXPECT_EQ(ErrorOfValidate(filter), "filter.cutoff_hz = -1: must be a finite number >= 0 (0 = off)");
  GapOutlierOptions gaps;
  gaps.window_frames = 1;
  EXPECT_EQ(ErrorOfValidate(gaps), "ik.gap_outliers.window_frames = 1: must be >= 3");
  OsimReadOptions osim;
  osim.fit_step = 0;
  EXPECT_EQ(ErrorOfValidate(osim), "osim.fit_step = 0: must be in (0, 5 deg]");
  osim = {};
  osim.joints[0].sign = 2;
  EXPECT_EQ(ErrorOfValidate(osim), "osim.joints['" + osim.joints[0].joint + "'].sign = 2: must be -1, 0 or +1");
}

// ConvertOptions: its own fields, then its sections' messages unchanged.
TEST(CaptureOptions, ConvertValidateNamesTheFieldItsValueAndTheRule) {
  ConvertOptions convert;
  EXPECT_EQ(ErrorOfValidate(convert).rfind("convert.out_dir = \"\": an output folder is required. ", 0), 0u);
  convert.out_dir = "out";
  convert.reference_model = "gait9999";
  const std::string reference = ErrorOfValidate(convert);
  EXPECT_EQ(reference.rfind("convert.reference_model = 'gait9999': unknown knee-sign model of the references "
                            "(--reference-model). Known: auto, gait2354",
                            0),
            0u)
      << reference;
  convert.reference_model = "auto";
  convert.sigma_rule = SigmaRule::kFixed;
  EXPECT_EQ(ErrorOfValidate(convert),
            "convert.sigma_rule = fixed: a fixed sigma is not offered here. Use legtrack-prior build --sigma-rule fixed "
            "on training.csv");
  convert.sigma_rule = SigmaRule::kMaxNearestNeighbor;
  convert.added_set_markers = {"C7", " "};
  EXPECT_EQ(ErrorOfValidate(convert), "convert.added_set_markers = ' ': a marker name is empty");
  convert.added_set_markers.clear();
  convert.scaling.knee_width = 0.5;
  EXPECT_EQ(ErrorOfValidate(convert), "scaling.knee_width = 0.5: must be in (0, 0.3] m");
}

}  // namespace
}  // namespace legtrack
