#include "sim/rig_generator.h"

#include <cmath>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/error.h"
#include "core/rig_io.h"
#include "sim/disturbances.h"
#include "sim/scenario.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

using ::legtrack::test::ErrorOf;
using ::testing::ElementsAre;
using ::testing::HasSubstr;

constexpr double kPi = 3.14159265358979323846;

Eigen::Vector2d ImageCentre(const Camera& camera) {
  return Eigen::Vector2d(0.5 * (camera.width - 1), 0.5 * (camera.height - 1));
}

// The sim options structs validate in the house style: Validate(where) throws an InputError that names
// the caller's place and the field; Problem() gives the same text for readers that place it at the
// field's line (the scenario reader).
TEST(RingRig, SimOptionsValidateByThrowingAndProblemGivesTheSameText) {
  RingRigOptions ring;
  ring.image_width = 100000;
  EXPECT_THAT(ring.Problem(), HasSubstr("image_width' = 100000"));
  EXPECT_THAT(ErrorOf([&] { ring.Validate("rig.yaml ring"); }), HasSubstr("rig.yaml ring"));
  EXPECT_THAT(ErrorOf([&] { ring.Validate("rig.yaml ring"); }), HasSubstr(ring.Problem()));
  EXPECT_THAT(ErrorOf([&] { GenerateRingRig(ring); }), HasSubstr("image_width' = 100000"));
  DisturbanceOptions disturbances;
  disturbances.pixel_noise.fraction = 1.5;
  EXPECT_THAT(ErrorOf([&] { disturbances.Validate(); }), HasSubstr("pixel_noise.fraction' = 1.5"));
  ScenarioOptions scenario;
  scenario.num_frames = 0;
  EXPECT_THAT(ErrorOf([&] { scenario.Validate("scenario 'x'"); }), HasSubstr("scenario 'x'"));
  EXPECT_THAT(ErrorOf([&] { scenario.Validate("scenario 'x'"); }), HasSubstr("'frames' = 0"));
  RingRigOptions fine;
  fine.Validate();  // does not throw
}

TEST(RingRig, DefaultOptionsValidateAndGiveFourNamedCameras) {
  const RingRigOptions options;
  EXPECT_EQ(options.Problem(), "");
  const Rig rig = GenerateRingRig(options);
  EXPECT_EQ(rig.Validate(), "");
  EXPECT_THAT(rig.CameraNames(), ElementsAre("cam1", "cam2", "cam3", "cam4"));
  EXPECT_EQ(rig.world.kind, WorldFrameKind::kFloor);
  for (const Camera& camera : rig.cameras) {
    EXPECT_EQ(camera.width, 640);
    EXPECT_EQ(camera.height, 480);
    // 40 degrees vertical field of view, within the focal perturbation.
    EXPECT_NEAR(camera.fy, 240.0 / std::tan(20.0 * kPi / 180.0), 0.015 * 660);
    EXPECT_EQ(camera.fx, camera.fy);
    EXPECT_LT(camera.distortion.k1, 0.0);  // mild barrel
  }
  // The rig is a valid rig.yaml.
  EXPECT_EQ(RigToYaml(ParseRig(RigToYaml(rig), "rig.yaml")), RigToYaml(rig));
}

TEST(RingRig, EveryCameraSeesTheVolumeCentreNearItsImageCentre) {
  for (const auto& [width, height] : {std::pair{640, 480}, std::pair{1280, 1024}}) {
    RingRigOptions options;
    options.image_width = width;
    options.image_height = height;
    const Rig rig = GenerateRingRig(options);
    for (const Camera& camera : rig.cameras) {
      Eigen::Vector2d pixel;
      ASSERT_TRUE(camera.Project(options.target, &pixel)) << camera.name;
      // Perturbations: 0.5 degree x 3 sigma per axis (~25 px at 640) plus the principal point.
      EXPECT_LT((pixel - ImageCentre(camera)).norm(), 0.08 * width) << camera.name << " at " << width;
    }
    // Without perturbations, exactly at the image centre.
    options.position_sigma = options.angle_sigma = options.focal_sigma = options.principal_point_sigma = 0.0;
    for (const Camera& camera : GenerateRingRig(options).cameras) {
      Eigen::Vector2d pixel;
      ASSERT_TRUE(camera.Project(options.target, &pixel));
      EXPECT_NEAR((pixel - ImageCentre(camera)).norm(), 0.0, 1e-9);
    }
  }
}

