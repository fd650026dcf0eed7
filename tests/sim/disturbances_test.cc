#include "sim/disturbances.h"

#include <algorithm>
#include <cmath>
#include <thread>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/error.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

using ::legtrack::test::ErrorOf;
using ::testing::HasSubstr;

// A rendered-looking frame: smooth gradient background and a dark "person" rectangle, with the
// matching mask and background.
struct Scene {
  ImageU8 image;
  ImageU8 background;
  ImageU8 mask;
};

Scene MakeScene(int width, int height, int channels) {
  Scene scene;
  scene.background = ImageU8(width, height, channels);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      for (int c = 0; c < channels; ++c) {
        scene.background.At(x, y, c) = static_cast<std::uint8_t>(60 + (x * 120) / width + (y * 60) / height + 10 * c);
      }
    }
  }
  scene.image = scene.background;
  scene.mask = ImageU8(width, height, 1, 0);
  for (int y = height / 4; y < 3 * height / 4; ++y) {
    for (int x = 2 * width / 5; x < 3 * width / 5; ++x) {
      scene.mask.At(x, y) = 255;
      for (int c = 0; c < channels; ++c) scene.image.At(x, y, c) = 20;
    }
  }
  return scene;
}

double MaskFraction(const ImageU8& mask) {
  return static_cast<double>(std::count_if(mask.data.begin(), mask.data.end(), [](std::uint8_t v) { return v != 0; })) /
         mask.NumPixels();
}

// Fraction of pixels where any channel differs.
double ChangedFraction(const ImageU8& a, const ImageU8& b) {
  std::size_t changed = 0;
  for (std::size_t i = 0; i < a.NumPixels(); ++i) {
    for (int c = 0; c < a.channels; ++c) {
      if (a.data[i * a.channels + c] != b.data[i * b.channels + c]) {
        ++changed;
        break;
      }
    }
  }
  return static_cast<double>(changed) / a.NumPixels();
}

DisturbanceFrame Frame(const std::string& camera, int frame, int num_frames = 100) {
  DisturbanceFrame f;
  f.camera = camera;
  f.frame = frame;
  f.num_frames = num_frames;
  return f;
}

TEST(Disturbances, PixelNoiseReplacesTheFractionItPromises) {
  for (int channels : {1, 3}) {
    for (bool per_channel : {false, true}) {
      const Scene scene = MakeScene(640, 480, channels);
      ImageU8 image = scene.image;
      DisturbanceOptions options = DisturbancesForPreset(DisturbancePreset::kNoise25);
      options.pixel_noise.per_channel = per_channel;
      const DisturbanceReport report = ApplyDisturbances(options, Frame("cam1", 3), &image);
      // Exactly round(0.25 * N) pixels replaced.
      EXPECT_EQ(MaskFraction(report.noise_mask), 0.25);
      // On the image: a replaced pixel keeps its value only when the random value happens to equal
      // it (1/256 per channel draw), so 25% x (1 - 1/256) change, within 0.5%.
      const double p_same = per_channel ? std::pow(1.0 / 256.0, channels) : 1.0 / 256.0;
      EXPECT_NEAR(ChangedFraction(image, scene.image), 0.25 * (1.0 - p_same), 0.005);
      // Nothing outside the mask changed.
      for (std::size_t i = 0; i < image.NumPixels(); ++i) {
        if (report.noise_mask.data[i] != 0) continue;
        for (int c = 0; c < channels; ++c) ASSERT_EQ(image.data[i * channels + c], scene.image.data[i * channels + c]);
      }
      // Replaced values are uniform over 0..255: mean ~127.5.
      double sum = 0;
      std::size_t n = 0;
      for (std::size_t i = 0; i < image.NumPixels(); ++i) {
        if (report.noise_mask.data[i] != 0) sum += image.data[i * channels], ++n;
      }
      EXPECT_NEAR(sum / n, 127.5, 1.5);
      if (channels == 3 && !per_channel) {
        for (std::size_t i = 0; i < image.NumPixels(); ++i) {
          if (report.noise_mask.data[i] == 0) continue;
          ASSERT_EQ(image.data[3 * i], image.data[3 * i + 1]);  // gray noise
          ASSERT_EQ(image.data[3 * i], image.data[3 * i + 2]);
        }
      }
    }
  }
  // The extremes.
  ImageU8 image = MakeScene(64, 48, 1).image;
  SeededRandom random(1);
  EXPECT_EQ(MaskFraction(ReplacePixelsWithNoise({1.0, false}, &random, &image)), 1.0);
  EXPECT_EQ(MaskFraction(ReplacePixelsWithNoise({0.0, false}, &random, &image)), 0.0);
}

