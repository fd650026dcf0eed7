#include "track/segmentation.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/error.h"
#include "core/option_yaml.h"
#include "core/yaml_io.h"
#include "core/text.h"
#include "sim/random.h"
#include "sim/scenario.h"
#include "sim/session_simulator.h"
#include "tests/test_util.h"
#include "track/local_statistics.h"

namespace legtrack {
namespace {

using ::legtrack::test::ErrorOf;
using ::testing::HasSubstr;

// A small irregular mask: a disc and a bar, with a hole.
ImageU8 IrregularMask(int w, int h) {
  ImageU8 mask(w, h, 1, 0);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const double dx = x - 0.4 * w, dy = y - 0.5 * h;
      const bool disc = dx * dx + dy * dy < 0.09 * h * h;
      const bool bar = x > 0.5 * w && x < 0.85 * w && y > 0.3 * h && y < 0.45 * h;
      const bool hole = std::abs(dx - 1) < 1.5 && std::abs(dy) < 1.5;
      mask.At(x, y) = (disc || bar) && !hole ? 255 : 0;
    }
  }
  return mask;
}

// Intersection over union of {phi > 0} and the mask's nonzero pixels inside roi.
double IoU(const ImageF& phi, const ImageU8& mask, const PixelRect& roi) {
  int both = 0, either = 0;
  for (int y = roi.y0; y < roi.y1; ++y) {
    for (int x = roi.x0; x < roi.x1; ++x) {
      const bool a = phi.At(x, y) > 0.0f, b = mask.At(x, y) != 0;
      both += a && b;
      either += a || b;
    }
  }
  return either ? static_cast<double>(both) / either : 1.0;
}

TEST(Segmentation, ShapeFromMaskIsTheExactDistanceToTheOtherPixelsLessHalfAPixel) {
  const ImageU8 mask = IrregularMask(30, 24);
  const PixelRect roi{2, 1, 27, 22};
  LevelSetSegmenter segmenter;
  ImageF phi0(30, 24, 1, 777.0f);
  segmenter.ShapeFromMask(mask, roi, &phi0);
  double worst = 0.0;
  for (int y = 0; y < 24; ++y) {
    for (int x = 0; x < 30; ++x) {
      if (!roi.Contains(x, y)) {
        EXPECT_EQ(phi0.At(x, y), 777.0f) << x << "," << y;
        continue;
      }
      const bool in = mask.At(x, y) != 0;
      double nearest = 1e9;
      for (int v = roi.y0; v < roi.y1; ++v) {
        for (int u = roi.x0; u < roi.x1; ++u) {
          if ((mask.At(u, v) != 0) != in) nearest = std::min(nearest, std::hypot(u - x, v - y));
        }
      }
      const double expected = in ? nearest - 0.5 : 0.5 - nearest;
      worst = std::max(worst, std::abs(phi0.At(x, y) - expected));
      EXPECT_EQ(phi0.At(x, y) > 0.0f, in);
    }
  }
  EXPECT_LT(worst, 1e-3);  // DIST_MASK_PRECISE is exact (float rounding aside)
}

TEST(Segmentation, ShapeFromMaskIsWithinHalfAPixelOfTheDistanceToADisc) {
  const int w = 80, h = 70;
  const double cx = 40.3, cy = 33.6, radius = 21.7;
  ImageU8 mask(w, h, 1, 0);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) mask.At(x, y) = std::hypot(x - cx, y - cy) < radius ? 255 : 0;
  }
  LevelSetSegmenter segmenter;
  ImageF phi0;
  segmenter.ShapeFromMask(mask, PixelRect::Whole(w, h), &phi0);
  double worst = 0.0;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const double truth = radius - std::hypot(x - cx, y - cy);
      if (std::abs(truth) < 15) worst = std::max(worst, std::abs(phi0.At(x, y) - truth));
    }
  }
  EXPECT_LE(worst, 0.5 + 1e-4) << "measured " << worst;
}

