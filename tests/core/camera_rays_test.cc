#include "core/camera_rays.h"

#include <gtest/gtest.h>

#include "core/error.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

TEST(CameraRayTable, SubSamplesAreTheExactUndistortionOfTheirPositions) {
  Camera camera;  // 640 x 480 with a short wide-angle lens's distortion
  camera.name = "cam";
  camera.width = 640;
  camera.height = 480;
  camera.fx = 610.0;
  camera.fy = 605.0;
  camera.cx = 322.4;
  camera.cy = 238.9;
  camera.distortion = {-0.32, 0.12, 1.5e-3, -8e-4, -0.02};
  const CameraRayTable rays(camera, 3);
  EXPECT_TRUE(rays.Matches(camera));
  Camera other = camera;
  other.distortion.k1 += 1e-9;
  EXPECT_FALSE(rays.Matches(other));
  for (int y : {0, 100, 479}) {
    for (int x : {0, 321, 639}) {
      for (int s = 0; s < 9; ++s) {
        const Eigen::Vector2d pixel = rays.SamplePixel(x, y, s);
        EXPECT_NEAR(pixel.x(), x - 0.5 + (s % 3 + 0.5) / 3.0, 1e-12);
        EXPECT_NEAR(pixel.y(), y - 0.5 + (s / 3 + 0.5) / 3.0, 1e-12);
        const Eigen::Vector2d normalized = rays.SampleNormalized(x, y, s);
        Eigen::Vector2d reprojected;
        ASSERT_TRUE(camera.ProjectPointInCam(normalized.homogeneous(), &reprojected));
        EXPECT_LT((reprojected - pixel).norm(), 1e-6) << x << " " << y << " " << s;
      }
    }
  }
  EXPECT_EQ(rays.MemoryBytes(), 640u * 480u * (16 + 16 + 8 * 9));
}

TEST(CameraRayTable, DoesNotDependOnTheThreadCountAndRejectsBadArguments) {
  Camera camera;
  camera.name = "cam";
  camera.width = 96;
  camera.height = 64;
  camera.fx = camera.fy = 80.0;
  camera.cx = 47.5;
  camera.cy = 31.5;
  camera.distortion = {-0.3, 0.1, 1e-3, -1e-3, 0.0};
  const CameraRayTable one(camera, 2, 1), three(camera, 2, 3);
  for (int y = 0; y < camera.height; ++y) {
    for (int x = 0; x < camera.width; ++x) {
      const size_t pixel = static_cast<size_t>(y) * camera.width + x;
      ASSERT_EQ(one.CentreOf(pixel)[0], three.CentreOf(pixel)[0]);
      ASSERT_EQ(one.CentreOf(pixel)[1], three.CentreOf(pixel)[1]);
      for (int s = 0; s < 4; ++s) ASSERT_EQ(one.SampleNormalized(x, y, s), three.SampleNormalized(x, y, s));
    }
  }
  EXPECT_NE(test::ErrorOf([&] { CameraRayTable(camera, 17); }).find("samples_per_axis = 17"), std::string::npos);
  camera.fx = 0;
  EXPECT_THROW(CameraRayTable(camera, 2), InputError);
}

}  // namespace
}  // namespace legtrack
