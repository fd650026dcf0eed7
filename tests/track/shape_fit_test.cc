// The shape fit from the images (track/shape_fit.h) on a small session rendered in memory (the `small`
// preset's coarse subject walking, 4 cameras at 640x480, clean images; frames 0, 8 and 16): from a
// start model whose lengths are 6% long and girths 7% thin (what the generated model of another height
// is), the fitted lengths and girths against the truth's, and the fitted model's silhouette against the
// truth's in every camera at the first frame; from the truth model itself, the shape stays put; bad
// input refused.
#include "track/shape_fit.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>

#include "core/option_yaml.h"
#include "core/yaml_io.h"
#include "model/kinematics.h"
#include "model/shaped_model.h"
#include "sim/session_simulator.h"
#include "tests/test_util.h"
#include "tests/track/silhouette_iou.h"

namespace legtrack {
namespace {

struct Session {
  // Frames 0, spacing, 2 spacing, ... (`frames` of them).
  Session(int frames, int spacing) : scenario(Scenario((frames - 1) * spacing + 1)), scene(scenario) {
    const int cameras = static_cast<int>(scene.rig().cameras.size());
    images.assign(frames, std::vector<ImageU8>(cameras));
    auto workspace = scene.NewWorkspace();
    RenderedView view;
    DisturbanceReport report;
    const Motion motion = scene.TruthMotion();
    for (int f = 0; f < frames; ++f) {
      for (int c = 0; c < cameras; ++c) {
        scene.RenderView(c, f * spacing, workspace.get(), &view, &images[f][c], &report);
      }
      truth.poses.push_back(motion.poses[f * spacing]);
    }
  }
  static ScenarioOptions Scenario(int frames) {
    ScenarioOptions s = ScenarioForPreset(ScenarioPreset::kSmall);
    s.num_frames = frames;
    s.outputs.calibration = false;
    s.ring.image_width = 640;  // at 320x240 a right model grows by 1-2% (sub-pixel bias)
    s.ring.image_height = 480;
    return s;
  }
  // The first `n` frames at the truth's poses.
  std::vector<ShapeFitFrame> Frames(int n) const {
    std::vector<ShapeFitFrame> frames(n);
    for (int f = 0; f < n; ++f) {
      frames[f].pose = truth.poses[f];
      for (const ImageU8& im : images[f]) frames[f].images.push_back(&im);
    }
    return frames;
  }
  ScenarioOptions scenario;
  SessionScene scene;
  std::vector<std::vector<ImageU8>> images;
  Motion truth;
};

const Session& SharedSession() {
  static const Session session(3, 8);
  return session;
}

// The truth's shape with the lengths scaled by `length` and the girths by `girth`.
LegModel Rescaled(const LegModel& truth, double length, double girth) {
  Eigen::VectorXd shape = truth.reference_shape();
  for (int i = 0; i < shape.size(); ++i) {
    const bool is_length = truth.shape_parameter_names()[i].find(".length") != std::string::npos;
    shape[i] *= is_length ? length : girth;
  }
  return LegModel::FromDefinition(DefinitionWithShape(truth, shape));
}

// Largest and mean relative error of `shape` against the truth's (lengths or girths).
struct ShapeErrors {
  double max_length = 0, mean_length = 0, max_girth = 0, mean_girth = 0;
};
ShapeErrors Errors(const LegModel& truth, const Eigen::VectorXd& shape) {
  ShapeErrors e;
  int lengths = 0, girths = 0;
  for (int i = 0; i < shape.size(); ++i) {
    const double rel = std::abs(shape[i] / truth.reference_shape()[i] - 1.0);
    if (truth.shape_parameter_names()[i].find(".length") != std::string::npos) {
      e.max_length = std::max(e.max_length, rel), e.mean_length += rel, ++lengths;
    } else {
      e.max_girth = std::max(e.max_girth, rel), e.mean_girth += rel, ++girths;
    }
  }
  e.mean_length /= std::max(1, lengths);
  e.mean_girth /= std::max(1, girths);
  return e;
}

// Per camera, the IoU of `model` at `pose` against the truth model at the truth pose (full image).
std::vector<double> SilhouetteIoU(const Session& s, const LegModel& model, const LegPose& pose) {
  return test::SilhouetteIoU(s.scene.rig(), model, pose, s.scene.subject(), s.truth.poses[0]);
}

ShapeFitOptions Options() {
  ShapeFitOptions o;
  o.num_threads = 2;
  return o;
}

TEST(ShapeFit, RecoversLengthsAndGirthsFromAWrongStart) {
  const Session& s = SharedSession();
  const LegModel& truth = s.scene.subject();
  const LegModel start = Rescaled(truth, 1.06, 0.93);
  const auto frames = s.Frames(3);
  const ShapeFitSummary r = FitShapeToImages(start, s.scene.rig(), frames, Options());
  const LegModel fitted = LegModel::FromDefinition(DefinitionWithShape(start, r.shape));
  const ShapeErrors before = Errors(truth, start.reference_shape()), after = Errors(truth, r.shape);
  const std::vector<double> iou_before = SilhouetteIoU(s, start, frames[0].pose);
  const std::vector<double> iou_after = SilhouetteIoU(s, fitted, r.poses[0]);
  std::cout << r.BriefReport() << "\n" << r.ShapeTable();
  std::cout << "lengths: mean " << before.mean_length << " max " << before.max_length << " -> mean "
            << after.mean_length << " max " << after.max_length << "\ngirths: mean " << before.mean_girth << " max "
            << before.max_girth << " -> mean " << after.mean_girth << " max " << after.max_girth << "\nIoU vs truth:";
  for (size_t c = 0; c < iou_after.size(); ++c) std::cout << " " << iou_before[c] << " -> " << iou_after[c];
  std::cout << "\n";
  // Measured: lengths 6% -> 0.13% mean (0.43% max), girths 7% -> 0.83% (1.06%), IoU 0.83-0.85 ->
  // 0.985-0.987.
  EXPECT_LT(after.mean_length, 0.005);
  EXPECT_LT(after.max_length, 0.01);
  EXPECT_LT(after.mean_girth, 0.015);
  EXPECT_LT(after.max_girth, 0.02);
  EXPECT_EQ(r.parameters_at_bounds, 0);
  ASSERT_EQ(r.iou_before.size(), iou_after.size());
  ASSERT_EQ(r.iou_after.size(), iou_after.size());
  for (size_t c = 0; c < iou_after.size(); ++c) {
    EXPECT_LT(iou_before[c], 0.9) << "camera " << c;
    EXPECT_GT(iou_after[c], 0.97) << "camera " << c;
  }
}

TEST(ShapeFit, KeepsARightModel) {
  const Session& s = SharedSession();
  const LegModel& truth = s.scene.subject();
  const ShapeFitSummary r = FitShapeToImages(truth, s.scene.rig(), s.Frames(3), Options());
  std::cout << r.BriefReport() << "\n" << r.ShapeTable();
  const ShapeErrors e = Errors(truth, r.shape);
  const LegModel fitted = LegModel::FromDefinition(DefinitionWithShape(truth, r.shape));
  std::cout << "IoU vs truth:";
  for (double iou : SilhouetteIoU(s, fitted, r.poses[0])) std::cout << " " << iou;
  std::cout << "\n";
  // Measured: every parameter within 0.7%, IoU against the truth 0.987-0.990.
  EXPECT_LT(e.max_length, 0.01);
  EXPECT_LT(e.max_girth, 0.01);
  for (double iou : SilhouetteIoU(s, fitted, r.poses[0])) EXPECT_GT(iou, 0.97);
}

// The frames' start poses off by about what the first pose search leaves (pelvis 2 cm, every joint 3
// degrees): the poses are fitted with the shape.
TEST(ShapeFit, FitsThePosesToo) {
  const Session& s = SharedSession();
  const LegModel& truth = s.scene.subject();
  auto frames = s.Frames(3);
  for (auto& f : frames) {
    f.pose.world_from_pelvis.translation += Eigen::Vector3d(0.015, -0.01, 0.008);
    f.pose.angles.array() += 3.0 * M_PI / 180.0;
  }
  const LegModel start = Rescaled(truth, 1.06, 0.93);
  const ShapeFitSummary r = FitShapeToImages(start, s.scene.rig(), frames, Options());
  const ShapeErrors e = Errors(truth, r.shape);
  const LegModel fitted = LegModel::FromDefinition(DefinitionWithShape(start, r.shape));
  std::cout << r.BriefReport() << "\nlengths mean " << e.mean_length << " max " << e.max_length << " girths mean "
            << e.mean_girth << " max " << e.max_girth << "\nIoU vs truth:";
  const std::vector<double> iou = SilhouetteIoU(s, fitted, r.poses[0]);
  for (double x : iou) std::cout << " " << x;
  std::cout << "\n";
  // Measured: lengths 0.5% mean (0.8% max), girths 0.6% (0.8%), IoU 0.988-0.989.
  EXPECT_LT(e.max_length, 0.015);
  EXPECT_LT(e.max_girth, 0.015);
  for (double x : iou) EXPECT_GT(x, 0.97);
  const LegPose& truth_pose = s.truth.poses[0];
  EXPECT_LT((r.poses[0].world_from_pelvis.translation - truth_pose.world_from_pelvis.translation).norm(), 0.01);
}

// A camera whose image has no person (a flat grey picture): left out and named; the other three fit
// the shape.
TEST(ShapeFit, LeavesOutACameraWithoutThePerson) {
  const Session& s = SharedSession();
  const LegModel& truth = s.scene.subject();
  auto frames = s.Frames(1);
  ImageU8 background = s.images[0][0];
  std::fill(background.data.begin(), background.data.end(), 128);
  frames[0].images[0] = &background;
  const LegModel start = Rescaled(truth, 1.06, 0.93);
  const ShapeFitSummary r = FitShapeToImages(start, s.scene.rig(), frames, Options());
  const ShapeErrors e = Errors(truth, r.shape);
  std::cout << r.BriefReport() << "\nlengths mean " << e.mean_length << " max " << e.max_length << " girths mean "
            << e.mean_girth << " max " << e.max_girth << "\n";
  for (const std::string& w : r.warnings) std::cout << w << "\n";
  ASSERT_EQ(r.frames_left_out.size(), 4u);
  EXPECT_EQ(r.frames_left_out[0], 1);
  EXPECT_EQ(r.frames_left_out[1] + r.frames_left_out[2] + r.frames_left_out[3], 0);
  bool named = false;
  for (const std::string& w : r.warnings) named |= w.find("camera '" + s.scene.rig().cameras[0].name + "'") == 0;
  EXPECT_TRUE(named);
  EXPECT_LT(e.max_length, 0.02);
  EXPECT_LT(e.max_girth, 0.02);
}

// The options read from and written to YAML through one field list, and refused by field name.
TEST(ShapeFit, OptionsRoundTripThroughYaml) {
  ShapeFitOptions o;
  o.max_rounds = 12;
  o.proportion_weight = 0.01;
  o.segmentation.iterations = 7;
  YAML::Emitter out;
  out << YAML::BeginMap;
  EmitOptions(out, o);
  out << YAML::EndMap;
  ShapeFitOptions back;
  ReadOptions(YamlFile::Parse(out.c_str(), "shape_fit.yaml").RootMap(), &back);
  EXPECT_EQ(back.max_rounds, 12);
  EXPECT_EQ(back.proportion_weight, 0.01);
  EXPECT_EQ(back.segmentation.iterations, 7);
  EXPECT_EQ(back.start_weight, ShapeFitOptions{}.start_weight);
  ShapeFitOptions bad;
  bad.min_support = -1;
  const std::string error = test::ErrorOf([&] { bad.Validate(); });
  EXPECT_NE(error.find("ShapeFitOptions.min_support = -1"), std::string::npos) << error;
}

TEST(ShapeFit, RefusesBadInput) {
  const Session& s = SharedSession();
  const LegModel& truth = s.scene.subject();
  auto frames = s.Frames(1);
  frames[0].images.pop_back();
  const std::string missing = test::ErrorOf([&] { FitShapeToImages(truth, s.scene.rig(), frames, Options()); });
  EXPECT_NE(missing.find("frame 0"), std::string::npos) << missing;
  EXPECT_NE(missing.find("3 images"), std::string::npos) << missing;
  const std::string none = test::ErrorOf([&] { FitShapeToImages(truth, s.scene.rig(), {}, Options()); });
  EXPECT_NE(none.find("no frames"), std::string::npos) << none;
  ShapeFitOptions bad = Options();
  bad.max_relative_change = 1.5;
  const std::string option = test::ErrorOf([&] { FitShapeToImages(truth, s.scene.rig(), s.Frames(1), bad); });
  EXPECT_NE(option.find("ShapeFitOptions.max_relative_change = 1.5"), std::string::npos) << option;
  // A pose that puts the model beside the person: no camera matches.
  auto away = s.Frames(1);
  away[0].pose.world_from_pelvis.translation.x() += 30.0;
  const std::string lost = test::ErrorOf([&] { FitShapeToImages(truth, s.scene.rig(), away, Options()); });
  EXPECT_NE(lost.find("first round"), std::string::npos) << lost;
}

}  // namespace
}  // namespace legtrack