// The weighted moments of the two regions at (x, y) by a sum over the window, pixel by pixel.
internal::RegionMoments BruteForceMoments(const ImageU8& image, const ImageF& phi, const PixelRect& roi, int x, int y,
                                          double sigma) {
  const int radius = static_cast<int>(std::ceil(3.0 * sigma));
  double w1 = 0, w2 = 0, s1[3] = {}, s2[3] = {}, q1[3] = {}, q2[3] = {};
  for (int v = std::max(roi.y0, y - radius); v < std::min(roi.y1, y + radius + 1); ++v) {
    for (int u = std::max(roi.x0, x - radius); u < std::min(roi.x1, x + radius + 1); ++u) {
      const double g = std::exp(-((u - x) * (u - x) + (v - y) * (v - y)) / (2 * sigma * sigma));
      const double hv = internal::Heaviside(phi.At(u, v), 1.0);
      w1 += g * hv;
      w2 += g * (1 - hv);
      for (int c = 0; c < image.channels; ++c) {
        const double i = image.At(u, v, c) / 255.0;
        s1[c] += g * hv * i;
        q1[c] += g * hv * i * i;
        s2[c] += g * (1 - hv) * i;
        q2[c] += g * (1 - hv) * i * i;
      }
    }
  }
  internal::RegionMoments m;
  for (int c = 0; c < image.channels; ++c) {
    m.mean_object[c] = static_cast<float>(s1[c] / w1);
    m.var_object[c] = static_cast<float>(q1[c] / w1 - std::pow(s1[c] / w1, 2));
    m.mean_background[c] = static_cast<float>(s2[c] / w2);
    m.var_background[c] = static_cast<float>(q2[c] / w2 - std::pow(s2[c] / w2, 2));
  }
  return m;
}

ImageU8 RandomImage(int w, int h, int channels, std::uint64_t seed) {
  SeededRandom random(seed);
  ImageU8 image(w, h, channels);
  for (auto& v : image.data) v = static_cast<std::uint8_t>(random.UniformInt(0, 255));
  return image;
}

ImageF CircleLevelSet(int w, int h, double cx, double cy, double radius) {
  ImageF phi(w, h, 1);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) phi.At(x, y) = static_cast<float>(radius - std::hypot(x - cx, y - cy));
  }
  return phi;
}

TEST(Segmentation, LocalMomentsOnCellsOfOnePixelAreTheGaussianWindowSums) {
  for (int channels : {1, 3}) {
    const int w = 40, h = 32;
    const ImageU8 image = RandomImage(w, h, channels, 7 + channels);
    const ImageF phi = CircleLevelSet(w, h, 18.2, 15.1, 8.3);
    const PixelRect roi{3, 2, 37, 30};
    const double sigma = 3.0;
    internal::LocalStatistics statistics;
    statistics.SetImage(image, roi, sigma, 1);
    statistics.SetRegion(phi, 1.0);
    double worst = 0.0;
    for (int y = roi.y0; y < roi.y1; ++y) {
      for (int x = roi.x0; x < roi.x1; ++x) {
        internal::RegionMoments got;
        statistics.At(x, y, &got);
        const internal::RegionMoments want = BruteForceMoments(image, phi, roi, x, y, sigma);
        for (int c = 0; c < channels; ++c) {
          for (double e : {got.mean_object[c] - want.mean_object[c], got.var_object[c] - want.var_object[c],
                           got.mean_background[c] - want.mean_background[c],
                           got.var_background[c] - want.var_background[c]}) {
            worst = std::max(worst, std::abs(e));
          }
        }
      }
    }
    EXPECT_LT(worst, 1e-4) << CountOf(channels, "channel");
  }
}