TEST(Disturbances, BoxesAreRedrawnEachFrameAndCoverWhatTheyReport) {
  const Scene scene = MakeScene(640, 480, 3);
  DisturbanceOptions options;
  options.boxes.count = 50;
  ImageU8 a = scene.image, b = scene.image;
  const DisturbanceReport ra = ApplyDisturbances(options, Frame("cam1", 10), &a);
  const DisturbanceReport rb = ApplyDisturbances(options, Frame("cam1", 11), &b);
  ASSERT_EQ(ra.boxes.size(), 50u);
  EXPECT_NE(ra.boxes, rb.boxes);
  EXPECT_NE(a, b);
  // The mask is the union of the reported boxes, and each box's last-painted pixels have its gray.
  ImageU8 expected(640, 480, 1, 0);
  for (const PixelBox& box : ra.boxes) {
    EXPECT_GE(box.x0, 0);
    EXPECT_LE(box.x1, 640);
    EXPECT_LT(box.x0, box.x1);
    EXPECT_LT(box.y0, box.y1);
    // Sizes within [0.02, 0.12] of the image (boxes cut by the border are smaller).
    EXPECT_LE(box.x1 - box.x0, std::lround(0.12 * 640));
    EXPECT_LE(box.y1 - box.y0, std::lround(0.12 * 480));
    for (int y = box.y0; y < box.y1; ++y)
      for (int x = box.x0; x < box.x1; ++x) expected.At(x, y) = 255;
  }
  EXPECT_EQ(ra.box_mask, expected);
  const PixelBox& top = ra.boxes.back();
  EXPECT_EQ(a.At(top.x0, top.y0, 0), top.gray);
  EXPECT_EQ(a.At(top.x1 - 1, top.y1 - 1, 2), top.gray);
  EXPECT_EQ(ChangedFraction(a, scene.image) <= MaskFraction(ra.box_mask), true);
  // 50 boxes of the default sizes cover roughly a fifth of the image.
  EXPECT_GT(MaskFraction(ra.box_mask), 0.08);
  EXPECT_LT(MaskFraction(ra.box_mask), 0.40);
  // Gray values spread over 0..255.
  int min_gray = 255, max_gray = 0;
  for (const PixelBox& box : ra.boxes) min_gray = std::min<int>(min_gray, box.gray), max_gray = std::max<int>(max_gray, box.gray);
  EXPECT_LT(min_gray, 60);
  EXPECT_GT(max_gray, 195);
}

TEST(Disturbances, BarsEndureOverFramesAndDifferBetweenCameras) {
  const Scene scene = MakeScene(640, 480, 1);
  DisturbanceOptions options = DisturbancesForPreset(DisturbancePreset::kBars3);
  options.pixel_noise.fraction = 0.0;  // the bars alone, to compare whole images
  std::vector<ImageU8> frames;
  std::vector<PixelBox> first_bars;
  for (int frame : {0, 1, 50, 99}) {
    ImageU8 image = scene.image;
    const DisturbanceReport report = ApplyDisturbances(options, Frame("cam2", frame), &image);
    ASSERT_EQ(report.bars.size(), 3u);
    if (frames.empty()) first_bars = report.bars;
    EXPECT_EQ(report.bars, first_bars);
    frames.push_back(image);
  }
  for (const ImageU8& image : frames) EXPECT_EQ(image, frames[0]);
  for (const PixelBox& bar : first_bars) {
    EXPECT_EQ(bar.x0, 0);
    EXPECT_EQ(bar.x1, 640);
    EXPECT_EQ(bar.y1 - bar.y0, std::lround(0.06 * 480));
    EXPECT_GE(bar.gray, 96);
    EXPECT_LE(bar.gray, 160);
    for (int x = 0; x < 640; x += 37) EXPECT_EQ(frames[0].At(x, bar.y0), bar.gray);
  }
  ImageU8 other = scene.image;
  EXPECT_NE(ApplyDisturbances(options, Frame("cam3", 0), &other).bars, first_bars);
  // With the preset's pixel noise the bars stay, the noise changes.
  const DisturbanceOptions preset = DisturbancesForPreset(DisturbancePreset::kBars3);
  ImageU8 a = scene.image, b = scene.image;
  const DisturbanceReport ra = ApplyDisturbances(preset, Frame("cam2", 0), &a);
  const DisturbanceReport rb = ApplyDisturbances(preset, Frame("cam2", 1), &b);
  EXPECT_EQ(ra.bar_mask, rb.bar_mask);
  EXPECT_NE(ra.noise_mask, rb.noise_mask);
}

