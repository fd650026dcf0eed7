#include "sim/disturbances.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "core/csv.h"
#include "core/cv_view.h"
#include "core/enum_names.h"
#include "core/error.h"

namespace legtrack {
namespace {

// One stream per disturbance (sim/random.h), so that switching one on or off leaves the others'
// draws unchanged.
constexpr std::uint64_t kStreamPixelNoise = 1;
constexpr std::uint64_t kStreamBoxes = 2;
constexpr std::uint64_t kStreamBars = 3;
constexpr std::uint64_t kStreamSensorNoise = 4;

std::string Bad(const std::string& option, double value, const std::string& range) {
  return "disturbance option '" + option + "' = " + FormatDouble(value) + ": allowed range " + range;
}

bool InRange(double value, double low, double high) { return value >= low && value <= high; }

ImageU8 EmptyMask(const ImageU8& image) { return ImageU8(image.width, image.height, 1, 0); }

}  // namespace

void DisturbanceOptions::Validate(const std::string& where) const {
  const std::string problem = Problem();
  if (!problem.empty()) ThrowInputError(where, problem, "Correct the disturbance options (sim/disturbances.h names each range)");
}

std::string DisturbanceOptions::Problem() const {
  if (!InRange(pixel_noise.fraction, 0.0, 1.0)) return Bad("pixel_noise.fraction", pixel_noise.fraction, "[0, 1]");

  if (boxes.count < 0) return Bad("boxes.count", boxes.count, ">= 0");
  if (!InRange(boxes.min_size, 1e-300, 1.0)) return Bad("boxes.min_size", boxes.min_size, "(0, 1] (fraction of the image size)");
  if (!InRange(boxes.max_size, boxes.min_size, 1.0)) {
    return Bad("boxes.max_size", boxes.max_size, "[boxes.min_size = " + FormatDouble(boxes.min_size) + ", 1]");
  }
  if (!InRange(boxes.min_gray, 0, 255)) return Bad("boxes.min_gray", boxes.min_gray, "0..255");
  if (!InRange(boxes.max_gray, boxes.min_gray, 255)) {
    return Bad("boxes.max_gray", boxes.max_gray, "boxes.min_gray .. 255");
  }

  if (bars.count < 0) return Bad("bars.count", bars.count, ">= 0");
  if (!InRange(bars.thickness, 1e-300, 1.0)) {
    return Bad("bars.thickness", bars.thickness,
               "(0, 1] (a fraction of the image height; a bar cannot be thicker than the image)");
  }
  if (!InRange(bars.min_row, 0.0, 1.0)) return Bad("bars.min_row", bars.min_row, "[0, 1] (fraction of the image height)");
  if (!InRange(bars.max_row, bars.min_row, 1.0)) return Bad("bars.max_row", bars.max_row, "[bars.min_row, 1]");
  if (!InRange(bars.min_gray, 0, 255)) return Bad("bars.min_gray", bars.min_gray, "0..255");
  if (!InRange(bars.max_gray, bars.min_gray, 255)) return Bad("bars.max_gray", bars.max_gray, "bars.min_gray .. 255");

  if (!InRange(dropout.begin_fraction, 0.0, 1.0)) {
    return Bad("dropout.begin_fraction", dropout.begin_fraction, "[0, 1] (fraction of the sequence)");
  }
  if (!InRange(dropout.end_fraction, dropout.begin_fraction, 1.0)) {
    return Bad("dropout.end_fraction", dropout.end_fraction, "[dropout.begin_fraction, 1]");
  }
  for (const std::string& camera : dropout.cameras) {
    if (camera.empty()) return "disturbance option 'dropout.cameras': a camera name is empty";
  }

  if (!(motion_blur.length_px >= 0.0) || !std::isfinite(motion_blur.length_px)) {
    return Bad("motion_blur.length_px", motion_blur.length_px, ">= 0 px");
  }
  if (motion_blur.length_px > 1000.0) return Bad("motion_blur.length_px", motion_blur.length_px, "[0, 1000] px");
  if (!std::isfinite(motion_blur.direction)) return Bad("motion_blur.direction", motion_blur.direction, "finite (radians)");
  if (!(sensor_noise.sigma >= 0.0) || !std::isfinite(sensor_noise.sigma)) {
    return Bad("sensor_noise.sigma", sensor_noise.sigma, ">= 0 gray levels");
  }
  return "";
}

namespace {

constexpr EnumName<DisturbancePreset> kDisturbancePresetNames[] = {
    {DisturbancePreset::kClean, "clean"},     {DisturbancePreset::kNoise25, "noise25"},
    {DisturbancePreset::kBoxes50, "boxes50"}, {DisturbancePreset::kBars3, "bars3"},
    {DisturbancePreset::kDropout, "dropout"},
};

}  // namespace

const char* DisturbancePresetToString(DisturbancePreset preset) { return EnumToName(kDisturbancePresetNames, preset); }

DisturbancePreset StringToDisturbancePreset(const std::string& name, const std::string& where) {
  if (name == "jumping") {
    ThrowInputError(where, "unknown disturbance preset 'jumping'",
                    "'jumping' is a motion preset (it chooses the motion; its images use noise25)");
  }
  return EnumFromName(kDisturbancePresetNames, name, where, "disturbance preset");
}

DisturbanceOptions DisturbancesForPreset(DisturbancePreset preset, const std::string& first_camera) {
  DisturbanceOptions options;
  if (preset == DisturbancePreset::kClean) return options;
  options.pixel_noise.fraction = 0.25;
  switch (preset) {
    case DisturbancePreset::kBoxes50:
      options.boxes.count = 50;
      break;
    case DisturbancePreset::kBars3:
      options.bars.count = 3;
      break;
    case DisturbancePreset::kDropout:
      options.dropout.cameras = {first_camera};
      options.dropout.begin_fraction = 0.75;
      options.dropout.end_fraction = 1.0;
      break;
    default:
      break;
  }
  return options;
}

// ---------------------------------------------------------------------------------------------------
// Steps

ImageU8 ReplacePixelsWithNoise(const PixelNoiseOptions& options, SeededRandom* random, ImageU8* image) {
  ImageU8 mask = EmptyMask(*image);
  const std::size_t n = image->NumPixels();
  const std::size_t k = static_cast<std::size_t>(std::llround(options.fraction * static_cast<double>(n)));
  if (k == 0) return mask;
  // Partial Fisher-Yates: the first k entries become a uniform random k-subset of the pixels.
  std::vector<std::uint32_t> order(n);
  std::iota(order.begin(), order.end(), 0u);
  for (std::size_t i = 0; i < k; ++i) {
    const std::size_t j = static_cast<std::size_t>(random->UniformInt(static_cast<std::int64_t>(i), static_cast<std::int64_t>(n - 1)));
    std::swap(order[i], order[j]);
  }
  const int channels = image->channels;
  for (std::size_t i = 0; i < k; ++i) {
    const std::size_t pixel = order[i];
    std::uint8_t* p = image->data.data() + pixel * channels;
    const std::uint64_t bits = random->Next();
    if (options.per_channel) {
      for (int c = 0; c < channels; ++c) p[c] = static_cast<std::uint8_t>(bits >> (8 * c));
    } else {
      for (int c = 0; c < channels; ++c) p[c] = static_cast<std::uint8_t>(bits);
    }
    mask.data[pixel] = 255;
  }
  return mask;
}

std::vector<PixelBox> DrawBoxes(const BoxOcclusionOptions& options, int width, int height, SeededRandom* random) {
  std::vector<PixelBox> boxes;
  boxes.reserve(options.count);
  for (int i = 0; i < options.count; ++i) {
    const int box_width = std::max(1, static_cast<int>(std::lround(random->Uniform(options.min_size, options.max_size) * width)));
    const int box_height = std::max(1, static_cast<int>(std::lround(random->Uniform(options.min_size, options.max_size) * height)));
    const int x = static_cast<int>(random->UniformInt(1 - box_width, width - 1));
    const int y = static_cast<int>(random->UniformInt(1 - box_height, height - 1));
    PixelBox box;
    box.x0 = std::max(0, x);
    box.y0 = std::max(0, y);
    box.x1 = std::min(width, x + box_width);
    box.y1 = std::min(height, y + box_height);
    box.gray = static_cast<std::uint8_t>(random->UniformInt(options.min_gray, options.max_gray));
    boxes.push_back(box);
  }
  return boxes;
}

std::vector<PixelBox> DrawBars(const BarOcclusionOptions& options, int width, int height, SeededRandom* random) {
  std::vector<PixelBox> bars;
  const int thickness = std::clamp(static_cast<int>(std::lround(options.thickness * height)), 1, height);
  for (int i = 0; i < options.count; ++i) {
    const double centre = random->Uniform(options.min_row, options.max_row) * height;
    PixelBox bar;
    bar.x0 = 0;
    bar.x1 = width;
    bar.y0 = std::clamp(static_cast<int>(std::lround(centre - 0.5 * thickness)), 0, height - thickness);
    bar.y1 = bar.y0 + thickness;
    bar.gray = static_cast<std::uint8_t>(random->UniformInt(options.min_gray, options.max_gray));
    bars.push_back(bar);
  }
  return bars;
}

ImageU8 PaintBoxes(const std::vector<PixelBox>& boxes, ImageU8* image) {
  ImageU8 mask = EmptyMask(*image);
  const int channels = image->channels;
  for (const PixelBox& box : boxes) {
    for (int y = std::max(0, box.y0); y < std::min(image->height, box.y1); ++y) {
      std::uint8_t* row = image->Row(y);
      std::uint8_t* mask_row = mask.Row(y);
      for (int x = std::max(0, box.x0); x < std::min(image->width, box.x1); ++x) {
        for (int c = 0; c < channels; ++c) row[x * channels + c] = box.gray;
        mask_row[x] = 255;
      }
    }
  }
  return mask;
}

DropoutFrames DropoutFrameRange(const DropoutOptions& options, int num_frames) {
  return {static_cast<int>(std::floor(options.begin_fraction * num_frames)),
          static_cast<int>(std::floor(options.end_fraction * num_frames))};
}

bool IsDroppedOut(const DropoutOptions& options, const std::string& camera, int frame, int num_frames) {
  if (std::find(options.cameras.begin(), options.cameras.end(), camera) == options.cameras.end()) return false;
  const DropoutFrames range = DropoutFrameRange(options, num_frames);
  return frame >= range.begin && frame < range.end;
}

ImageU8 RemovePerson(const ImageU8& person_mask, const ImageU8& background, ImageU8* image) {
  LEGTRACK_CHECK(person_mask.channels == 1 && person_mask.width == image->width && person_mask.height == image->height)
      << "person mask shape";
  LEGTRACK_CHECK(background.SameShape(*image)) << "background shape";
  ImageU8 mask = EmptyMask(*image);
  const int channels = image->channels;
  for (std::size_t i = 0; i < image->NumPixels(); ++i) {
    if (person_mask.data[i] == 0) continue;
    for (int c = 0; c < channels; ++c) image->data[i * channels + c] = background.data[i * channels + c];
    mask.data[i] = 255;
  }
  return mask;
}

std::vector<float> MotionBlurKernel(double length_px, double direction, int* size) {
  if (!(length_px >= 1.0)) {
    *size = 1;
    return {1.0f};
  }
  const int half = static_cast<int>(std::ceil(0.5 * length_px)) + 1;
  *size = 2 * half + 1;
  std::vector<double> kernel(static_cast<std::size_t>(*size) * *size, 0.0);
  const double dx = std::cos(direction), dy = std::sin(direction);
  const int samples = static_cast<int>(std::ceil(8.0 * length_px)) + 1;
  for (int s = 0; s < samples; ++s) {
    const double t = length_px * (static_cast<double>(s) / (samples - 1) - 0.5);
    const double x = half + t * dx, y = half + t * dy;
    const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
    const double fx = x - x0, fy = y - y0;
    kernel[y0 * *size + x0] += (1 - fx) * (1 - fy);
    kernel[y0 * *size + x0 + 1] += fx * (1 - fy);
    kernel[(y0 + 1) * *size + x0] += (1 - fx) * fy;
    kernel[(y0 + 1) * *size + x0 + 1] += fx * fy;
  }
  const double sum = std::accumulate(kernel.begin(), kernel.end(), 0.0);
  std::vector<float> result(kernel.size());
  for (std::size_t i = 0; i < kernel.size(); ++i) result[i] = static_cast<float>(kernel[i] / sum);
  return result;
}

void ApplyMotionBlur(const MotionBlurOptions& options, ImageU8* image) {
  int size = 1;
  std::vector<float> kernel = MotionBlurKernel(options.length_px, options.direction, &size);
  if (size == 1) return;
  const cv::Mat kernel_mat(size, size, CV_32F, kernel.data());
  cv::Mat mat = CvView(*image);
  cv::Mat blurred;
  cv::filter2D(mat, blurred, -1, kernel_mat, cv::Point(-1, -1), 0.0, cv::BORDER_REFLECT_101);
  blurred.copyTo(mat);
}

void AddSensorNoise(const SensorNoiseOptions& options, SeededRandom* random, ImageU8* image) {
  if (options.sigma == 0.0) return;
  for (std::uint8_t& value : image->data) {
    const double noisy = std::nearbyint(value + random->Normal(0.0, options.sigma));
    value = static_cast<std::uint8_t>(std::clamp(noisy, 0.0, 255.0));
  }
}

// ---------------------------------------------------------------------------------------------------
// All of them

DisturbanceReport ApplyDisturbances(const DisturbanceOptions& options, const DisturbanceFrame& frame,
                                    ImageU8* image) {
  options.Validate("ApplyDisturbances");
  LEGTRACK_CHECK(image != nullptr && image->IsValid()) << "invalid image";
  LEGTRACK_CHECK(frame.num_frames >= 1 && frame.frame >= 0) << "frame " << frame.frame << " of " << frame.num_frames;
  const auto stream = [&](std::uint64_t id, bool every_frame) {
    return SeededRandom(DeriveSeed(options.random_seed, frame.camera, every_frame ? kEveryFrame : frame.frame, id));
  };

  DisturbanceReport report;
  if (IsDroppedOut(options.dropout, frame.camera, frame.frame, frame.num_frames)) {
    const bool has_mask = frame.person_mask != nullptr && frame.person_mask->channels == 1 &&
                          frame.person_mask->width == image->width && frame.person_mask->height == image->height;
    const bool has_background = frame.background != nullptr && frame.background->SameShape(*image);
    if (!has_mask || !has_background) {
      ThrowInputError("camera '" + frame.camera + "' frame " + std::to_string(frame.frame),
                      "the dropout needs the person's mask and the background image of this view",
                      "Pass DisturbanceFrame::person_mask (1 channel) and background, both the image's size");
    }
    report.dropout_mask = RemovePerson(*frame.person_mask, *frame.background, image);
    report.person_removed = true;
  }
  if (options.motion_blur.length_px >= 1.0) ApplyMotionBlur(options.motion_blur, image);
  if (options.sensor_noise.sigma > 0.0) {
    SeededRandom random = stream(kStreamSensorNoise, false);
    AddSensorNoise(options.sensor_noise, &random, image);
  }
  if (options.bars.count > 0) {
    SeededRandom random = stream(kStreamBars, true);  // enduring: the same draw in every frame
    report.bars = DrawBars(options.bars, image->width, image->height, &random);
    report.bar_mask = PaintBoxes(report.bars, image);
  }
  if (options.boxes.count > 0) {
    SeededRandom random = stream(kStreamBoxes, false);
    report.boxes = DrawBoxes(options.boxes, image->width, image->height, &random);
    report.box_mask = PaintBoxes(report.boxes, image);
  }
  if (options.pixel_noise.fraction > 0.0) {
    SeededRandom random = stream(kStreamPixelNoise, false);
    report.noise_mask = ReplacePixelsWithNoise(options.pixel_noise, &random, image);
  }
  return report;
}

}  // namespace legtrack