TEST(Segmentation, LocalMomentsOnTheCoarseGridStayCloseToTheGaussianWindow) {
  // A smooth image (the window is smooth on the cell's scale): the 4-px grid against the exact window.
  const int w = 96, h = 80;
  ImageU8 image(w, h, 1);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) image.At(x, y) = static_cast<std::uint8_t>(128 + 60 * std::sin(x / 7.0) * std::cos(y / 9.0));
  }
  const ImageF phi = CircleLevelSet(w, h, 45.2, 41.1, 20.3);
  const PixelRect roi = PixelRect::Whole(w, h);
  internal::LocalStatistics statistics;
  statistics.SetImage(image, roi, 10.0, 4);
  statistics.SetRegion(phi, 1.0);
  double worst = 0.0, worst_inside = 0.0;  // gray levels; inside: 8 px (2 cells) from the roi's edge
  for (int y = 0; y < h; y += 2) {
    for (int x = 0; x < w; x += 2) {
      internal::RegionMoments got;
      statistics.At(x, y, &got);
      const internal::RegionMoments want = BruteForceMoments(image, phi, roi, x, y, 10.0);
      const double e = 255 * std::max(std::abs(double{got.mean_object[0]} - want.mean_object[0]),
                                      std::abs(double{got.mean_background[0]} - want.mean_background[0]));
      worst = std::max(worst, e);
      if (x >= 8 && y >= 8 && x < w - 8 && y < h - 8) worst_inside = std::max(worst_inside, e);
    }
  }
  // Measured: 1.7 gray levels inside, 4.2 at the edge (the bilinear reading holds the first cell's
  // value over the half cell before its centre) on a texture of +-60 gray levels.
  EXPECT_LT(worst_inside, 2.0) << "measured " << worst_inside;
  EXPECT_LT(worst, 5.0) << "measured " << worst;
}

TEST(Segmentation, ZeroCrossingOnACircleIsFoundToAHundredthOfAPixel) {
  const double cx = 50.3, cy = 40.7, radius = 30.0;
  const ImageF phi = CircleLevelSet(100, 90, cx, cy, radius);
  double worst = 0.0;
  int found = 0;
  for (int k = 0; k < 36; ++k) {
    const double angle = k * M_PI / 18;
    const Eigen::Vector2d normal(std::cos(angle), std::sin(angle));
    for (double offset : {-3.1, -1.2, -0.3, 0.0, 0.45, 2.7}) {
      // Along the normal and at 30 degrees to it.
      for (double tilt : {0.0, M_PI / 6}) {
        const Eigen::Vector2d start = Eigen::Vector2d(cx, cy) + (radius + offset) * normal;
        const Eigen::Vector2d dir(std::cos(angle + tilt), std::sin(angle + tilt));
        // The analytic crossing nearest t = 0: |start + t dir - c| = radius.
        const Eigen::Vector2d p = start - Eigen::Vector2d(cx, cy);
        const double b = p.dot(dir), c = p.squaredNorm() - radius * radius;
        const double root = std::sqrt(b * b - c);
        const double t1 = -b - root, t2 = -b + root;
        const double want = std::abs(t1) < std::abs(t2) ? t1 : t2;
        double t = 0;
        ASSERT_TRUE(FindZeroCrossing(phi, start, dir, 6.0, &t)) << angle << " " << offset;
        worst = std::max(worst, std::abs(t - want));
        ++found;
      }
    }
  }
  EXPECT_EQ(found, 36 * 12);
  EXPECT_LT(worst, 0.01) << "measured " << worst;
  double t = 0;
  EXPECT_FALSE(FindZeroCrossing(phi, Eigen::Vector2d(cx, cy), Eigen::Vector2d(1, 0), 5.0, &t));  // none within 5 px
  EXPECT_FALSE(FindZeroCrossing(phi, Eigen::Vector2d(-3, 5), Eigen::Vector2d(1, 0), 5.0, &t));   // outside the image
}

// The test's synthetic scene at the tracker's 640x480: a dark disc and a dark ellipse (one object) on
// a textured background, sensor noise, then `noise_fraction` of the pixels replaced by uniform noise
// (the paper's disturbance).
struct SyntheticScene {
  ImageU8 image;
  ImageU8 object;
};
constexpr int kWidth = 640, kHeight = 480;
const PixelRect kSceneRoi{40, 30, 600, 450};