TEST(Disturbances, DropoutRemovesThePersonOnlyInTheChosenCamerasAndFrames) {
  const Scene scene = MakeScene(320, 240, 3);
  const DisturbanceOptions options = [] {
    DisturbanceOptions o = DisturbancesForPreset(DisturbancePreset::kDropout, "cam1");
    o.pixel_noise.fraction = 0.0;
    return o;
  }();
  ASSERT_EQ(options.dropout.cameras, std::vector<std::string>{"cam1"});
  const int num_frames = 40;  // last quarter: frames 30..39
  for (const std::string camera : {"cam1", "cam2"}) {
    for (int frame = 0; frame < num_frames; ++frame) {
      DisturbanceFrame f = Frame(camera, frame, num_frames);
      f.person_mask = &scene.mask;
      f.background = &scene.background;
      ImageU8 image = scene.image;
      const DisturbanceReport report = ApplyDisturbances(options, f, &image);
      const bool expect_removed = camera == "cam1" && frame >= 30;
      ASSERT_EQ(report.person_removed, expect_removed) << camera << " frame " << frame;
      if (expect_removed) {
        EXPECT_EQ(image, scene.background);
        EXPECT_EQ(report.dropout_mask, scene.mask);
      } else {
        EXPECT_EQ(image, scene.image);
        EXPECT_TRUE(report.dropout_mask.empty());
      }
    }
  }
  EXPECT_FALSE(IsDroppedOut(options.dropout, "cam1", 29, num_frames));
  EXPECT_TRUE(IsDroppedOut(options.dropout, "cam1", 30, num_frames));
  const DropoutFrames range = DropoutFrameRange(options.dropout, num_frames);
  EXPECT_EQ(range.begin, 30);
  EXPECT_EQ(range.end, 40);
  // Without a mask the dropout cannot work: an error naming the camera and frame.
  ImageU8 image = scene.image;
  EXPECT_THAT(ErrorOf([&] { ApplyDisturbances(options, Frame("cam1", 35, num_frames), &image); }),
              HasSubstr("camera 'cam1' frame 35: the dropout needs the person's mask"));
}

TEST(Disturbances, DropoutFrameRangeFloorsBothFractions) {
  DropoutOptions options;
  options.begin_fraction = 0.25;
  options.end_fraction = 0.6;
  DropoutFrames range = DropoutFrameRange(options, 10);  // 2.5 -> 2, 6.0 -> 6
  EXPECT_EQ(range.begin, 2);
  EXPECT_EQ(range.end, 6);
  range = DropoutFrameRange(options, 7);  // 1.75 -> 1, 4.2 -> 4
  EXPECT_EQ(range.begin, 1);
  EXPECT_EQ(range.end, 4);
  options.cameras = {"cam1"};
  for (int frame = 0; frame < 7; ++frame) {
    EXPECT_EQ(IsDroppedOut(options, "cam1", frame, 7), frame >= 1 && frame < 4) << frame;
  }
  // Fractions that round to the same frame: an empty range, nothing dropped.
  options.begin_fraction = 0.5;
  options.end_fraction = 0.55;
  range = DropoutFrameRange(options, 4);
  EXPECT_EQ(range.begin, range.end);
  for (int frame = 0; frame < 4; ++frame) EXPECT_FALSE(IsDroppedOut(options, "cam1", frame, 4));
}

