#include "render/picture.h"

#include <gtest/gtest.h>

#include "core/error.h"

namespace legtrack {
namespace {

TEST(RenderPicture, LookAtPutsTheTargetAtTheImageCentreWithUpUp) {
  LookAtView view;
  view.eye = Eigen::Vector3d(4, 0, 1);
  view.target = Eigen::Vector3d(0, 0, 1);
  const Rigid3d cam_from_world = view.CamFromWorld();
  EXPECT_NEAR((cam_from_world * view.target).head<2>().norm(), 0.0, 1e-12);
  EXPECT_GT((cam_from_world * view.target).z(), 0.0);
  // A point above the target appears higher, i.e. at smaller y (y down).
  EXPECT_LT((cam_from_world * Eigen::Vector3d(0, 0, 2)).y(), 0.0);
  EXPECT_NEAR(cam_from_world.rotation.determinant(), 1.0, 1e-12);
  view.up = Eigen::Vector3d(1, 0, 0);
  EXPECT_THROW(view.CamFromWorld(), InputError);
}

TEST(RenderPicture, FramedCapsuleFillsThePictureWithoutTouchingTheBorder) {
  TriMesh capsule = MakeCapsule(Eigen::Vector3d(0, 0, 0.1), 0.1, 0.8, 32, 6, 6);
  const std::vector<TriMesh> meshes = {capsule};
  const LookAtView view = FramingView(meshes, Eigen::Vector3d(1, 1, -0.3), 200, 150, 0.9);
  PictureOptions options;
  options.shading.background = Bgr8::FromRgb(255, 255, 255);
  const ImageU8 picture = RenderPicture(meshes, view, options);
  ASSERT_EQ(picture.width, 200);
  ASSERT_EQ(picture.height, 150);
  int covered = 0, border_covered = 0;
  for (int y = 0; y < 150; ++y) {
    for (int x = 0; x < 200; ++x) {
      const bool c = !(picture.Bgr(x, y) == Bgr8::FromRgb(255, 255, 255));
      covered += c;
      border_covered += c && (x == 0 || y == 0 || x == 199 || y == 149);
    }
  }
  EXPECT_GT(covered, 150 * 150 / 20);
  EXPECT_EQ(border_covered, 0);
  // The capsule's middle is shaded (not background, not black).
  const Bgr8 centre = picture.Bgr(100, 75);
  EXPECT_FALSE(centre == (Bgr8::FromRgb(255, 255, 255)));
  EXPECT_GT(centre.r + centre.g + centre.b, 100);
}

TEST(RenderPicture, BadOptionsNameTheFieldItsValueAndTheRule) {
  const std::vector<TriMesh> meshes = {MakeCapsule(Eigen::Vector3d(0, 0, 0.1), 0.1, 0.8, 8, 2, 2)};
  const LookAtView view = FramingView(meshes, Eigen::Vector3d(1, 0, 0), 20, 20);
  EXPECT_NO_THROW(PictureOptions().Validate());
  PictureOptions options;
  options.supersample = 9;
  try {
    RenderPicture(meshes, view, options);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "PictureOptions.supersample = 9: must be in [1, 8]");
  }
  options = {};
  options.near = 0;
  EXPECT_THROW(options.Validate(), InputError);
}

TEST(RenderPicture, TilesAreLaidOutRowByRow) {
  const ImageU8 a = MakeBgrImage(10, 8, Bgr8::FromRgb(1, 0, 0)), b = MakeBgrImage(6, 4, Bgr8::FromRgb(0, 1, 0)),
                c = MakeBgrImage(10, 8, Bgr8::FromRgb(0, 0, 1));
  const ImageU8 tiled = TileImages({a, b, c}, 2, 2, Bgr8::FromRgb(9, 9, 9));
  EXPECT_EQ(tiled.width, 2 + 2 * (10 + 2));
  EXPECT_EQ(tiled.height, 2 + 2 * (8 + 2));
  EXPECT_EQ(tiled.Bgr(2, 2), (Bgr8::FromRgb(1, 0, 0)));
  EXPECT_EQ(tiled.Bgr(14, 2), (Bgr8::FromRgb(0, 1, 0)));
  EXPECT_EQ(tiled.Bgr(14 + 7, 2), (Bgr8::FromRgb(9, 9, 9)));  // outside the smaller picture
  EXPECT_EQ(tiled.Bgr(2, 12), (Bgr8::FromRgb(0, 0, 1)));
  EXPECT_EQ(tiled.Bgr(0, 0), (Bgr8::FromRgb(9, 9, 9)));
  EXPECT_TRUE(TileImages({}, 3).empty());
  EXPECT_THROW(TileImages({a}, 0), InputError);
}

}  // namespace
}  // namespace legtrack