SyntheticScene DrawScene(double noise_fraction, double sensor_sigma, std::uint64_t seed) {
  SyntheticScene scene{ImageU8(kWidth, kHeight, 3), ImageU8(kWidth, kHeight, 1, 0)};
  SeededRandom random(seed);
  for (int y = 0; y < kHeight; ++y) {
    for (int x = 0; x < kWidth; ++x) {
      const double dx = x - 200.0, dy = y - 250.0;
      const double ex = x - 430.0, ey = y - 210.0;
      const double u = 0.866 * ex + 0.5 * ey, v = -0.5 * ex + 0.866 * ey;
      const bool in = dx * dx + dy * dy < 80.0 * 80.0 || (u * u) / (124.0 * 124.0) + (v * v) / (56.0 * 56.0) < 1.0;
      scene.object.At(x, y) = in ? 255 : 0;
      const double texture = 140 + 40 * std::sin(x / 22.0) * std::cos(y / 14.0) + 20 * std::sin((x + 2 * y) / 10.0);
      for (int c = 0; c < 3; ++c) {
        const double base = in ? 45.0 + 8 * c : texture + 10 * c;
        scene.image.At(x, y, c) = static_cast<std::uint8_t>(std::clamp(base + random.Normal(0, sensor_sigma), 0.0, 255.0));
      }
    }
  }
  for (std::size_t i = 0; i < scene.object.NumPixels(); ++i) {
    if (random.Uniform01() < noise_fraction) {
      for (int c = 0; c < 3; ++c) scene.image.data[3 * i + c] = static_cast<std::uint8_t>(random.UniformInt(0, 255));
    }
  }
  return scene;
}

// The object's mask shifted by (dx, dy) and grown by `grow` px, as a level set.
ImageF StartingLevelSet(LevelSetSegmenter* segmenter, const ImageU8& object, int dx, int dy, float grow) {
  ImageU8 shifted(object.width, object.height, 1, 0);
  for (int y = 0; y < object.height; ++y) {
    for (int x = 0; x < object.width; ++x) {
      if (object.Contains(x - dx, y - dy)) shifted.At(x, y) = object.At(x - dx, y - dy);
    }
  }
  ImageF phi;
  segmenter->ShapeFromMask(shifted, PixelRect::Whole(object.width, object.height), &phi);
  for (float& v : phi.data) v += grow;
  return phi;
}

TEST(Segmentation, WithoutTheShapeTermTheContourFindsTheObjectUnderNoise) {
  const SyntheticScene scene = DrawScene(0.25, 8.0, 3);
  SegmentationOptions options;
  options.lambda = 0.0;
  const ImageF phi0(kWidth, kHeight, 1, 0.0f);  // unused at lambda = 0
  // Shifted by (5, -4) px and grown by 3, or shifted by (-4, 3) and shrunk by 3: up to ~9 px off,
  // within the window's 10 px (local densities cannot see a boundary farther than that).
  struct Start {
    int dx, dy;
    float grow;
    int calls;
  };
  for (const Start& start : {Start{5, -4, 3.0f, 12}, Start{-4, 3, -3.0f, 8}}) {
    LevelSetSegmenter segmenter(options);
    ImageF phi = StartingLevelSet(&segmenter, scene.object, start.dx, start.dy, start.grow);
    const double before = IoU(phi, scene.object, kSceneRoi);
    for (int call = 0; call < start.calls; ++call) segmenter.Evolve(scene.image, phi0, kSceneRoi, &phi);
    const double iou = IoU(phi, scene.object, kSceneRoi);
    std::printf("[ figures  ] lambda 0, 25%% noise, start (%d, %d) %+g px: IoU %.4f -> %.4f after %d calls\n",
                start.dx, start.dy, start.grow, before, iou, start.calls);
    EXPECT_LT(before, 0.9);
    EXPECT_GE(iou, 0.95);
  }
}

TEST(Segmentation, TheShapeTermHoldsTheTrueContourUnderHeavyNoise) {
  const SyntheticScene scene = DrawScene(0.5, 30.0, 4);
  LevelSetSegmenter segmenter;
  ImageF phi0;
  segmenter.ShapeFromMask(scene.object, PixelRect::Whole(kWidth, kHeight), &phi0);
  ImageF phi = phi0;
  const PixelRect roi = kSceneRoi;
  for (int call = 0; call < 8; ++call) segmenter.Evolve(scene.image, phi0, roi, &phi);
  const double iou = IoU(phi, scene.object, roi);
  std::printf("[ figures  ] lambda 0.05, 50%% noise + sensor sigma 30: IoU %.4f after 8 calls from the truth\n", iou);
  EXPECT_GE(iou, 0.95);
}