TEST(Disturbances, MotionBlurKernelIsALineOfTheGivenLength) {
  int size = 0;
  const std::vector<float> identity = MotionBlurKernel(0.5, 0.0, &size);
  EXPECT_EQ(size, 1);
  EXPECT_EQ(identity, std::vector<float>{1.0f});
  for (double direction : {0.0, 0.7, 3.14159265358979 / 2}) {
    const std::vector<float> kernel = MotionBlurKernel(9.0, direction, &size);
    ASSERT_EQ(size % 2, 1);
    double sum = 0, mx = 0, my = 0, along2 = 0, across2 = 0;
    const int half = size / 2;
    for (int y = 0; y < size; ++y) {
      for (int x = 0; x < size; ++x) {
        const double w = kernel[y * size + x];
        sum += w;
        mx += w * (x - half);
        my += w * (y - half);
        const double along = (x - half) * std::cos(direction) + (y - half) * std::sin(direction);
        const double across = -(x - half) * std::sin(direction) + (y - half) * std::cos(direction);
        along2 += w * along * along;
        across2 += w * across * across;
      }
    }
    EXPECT_NEAR(sum, 1.0, 1e-6);
    EXPECT_NEAR(mx, 0.0, 1e-5);  // centred
    EXPECT_NEAR(my, 0.0, 1e-5);
    // A uniform segment of length L has variance L^2 / 12 along it (plus the splat's ~1/6 px^2).
    EXPECT_NEAR(along2, 81.0 / 12.0 + 1.0 / 6.0, 0.25);
    EXPECT_LT(across2, 0.35);
  }
  // Blurring a vertical edge horizontally spreads it over ~L pixels; a horizontal blur leaves a
  // horizontal edge alone.
  ImageU8 edge(64, 32, 1, 0);
  for (int y = 0; y < 32; ++y)
    for (int x = 32; x < 64; ++x) edge.At(x, y) = 200;
  ImageU8 blurred = edge;
  ApplyMotionBlur({9.0, 0.0}, &blurred);
  int ramp = 0;
  for (int x = 0; x < 64; ++x) ramp += blurred.At(x, 16) > 5 && blurred.At(x, 16) < 195;
  EXPECT_GE(ramp, 7);
  EXPECT_LE(ramp, 10);
  ImageU8 rows(64, 32, 1, 0);
  for (int y = 16; y < 32; ++y)
    for (int x = 0; x < 64; ++x) rows.At(x, y) = 200;
  ImageU8 rows_blurred = rows;
  ApplyMotionBlur({9.0, 0.0}, &rows_blurred);
  EXPECT_EQ(rows_blurred, rows);
}

TEST(Disturbances, SensorNoiseHasTheRequestedSigma) {
  ImageU8 image(320, 240, 3, 128);
  DisturbanceOptions options;
  options.sensor_noise.sigma = 3.0;
  ApplyDisturbances(options, Frame("cam1", 0), &image);
  double sum = 0, sum2 = 0;
  for (std::uint8_t v : image.data) sum += v - 128.0, sum2 += (v - 128.0) * (v - 128.0);
  const double n = image.data.size();
  EXPECT_NEAR(sum / n, 0.0, 0.05);
  EXPECT_NEAR(std::sqrt(sum2 / n), std::sqrt(9.0 + 1.0 / 12.0), 0.05);  // plus rounding
}

TEST(Disturbances, SameSeedIsByteIdenticalInAnyThreadOrderAndAnotherSeedDiffers) {
  const Scene scene = MakeScene(320, 240, 3);
  DisturbanceOptions options = DisturbancesForPreset(DisturbancePreset::kBoxes50);
  options.bars.count = 3;
  options.sensor_noise.sigma = 2.0;
  options.motion_blur.length_px = 3.0;
  options.random_seed = 77;
  const std::vector<std::string> cameras = {"cam1", "cam2", "cam3", "cam4"};
  const int num_frames = 6;
  const auto render = [&](const std::string& camera, int frame, const DisturbanceOptions& o) {
    ImageU8 image = scene.image;
    ApplyDisturbances(o, Frame(camera, frame, num_frames), &image);
    return image;
  };
  // Sequential, in order.
  std::vector<ImageU8> sequential;
  for (const std::string& camera : cameras)
    for (int frame = 0; frame < num_frames; ++frame) sequential.push_back(render(camera, frame, options));
  // Two threads, each taking every other job in reverse order.
  std::vector<ImageU8> threaded(sequential.size());
  const int jobs = static_cast<int>(sequential.size());
  std::vector<std::thread> threads;
  for (int t = 0; t < 2; ++t) {
    threads.emplace_back([&, t] {
      for (int job = jobs - 1 - t; job >= 0; job -= 2) {
        threaded[job] = render(cameras[job / num_frames], job % num_frames, options);
      }
    });
  }
  for (std::thread& thread : threads) thread.join();
  for (int job = 0; job < jobs; ++job) EXPECT_EQ(threaded[job], sequential[job]) << "job " << job;
  // Frames and cameras differ from each other; another seed differs everywhere.
  EXPECT_NE(sequential[0], sequential[1]);
  EXPECT_NE(sequential[0], sequential[num_frames]);
  DisturbanceOptions other = options;
  other.random_seed = 78;
  EXPECT_NE(render("cam1", 0, other), sequential[0]);
  // One disturbance's draws do not depend on whether another is on.
  DisturbanceOptions boxes_only;
  boxes_only.boxes.count = 50;
  boxes_only.random_seed = 77;
  ImageU8 image = scene.image;
  ImageU8 image_all = scene.image;
  EXPECT_EQ(ApplyDisturbances(boxes_only, Frame("cam2", 4, num_frames), &image).boxes,
            ApplyDisturbances(options, Frame("cam2", 4, num_frames), &image_all).boxes);
}