TEST(RingRig, RadiusHeightsAndAzimuthsAreAsAsked) {
  RingRigOptions options;
  options.num_cameras = 6;
  options.radius = 4.2;
  options.height = 1.45;
  options.ring_centre = Eigen::Vector2d(0.5, -1.0);
  options.target = Eigen::Vector3d(0.5, -1.0, 0.9);
  const Rig rig = GenerateRingRig(options);
  ASSERT_EQ(rig.cameras.size(), 6u);
  const double bound = options.perturbation_limit * options.position_sigma;
  for (int i = 0; i < 6; ++i) {
    const Eigen::Vector3d centre = rig.cameras[i].CentreInWorld();
    const Eigen::Vector2d horizontal = centre.head<2>() - options.ring_centre;
    EXPECT_NEAR(horizontal.norm(), 4.2, std::sqrt(2.0) * bound + 1e-12);
    EXPECT_NEAR(centre.z(), 1.45, bound + 1e-12);
    const double azimuth = options.first_azimuth + 2 * kPi * i / 6;
    EXPECT_NEAR(std::remainder(std::atan2(horizontal.y(), horizontal.x()) - azimuth, 2 * kPi), 0.0, 0.02);
  }
  options.position_sigma = 0.0;
  for (const Camera& camera : GenerateRingRig(options).cameras) {
    const Eigen::Vector3d centre = camera.CentreInWorld();
    EXPECT_NEAR((centre.head<2>() - options.ring_centre).norm(), 4.2, 1e-12);
    EXPECT_NEAR(centre.z(), 1.45, 1e-12);
  }
}

TEST(RingRig, WorldIsZUpWithEveryCameraAboveTheFloorLookingSlightlyDown) {
  const Rig rig = GenerateRingRig();
  for (const Camera& camera : rig.cameras) {
    EXPECT_GT(camera.CentreInWorld().z(), 0.5) << camera.name;
    const Eigen::Matrix3d& R = camera.cam_from_world.rotation;
    // The image's "up" (-y_cam) points up in the world, within the roll perturbation.
    const Eigen::Vector3d image_up_in_world = -R.row(1).transpose();
    EXPECT_GT(image_up_in_world.z(), 0.99) << camera.name;
    // The optical axis points down towards the legs (camera 1.3 m, target 0.9 m, 3.5 m away).
    const Eigen::Vector3d axis = R.row(2).transpose();
    EXPECT_LT(axis.z(), 0.0) << camera.name;
    // A floor point at the centre is below the image centre (larger v).
    Eigen::Vector2d pixel;
    ASSERT_TRUE(camera.Project(Eigen::Vector3d::Zero(), &pixel));
    EXPECT_GT(pixel.y(), 0.5 * (camera.height - 1) + 100) << camera.name;
  }
}

TEST(RingRig, SameSeedGivesIdenticalRigsAndAnotherSeedAnother) {
  RingRigOptions options;
  options.random_seed = 1234;
  const std::string a = RigToYaml(GenerateRingRig(options));
  EXPECT_EQ(a, RigToYaml(GenerateRingRig(options)));
  options.random_seed = 1235;
  EXPECT_NE(a, RigToYaml(GenerateRingRig(options)));
  // Each camera has its own stream: adding a fifth camera leaves the first four's draws unchanged
  // (their positions move with the ring spacing, so compare the intrinsics).
  options.random_seed = 1234;
  const Rig four = GenerateRingRig(options);
  options.num_cameras = 5;
  const Rig five = GenerateRingRig(options);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(four.cameras[i].IntrinsicsVector(), five.cameras[i].IntrinsicsVector());
}

TEST(RingRig, TheLowerBodyFillsAGoodPartOfTheImage) {
  RingRigOptions options;
  options.position_sigma = options.angle_sigma = options.focal_sigma = options.principal_point_sigma = 0.0;
  const Camera camera = GenerateRingRig(options).cameras[0];
  Eigen::Vector2d foot, hip, head;
  ASSERT_TRUE(camera.Project(Eigen::Vector3d(0, 0, 0), &foot));
  ASSERT_TRUE(camera.Project(Eigen::Vector3d(0, 0, 0.95), &hip));
  ASSERT_TRUE(camera.Project(Eigen::Vector3d(0, 0, 1.7), &head));
  const double legs = (foot.y() - hip.y()) / camera.height;
  EXPECT_GT(legs, 0.35);
  EXPECT_LT(legs, 0.5);
  EXPECT_TRUE(camera.InImage(foot, 5.0));
  EXPECT_TRUE(camera.InImage(head, 5.0));
  // Feet stay in view 0.75 m towards the camera and 0.75 m away from it.
  const Eigen::Vector3d towards = camera.CentreInWorld().normalized();
  for (double s : {-0.75, 0.75}) {
    Eigen::Vector3d point = s * towards;
    point.z() = 0.0;
    ASSERT_TRUE(camera.Project(point, &foot));
    EXPECT_TRUE(camera.InImage(foot)) << "offset " << s << " pixel " << foot.transpose();
  }
}