TEST(Segmentation, TheEnergyDecreasesOverTheSteps) {
  const SyntheticScene scene = DrawScene(0.25, 8.0, 5);
  SegmentationOptions options;
  options.record_energy = true;
  options.iterations = 40;
  options.reinitialise_interval = 40;
  options.statistics_interval = 40;
  LevelSetSegmenter segmenter(options);
  ImageF phi0;
  segmenter.ShapeFromMask(scene.object, PixelRect::Whole(kWidth, kHeight), &phi0);
  ImageF phi = StartingLevelSet(&segmenter, scene.object, 3, 2, 2.0f);
  const SegmentationSummary& s = segmenter.Evolve(scene.image, phi0, kSceneRoi, &phi);
  ASSERT_EQ(s.energy_per_step.size(), 40u);
  int rises = 0;
  for (std::size_t i = 1; i < s.energy_per_step.size(); ++i) rises += s.energy_per_step[i] > s.energy_per_step[i - 1];
  std::printf("[ figures  ] energy %.1f -> %.1f over 40 steps, %d rises; %s\n", s.energy_per_step.front(),
              s.energy_per_step.back(), rises, s.BriefReport().c_str());
  EXPECT_LT(s.energy_per_step.back(), s.energy_per_step.front());
  // One band and one set of densities for the 40 steps: a descent of that energy.
  EXPECT_EQ(s.reinitialisations, 1);
  EXPECT_EQ(s.statistics_updates, 1);
  EXPECT_EQ(rises, 0);
}

TEST(Segmentation, TheStepStaysStableAndOneBeyondTheLimitIsRefused) {
  const SyntheticScene scene = DrawScene(0.25, 8.0, 6);
  LevelSetSegmenter segmenter;
  ImageF phi0;
  segmenter.ShapeFromMask(scene.object, PixelRect::Whole(kWidth, kHeight), &phi0);
  ImageF phi = StartingLevelSet(&segmenter, scene.object, -4, 3, 4.0f);
  double worst = 0.0;
  for (int call = 0; call < 10; ++call) {
    const SegmentationSummary& s = segmenter.Evolve(scene.image, phi0, kSceneRoi, &phi);
    EXPECT_TRUE(s.finite);
    worst = std::max(worst, s.max_abs_update);
  }
  for (float v : phi.data) ASSERT_TRUE(std::isfinite(v));
  // The data term alone moves Phi by at most dt clamp / (pi eps) = 0.4 px per step.
  std::printf("[ figures  ] largest change of Phi in one step over 10 calls: %.3f px\n", worst);
  EXPECT_LT(worst, 0.6) << "the largest change of one step, px";
  EXPECT_NEAR(StableTimeStep(SegmentationOptions()), M_PI / 6, 1e-12);  // the curvature term's pi eps / (4 nu)
  SegmentationOptions beyond;
  beyond.time_step = 1.5;
  EXPECT_THAT(ErrorOf([&] { beyond.Validate(); }), HasSubstr("SegmentationOptions.time_step = 1.5"));
  EXPECT_THAT(ErrorOf([&] { LevelSetSegmenter refused(beyond); }), HasSubstr("stability limit"));
}

TEST(Segmentation, NothingOutsideTheRoiChangesAndNoBufferIsReallocated) {
  const SyntheticScene scene = DrawScene(0.25, 8.0, 7);
  LevelSetSegmenter segmenter;
  ImageF phi0;
  segmenter.ShapeFromMask(scene.object, PixelRect::Whole(kWidth, kHeight), &phi0);
  ImageF phi = StartingLevelSet(&segmenter, scene.object, 2, 2, 3.0f);
  // Outside the roi: values the segmenter must neither read nor write (NaN would spread if read).
  const PixelRect roi{80, 60, 560, 440};  // through both objects
  for (int y = 0; y < kHeight; ++y) {
    for (int x = 0; x < kWidth; ++x) {
      if (!roi.Contains(x, y)) phi.At(x, y) = std::nanf("");
    }
  }
  segmenter.Evolve(scene.image, phi0, roi, &phi);
  const std::vector<const void*> buffers = segmenter.BufferAddresses();
  for (int call = 0; call < 3; ++call) {
    const SegmentationSummary& s = segmenter.Evolve(scene.image, phi0, roi, &phi);
    EXPECT_TRUE(s.finite);
  }
  segmenter.Evolve(scene.image, phi0, PixelRect{120, 80, 520, 400}, &phi);  // a smaller roi
  EXPECT_EQ(segmenter.BufferAddresses(), buffers);
  for (int y = 0; y < kHeight; ++y) {
    for (int x = 0; x < kWidth; ++x) {
      if (roi.Contains(x, y)) {
        ASSERT_TRUE(std::isfinite(phi.At(x, y))) << x << "," << y;
      } else {
        ASSERT_TRUE(std::isnan(phi.At(x, y))) << x << "," << y;
      }
    }
  }
}