TEST(Disturbances, PresetsMatchThePaperAndTheirNamesRoundTrip) {
  for (DisturbancePreset preset : {DisturbancePreset::kClean, DisturbancePreset::kNoise25, DisturbancePreset::kBoxes50,
                                   DisturbancePreset::kBars3, DisturbancePreset::kDropout}) {
    EXPECT_EQ(StringToDisturbancePreset(DisturbancePresetToString(preset)), preset);
    EXPECT_EQ(DisturbancesForPreset(preset).Problem(), "");
  }
  const DisturbanceOptions clean = DisturbancesForPreset(DisturbancePreset::kClean);
  ImageU8 image = MakeScene(64, 48, 3).image;
  const ImageU8 before = image;
  ApplyDisturbances(clean, Frame("cam1", 0), &image);
  EXPECT_EQ(image, before);
  EXPECT_EQ(DisturbancesForPreset(DisturbancePreset::kNoise25).pixel_noise.fraction, 0.25);
  EXPECT_EQ(DisturbancesForPreset(DisturbancePreset::kBoxes50).boxes.count, 50);
  EXPECT_EQ(DisturbancesForPreset(DisturbancePreset::kBars3).bars.count, 3);
  const DisturbanceOptions dropout = DisturbancesForPreset(DisturbancePreset::kDropout, "left");
  EXPECT_EQ(dropout.dropout.cameras, std::vector<std::string>{"left"});
  EXPECT_EQ(dropout.dropout.begin_fraction, 0.75);
  EXPECT_EQ(dropout.dropout.end_fraction, 1.0);
  EXPECT_THAT(ErrorOf([] { StringToDisturbancePreset("jumping", "scenario.yaml:4:12"); }),
              HasSubstr("scenario.yaml:4:12: unknown disturbance preset 'jumping'. 'jumping' is a motion preset"));
  EXPECT_THROW(StringToDisturbancePreset("noise"), InputError);
}

TEST(Disturbances, ImpossibleOptionsNameTheOptionAndTheAllowedRange) {
  const auto message = [](auto change) {
    DisturbanceOptions options;
    change(options);
    ImageU8 image(16, 16, 1);
    return ErrorOf([&] { ApplyDisturbances(options, Frame("cam1", 0), &image); });
  };
  EXPECT_THAT(message([](DisturbanceOptions& o) { o.pixel_noise.fraction = 1.25; }),
              HasSubstr("disturbance option 'pixel_noise.fraction' = 1.25: allowed range [0, 1]"));
  EXPECT_THAT(message([](DisturbanceOptions& o) { o.pixel_noise.fraction = -0.1; }),
              HasSubstr("'pixel_noise.fraction' = -0.1: allowed range [0, 1]"));
  EXPECT_THAT(message([](DisturbanceOptions& o) { o.boxes.count = -1; }), HasSubstr("'boxes.count' = -1: allowed range >= 0"));
  EXPECT_THAT(message([](DisturbanceOptions& o) { o.bars.count = -3; }), HasSubstr("'bars.count' = -3"));
  EXPECT_THAT(message([](DisturbanceOptions& o) { o.bars.thickness = 1.5; }),
              HasSubstr("'bars.thickness' = 1.5: allowed range (0, 1] (a fraction of the image height; a bar cannot be "
                        "thicker than the image)"));
  EXPECT_THAT(message([](DisturbanceOptions& o) { o.boxes.max_size = 0.01; }), HasSubstr("'boxes.max_size' = 0.01"));
  EXPECT_THAT(message([](DisturbanceOptions& o) { o.boxes.max_gray = 300; }), HasSubstr("'boxes.max_gray' = 300"));
  EXPECT_THAT(message([](DisturbanceOptions& o) { o.dropout.begin_fraction = 1.5; }),
              HasSubstr("'dropout.begin_fraction' = 1.5"));
  EXPECT_THAT(message([](DisturbanceOptions& o) { o.sensor_noise.sigma = -1; }), HasSubstr("'sensor_noise.sigma' = -1"));
  EXPECT_THAT(message([](DisturbanceOptions& o) { o.motion_blur.length_px = -2; }), HasSubstr("'motion_blur.length_px' = -2"));
  EXPECT_EQ(DisturbanceOptions().Problem(), "");
}

}  // namespace
}  // namespace legtrack