TEST(RingRig, BadOptionsNameTheOptionAndTheRule) {
  const auto message = [](auto change) {
    RingRigOptions options;
    change(options);
    return ErrorOf([&] { GenerateRingRig(options); });
  };
  EXPECT_THAT(message([](RingRigOptions& o) { o.num_cameras = 0; }), HasSubstr("'num_cameras' = 0: must be >= 1"));
  EXPECT_THAT(message([](RingRigOptions& o) { o.height = -1; }), HasSubstr("'height' = -1: must be > 0 m"));
  EXPECT_THAT(message([](RingRigOptions& o) { o.radius = 0; }), HasSubstr("'radius' = 0"));
  EXPECT_THAT(message([](RingRigOptions& o) { o.vertical_fov = 3.0; }), HasSubstr("'vertical_fov' = 3"));
  EXPECT_THAT(message([](RingRigOptions& o) { o.position_sigma = -0.1; }), HasSubstr("'position_sigma' = -0.1"));
  EXPECT_THAT(message([](RingRigOptions& o) { o.distortion.k1 = -0.9; }), HasSubstr("folds back within the image"));
  EXPECT_THAT(message([](RingRigOptions& o) { o.target = Eigen::Vector3d(3.4, 0, 0.9); }),
              HasSubstr("well inside the ring"));
  EXPECT_THAT(message([](RingRigOptions& o) { o.camera_names = {"a", "b", "a", "c"}; }), HasSubstr("'a' is used twice"));
  EXPECT_THAT(message([](RingRigOptions& o) { o.camera_names = {"a"}; }), HasSubstr("has 1 name for 4 cameras"));
  RingRigOptions named;
  named.num_cameras = 2;
  named.camera_names = {"left", "right"};
  EXPECT_THAT(GenerateRingRig(named).CameraNames(), ElementsAre("left", "right"));
}

TEST(CamerasNotSeeing, NamesTheCameraThatSeesNothingOfTheSubject) {
  Rig rig = GenerateRingRig();
  const Eigen::AlignedBox3d subject(Eigen::Vector3d(-0.3, -0.3, 0.0), Eigen::Vector3d(0.3, 0.3, 1.8));
  EXPECT_TRUE(CamerasNotSeeing(rig, subject).empty());
  // Turn cam3 around: it now looks away from the subject.
  Camera& cam3 = rig.cameras[2];
  const Eigen::Vector3d centre = cam3.CentreInWorld();
  cam3.cam_from_world.rotation = ExpSO3(Eigen::Vector3d(0, kPi, 0)) * cam3.cam_from_world.rotation;
  cam3.cam_from_world.translation = -(cam3.cam_from_world.rotation * centre);
  EXPECT_THAT(CamerasNotSeeing(rig, subject), ElementsAre("cam3"));
  // A subject far outside every view, and one that encloses a camera.
  const Eigen::AlignedBox3d far_away(Eigen::Vector3d(50, 50, 0), Eigen::Vector3d(51, 51, 1));
  EXPECT_EQ(CamerasNotSeeing(rig, far_away).size(), 4u);
  const Eigen::AlignedBox3d huge(Eigen::Vector3d(-10, -10, -1), Eigen::Vector3d(10, 10, 5));
  EXPECT_TRUE(CamerasNotSeeing(rig, huge).empty());
  // A wall just in front of cam1 that fills its whole view (the camera stands 0.07 m outside it).
  const Camera& cam1 = rig.cameras[0];
  const Eigen::AlignedBox3d wall(Eigen::Vector3d(-2.4, -2.4, -5.0), Eigen::Vector3d(2.4, 2.4, 10.0));
  ASSERT_FALSE(wall.contains(cam1.CentreInWorld()));
  EXPECT_TRUE(CameraSeesBox(cam1, wall));
  // A box just outside cam1's image, beside the view.
  const Eigen::Vector3d right = cam1.cam_from_world.rotation.row(0).transpose();
  const Eigen::Vector3d side = cam1.CentreInWorld() + 1.0 * cam1.cam_from_world.rotation.row(2).transpose() + 1.5 * right;
  EXPECT_FALSE(CameraSeesBox(cam1, Eigen::AlignedBox3d(side - Eigen::Vector3d::Constant(0.05), side + Eigen::Vector3d::Constant(0.05))));
}

}  // namespace
}  // namespace legtrack