TEST(Segmentation, BadSizesAndOptionsAreClearErrors) {
  LevelSetSegmenter segmenter;
  const ImageU8 image(40, 30, 3);
  ImageF phi(40, 30, 1), phi0(40, 31, 1);
  EXPECT_THAT(ErrorOf([&] { segmenter.Evolve(image, phi0, PixelRect::Whole(40, 30), &phi); }),
              HasSubstr("phi0 is 40x31x1, the image 40x30"));
  phi0.Resize(40, 30, 1);
  EXPECT_THAT(ErrorOf([&] { segmenter.Evolve(image, phi0, PixelRect{0, 0, 41, 30}, &phi); }),
              HasSubstr("not inside the image of 40x30"));
  SegmentationOptions options;
  options.band = 2;
  EXPECT_THAT(ErrorOf([&] { options.Validate(); }), HasSubstr("SegmentationOptions.band = 2: must be"));
}

TEST(Segmentation, AnRoiWithoutContourStaysAsItIs) {
  const SyntheticScene scene = DrawScene(0.25, 8.0, 8);
  for (const std::uint8_t value : {std::uint8_t{0}, std::uint8_t{255}}) {
    LevelSetSegmenter segmenter;
    const ImageU8 mask(kWidth, kHeight, 1, value);
    ImageF phi0;
    segmenter.ShapeFromMask(mask, kSceneRoi, &phi0);
    const float expected = value ? 60.0f : -60.0f;  // +-distance_clamp
    EXPECT_EQ(phi0.At(kSceneRoi.x0, kSceneRoi.y0), expected);
    EXPECT_EQ(phi0.At(kSceneRoi.x1 - 1, kSceneRoi.y1 - 1), expected);
    ImageF phi = phi0;
    const SegmentationSummary& s = segmenter.Evolve(scene.image, phi0, kSceneRoi, &phi);
    EXPECT_TRUE(s.finite);
    EXPECT_EQ(s.band_pixels, 0);
    EXPECT_EQ(s.inside_pixels, value ? static_cast<int>(kSceneRoi.area()) : 0);
  }
}

TEST(Segmentation, GrayImagesAndTinyRoisWork) {
  const SyntheticScene scene = DrawScene(0.25, 8.0, 9);
  ImageU8 gray(kWidth, kHeight, 1);
  for (std::size_t i = 0; i < gray.NumPixels(); ++i) gray.data[i] = scene.image.data[3 * i + 1];
  LevelSetSegmenter segmenter;
  ImageF phi0;
  segmenter.ShapeFromMask(scene.object, PixelRect::Whole(kWidth, kHeight), &phi0);
  ImageF phi = phi0;
  for (float& v : phi.data) v += 4.0f;
  for (int call = 0; call < 6; ++call) segmenter.Evolve(gray, phi0, kSceneRoi, &phi);
  EXPECT_GE(IoU(phi, scene.object, kSceneRoi), 0.95);
  // Rois of a pixel or a few, across the contour (the disc's left edge at x = 120).
  for (const PixelRect roi : {PixelRect{120, 250, 121, 251}, PixelRect{118, 248, 123, 252}, PixelRect{100, 250, 140, 251}}) {
    ImageF small = phi0;
    const SegmentationSummary& s = segmenter.Evolve(scene.image, phi0, roi, &small);
    EXPECT_TRUE(s.finite);
    for (float v : small.data) ASSERT_TRUE(std::isfinite(v));
  }
}

