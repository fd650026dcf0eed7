// Marker sets (the shipped ones, matching a recording's names, errors) and the marker low-pass filter.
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
#include "tests/capture/simulated_trials.h"
#include "tests/cli_help.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

using test::ErrorOf;

// ---- Marker sets ---------------------------------------------------------------------------------

TEST(MarkerSet, EveryShippedSetParsesAndRoundTrips) {
  const std::vector<std::string> names = BuiltinMarkerSetNames();
  ASSERT_GE(names.size(), 6u);
  for (const std::string& name : names) {
    const MarkerSet set = BuiltinMarkerSet(name);
    EXPECT_EQ(set.name, name);
    const MarkerSet again = ParseMarkerSet(MarkerSetToYaml(set), "roundtrip");
    ASSERT_EQ(again.markers.size(), set.markers.size()) << name;
    for (size_t i = 0; i < set.markers.size(); ++i) {
      EXPECT_EQ(again.markers[i].name, set.markers[i].name);
      EXPECT_EQ(again.markers[i].segment, set.markers[i].segment);
      EXPECT_EQ(again.markers[i].weight, set.markers[i].weight);
      EXPECT_EQ(again.markers[i].static_only, set.markers[i].static_only);
      EXPECT_EQ(again.markers[i].tracking, set.markers[i].tracking);
    }
    EXPECT_EQ(again.landmarks, set.landmarks);
  }
}

TEST(MarkerSet, UnknownSegmentIsAnErrorWithFileLineAndColumn) {
  const std::string text =
      "format: legtrack_marker_set\nversion: 1\nname: bad\nlandmarks: {r_asis: A, l_asis: B, sacrum: C}\n"
      "markers:\n  - {name: A, segment: pelvis}\n  - {name: B, segment: pelvis}\n  - {name: C, segment: femur_r}\n";
  const std::string error = ErrorOf([&] { ParseMarkerSet(text, "bad_set.yaml"); });
  EXPECT_NE(error.find("bad_set.yaml:8:"), std::string::npos) << error;
  EXPECT_NE(error.find("femur_r"), std::string::npos) << error;
  EXPECT_NE(error.find("thigh_r"), std::string::npos) << error;  // the hint lists the known segments
}

// Another kind of legtrack file given as a marker set says what it is, not "missing key 'format'. Add it".
TEST(MarkerSet, CalibrationTargetFileIsNamedAsSuch) {
  const std::string error =
      ErrorOf([&] { ParseMarkerSet("family: tag36h11\ntags: []\n", "lab/cube.yaml"); });
  EXPECT_NE(error.find("lab/cube.yaml"), std::string::npos) << error;
  EXPECT_NE(error.find("this is a calibration target file"), std::string::npos) << error;
  EXPECT_NE(error.find("not a marker set file"), std::string::npos) << error;
  EXPECT_EQ(error.find("Add it"), std::string::npos) << error;
}

TEST(MarkerSet, AliasesMatchAndCaseIsIgnored) {
  const MarkerSet set = BuiltinMarkerSet("plug_in_gait");
  std::vector<std::string> names;
  for (const auto& e : set.markers) names.push_back(e.name);
  names[0] = "R.ASIS";  // alias of RASI
  names[1] = "lasi";    // case
  MarkerRecording rec(names, 100, 1);
  for (int m = 0; m < rec.NumMarkers(); ++m) rec.SetPosition(0, m, Eigen::Vector3d(m, 0, 1));
  const MarkerSetMatch match = MatchMarkerSet(set, rec, TrialKind::kDynamic);
  EXPECT_TRUE(match.complete());
  EXPECT_EQ(match.recording_index[0], 0);
  EXPECT_EQ(match.recording_index[1], 1);
}

TEST(MarkerSet, RecordingOfAnotherSetListsTheMissingMarkersPerSet) {
  const LegModel model = GenerateLegModel({});
  MarkerRecording rec({"RASI", "LASI", "Foo"}, 100, 1, "other.trc");
  const std::string error = ErrorOf([&] { SelectMarkerSet(BuiltinMarkerSets(), rec, TrialKind::kDynamic); });
  EXPECT_NE(error.find("other.trc"), std::string::npos) << error;
  EXPECT_NE(error.find("gait2354 lacks"), std::string::npos) << error;
  EXPECT_NE(error.find("plug_in_gait lacks"), std::string::npos) << error;
  EXPECT_NE(error.find("RTHI"), std::string::npos) << error;
}

// ---- Filter --------------------------------------------------------------------------------------

TEST(MarkerFilter, PassesSlowMotionAndRemovesFastNoiseWithoutLag) {
  MarkerRecording rec({"M"}, 100, 400);
  for (int f = 0; f < 400; ++f) {
    const double t = f / 100.0;
    rec.SetTime(f, t);
    rec.SetPosition(f, 0, Eigen::Vector3d(std::sin(2 * M_PI * 1.0 * t) + 0.1 * std::sin(2 * M_PI * 30 * t), 0, 1));
  }
  const MarkerRecording out = LowPassFilterMarkers(rec, MarkerFilterOptions{});
  double max_dev = 0;
  for (int f = 50; f < 350; ++f) max_dev = std::max(max_dev, std::abs(out.Position(f, 0).x() - std::sin(2 * M_PI * f / 100.0)));
  EXPECT_LT(max_dev, 0.01);  // 1 Hz kept without phase lag, 30 Hz removed
}

}  // namespace
}  // namespace legtrack