TEST(Segmentation, OptionsReadFromYamlByTheirDeclaredFields) {
  SegmentationOptions options;
  ReadOptions(YamlFile::Parse("nu: 2\nlambda: 0.1\nband: 6\niterations: 4\nrecord_energy: true\n", "seg.yaml").RootMap(),
              &options);
  EXPECT_EQ(options.nu, 2.0);
  EXPECT_EQ(options.lambda, 0.1);
  EXPECT_EQ(options.band, 6.0);
  EXPECT_EQ(options.iterations, 4);
  EXPECT_TRUE(options.record_energy);
  EXPECT_EQ(options.window_sigma, 10.0);  // absent: the default
  EXPECT_THAT(ErrorOf([] {
                SegmentationOptions o;
                ReadOptions(YamlFile::Parse("kappa: 1\n", "seg.yaml").RootMap(), &o);
              }),
              HasSubstr("kappa"));
}

// A simulated frame (the small preset's coarse subject, with trunk and arms, drawn at 640x480 in one
// camera) and its truth leg mask: the clean view and the same with 25% pixel noise.
struct SimulatedFrame {
  ImageU8 clean, noisy, legs;
};

SimulatedFrame RenderSimulatedFrame(int frame) {
  ScenarioOptions scenario = ScenarioForPreset(ScenarioPreset::kSmall);
  scenario.ring.num_cameras = 1;
  scenario.ring.image_width = 640;
  scenario.ring.image_height = 480;
  scenario.num_threads = 1;
  scenario.outputs.calibration = false;
  scenario.disturbances = ScenarioOptions::DefaultDisturbances(DisturbancePreset::kNoise25);
  const SessionScene scene(scenario);
  auto workspace = scene.NewWorkspace();
  RenderedView view;
  SimulatedFrame out;
  DisturbanceReport report;
  scene.RenderView(0, frame, workspace.get(), &view, &out.noisy, &report);
  out.clean = view.image;
  out.legs = view.leg_mask;
  return out;
}

// Phi from the leg mask grown by 6 px, Phi0 = the leg mask, the roi the legs' box grown by 20 px;
// the IoU with the leg mask after `calls` calls.
double LegIoUFromGrownMask(const ImageU8& image, const ImageU8& legs, int calls, SegmentationSummary* summary) {
  PixelRect box{legs.width, legs.height, 0, 0};
  for (int y = 0; y < legs.height; ++y) {
    for (int x = 0; x < legs.width; ++x) {
      if (legs.At(x, y)) box = {std::min(box.x0, x), std::min(box.y0, y), std::max(box.x1, x + 1), std::max(box.y1, y + 1)};
    }
  }
  EXPECT_FALSE(box.empty());
  const PixelRect roi = box.Grown(20, legs.width, legs.height);
  LevelSetSegmenter segmenter;
  ImageF phi0;
  segmenter.ShapeFromMask(legs, PixelRect::Whole(legs.width, legs.height), &phi0);
  ImageF phi = phi0;
  for (float& v : phi.data) v += 6.0f;  // a signed distance + 6: the mask grown by 6 px
  for (int call = 0; call < calls; ++call) *summary = segmenter.Evolve(image, phi0, roi, &phi);
  return IoU(phi, legs, roi);
}

TEST(Segmentation, SimulatedFrameFromTheGrownLegMaskComesBackToTheLegs) {
  const SimulatedFrame frame = RenderSimulatedFrame(2);
  for (const bool noisy : {false, true}) {
    SegmentationSummary summary;
    const double start = LegIoUFromGrownMask(noisy ? frame.noisy : frame.clean, frame.legs, 0, &summary);
    const double iou = LegIoUFromGrownMask(noisy ? frame.noisy : frame.clean, frame.legs, 6, &summary);
    std::printf("[ figures  ] simulated 640x480 frame, %s: IoU with the leg mask %.4f -> %.4f after 6 calls; %s\n",
                noisy ? "25% noise" : "clean", start, iou, summary.BriefReport().c_str());
    EXPECT_LT(start, 0.8);
    EXPECT_GE(iou, 0.9) << (noisy ? "25% noise" : "clean");
  }
}

}  // namespace
}  // namespace legtrack
