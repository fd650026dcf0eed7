// The paper's image disturbances (section 4 and figures 4, 5), applied to rendered 8-bit frames:
//
//   pixel noise   "we replaced 25% of all pixels by a uniform random value"
//   boxes         "box-shaped occlusions of random size and gray value ... randomly distributed",
//                 "50 varying rectangles with random position, size, and gray value": redrawn in
//                 every frame
//   bars          "enduring horizontal stripes", "three enduring gray bars": the same in every frame;
//                 each camera has its own placement, fixed over the sequence
//   dropout       "for the last quarter of the sequence, the person is not visible in the first
//                 camera": the person's pixels are replaced by the background
//
// plus two physical ones the simulator needs: motion blur (a linear kernel) and sensor noise
// (Gaussian). Each option's preset value is the paper's; DisturbancesForPreset gives the paper's
// scenarios by name.
//
// Randomness: every draw comes from a generator seeded by DeriveSeed(random_seed, camera name,
// frame, stream) (sim/random.h), with one stream per disturbance. The same options, camera and frame
// give byte-identical images whatever the order in which threads process frames; a different
// random_seed gives different images.
//
// Images: core/image.h (8-bit, 1 channel gray or 3 channels BGR, pixel centres at integer
// coordinates). Masks are 1-channel images, 255 where the disturbance wrote the pixel, 0 elsewhere.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/image.h"
#include "sim/random.h"

namespace legtrack {

struct PixelNoiseOptions {
  // Fraction of the image's pixels replaced by uniform random values, in [0, 1]. Exactly
  // round(fraction * width * height) distinct pixels are chosen. Paper: 0.25.
  double fraction = 0.0;
  // false: a replaced pixel gets one uniform value in 0..255 in all its channels (gray noise, as on
  // the paper's figures); true: an independent value per channel. No effect on gray images.
  bool per_channel = false;
};

struct BoxOcclusionOptions {
  // Number of boxes per frame, >= 0, each redrawn in every frame. Paper: 50.
  int count = 0;
  // Box width as a fraction of the image width and box height as a fraction of the image height,
  // each drawn uniformly in [min_size, max_size]; 0 < min_size <= max_size <= 1. The defaults give
  // boxes of 13-77 px by 10-58 px at 640x480; 50 of them cover about a fifth of the image.
  double min_size = 0.02;
  double max_size = 0.12;
  // Gray value of each box, uniform integer in [min_gray, max_gray], 0 <= min_gray <= max_gray <= 255.
  int min_gray = 0;
  int max_gray = 255;
};

struct BarOcclusionOptions {
  // Number of horizontal bars, >= 0, the same in every frame of a camera. Paper: 3.
  int count = 0;
  // Bar thickness as a fraction of the image height, (0, 1] (0.06: 29 px at 480 rows).
  double thickness = 0.06;
  // The bars' centre rows are uniform in [min_row, max_row] (fractions of the image height,
  // 0 <= min_row <= max_row <= 1): the default keeps them off the image's top and bottom tenth, over
  // the subject rather than the floor or the ceiling.
  double min_row = 0.1;
  double max_row = 0.9;
  // Gray value of each bar, uniform integer in [min_gray, max_gray] (0..255): mid gray, as in the
  // paper's figure 5.
  int min_gray = 96;
  int max_gray = 160;
};

struct DropoutOptions {
  // Cameras (by name) to which the person is invisible over the frame range. Empty: no dropout.
  // Paper: the first camera (DisturbancesForPreset fills in its name).
  std::vector<std::string> cameras;
  // Frame range as fractions of the sequence: frames f with floor(begin_fraction * num_frames) <= f
  // < floor(end_fraction * num_frames); 0 <= begin_fraction <= end_fraction <= 1. Paper: the last
  // quarter, [0.75, 1].
  double begin_fraction = 0.75;
  double end_fraction = 1.0;
};

struct MotionBlurOptions {
  // Length of the linear blur kernel in pixels, >= 0; below 1 px nothing is blurred. (At 60 fps a
  // foot swinging at 4 m/s, 3.5 m from a 659 px camera, moves ~12 px per frame; a 1/2 exposure
  // blurs it by ~6 px.)
  double length_px = 0.0;
  // Direction of the blur in the image, radians: 0 horizontal (along +u), pi/2 vertical (along +v).
  double direction = 0.0;
};

struct SensorNoiseOptions {
  // Standard deviation of additive Gaussian noise, gray levels (0..255 scale), >= 0, applied to every
  // channel of every pixel and rounded; 2-3 is typical of a machine-vision camera at moderate gain.
  double sigma = 0.0;
};

// All disturbances of one scenario. Applied in this order: dropout (on the sharp render, so the
// person's mask fits), motion blur, sensor noise (both physical: they happen in the camera), then
// the paper's synthetic ones: bars, boxes, and pixel noise last (it replaces pixels of the
// occluders too, as in the paper's figures 4 and 5).
struct DisturbanceOptions {
  PixelNoiseOptions pixel_noise;
  BoxOcclusionOptions boxes;
  BarOcclusionOptions bars;
  DropoutOptions dropout;
  MotionBlurOptions motion_blur;
  SensorNoiseOptions sensor_noise;
  // Seed of every random draw (with the camera name and frame, see the file comment). The same seed
  // gives byte-identical images; change it for another realisation of the same scenario.
  std::uint64_t random_seed = 0;

  // Throws InputError (prefixed by `where`) with Problem()'s message on bad options.
  void Validate(const std::string& where = "DisturbanceOptions") const;
  // Empty when usable, else "disturbance option '<field>' = <value>: allowed range <range>" for the
  // first bad field: a fraction outside [0, 1], a negative count, a bar thicker than the image
  // (thickness > 1), min above max, a gray value outside 0..255, a negative length or sigma. (The
  // scenario reader places this text at the field's line in its file.)
  std::string Problem() const;
};

// The paper's scenarios (its section 4). The motion preset `jumping` is not one of these: it chooses the
// motion, and its images use noise25.
enum class DisturbancePreset {
  kClean,    // "clean": no disturbance
  kNoise25,  // "noise25": 25% of the pixels replaced by uniform random values
  kBoxes50,  // "boxes50": 50 random boxes redrawn each frame, and 25% pixel noise (figure 4)
  kBars3,    // "bars3": 3 enduring horizontal gray bars, and 25% pixel noise (figure 5)
  kDropout,  // "dropout": the person invisible to the first camera in the last quarter, and 25% pixel
             // noise (the paper ran this with both occlusion types; combine the options for that)
};
const char* DisturbancePresetToString(DisturbancePreset preset);
// InputError naming the preset and listing the known ones (`where` prefixes the message).
DisturbancePreset StringToDisturbancePreset(const std::string& name, const std::string& where = "");

// The options of a preset. `first_camera` is the name of the rig's first camera, the one the
// dropout preset hides the person from.
DisturbanceOptions DisturbancesForPreset(DisturbancePreset preset, const std::string& first_camera = "cam1");

// One frame to disturb.
struct DisturbanceFrame {
  std::string camera;    // camera name: seeds the draws and selects the dropout cameras
  int frame = 0;         // frame index in the sequence, 0-based
  int num_frames = 1;    // length of the sequence (the dropout range is a fraction of it), >= 1
  // Needed only when the dropout applies to this camera and frame: the person's coverage (1 channel,
  // nonzero wherever the person covers any part of the pixel, so soft edges go too) and the same view
  // without the person (same shape as the image).
  const ImageU8* person_mask = nullptr;
  const ImageU8* background = nullptr;
};

// A box in pixels: columns x0 <= x < x1, rows y0 <= y < y1 (clipped to the image), and its gray.
struct PixelBox {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  std::uint8_t gray = 0;
  bool operator==(const PixelBox&) const = default;
};

// What ApplyDisturbances did. Masks are empty (0x0) when their disturbance was off.
struct DisturbanceReport {
  bool person_removed = false;    // dropout applied to this camera and frame
  ImageU8 dropout_mask;           // pixels replaced by the background
  std::vector<PixelBox> bars;     // full-width bars (x0 = 0, x1 = width)
  ImageU8 bar_mask;
  std::vector<PixelBox> boxes;
  ImageU8 box_mask;
  ImageU8 noise_mask;             // pixels replaced by pixel noise
};

// Applies every enabled disturbance of `options` to `image` (gray or BGR) in the documented order.
// InputError with Problem()'s message on bad options, and on a dropout frame without a person mask
// and background of the image's size (naming the camera and frame).
DisturbanceReport ApplyDisturbances(const DisturbanceOptions& options, const DisturbanceFrame& frame,
                                    ImageU8* image);

// ---------------------------------------------------------------------------------------------------
// The single steps, for tests and for callers that compose their own order. Options are assumed
// valid (ApplyDisturbances validates).

// Replaces round(fraction * pixels) distinct pixels by uniform random values; returns their mask.
ImageU8 ReplacePixelsWithNoise(const PixelNoiseOptions& options, SeededRandom* random, ImageU8* image);
// Draws the boxes for an image of the given size (positions: the box's top-left corner is uniform
// over the positions that keep at least one pixel of it in the image).
std::vector<PixelBox> DrawBoxes(const BoxOcclusionOptions& options, int width, int height, SeededRandom* random);
// Draws the bars for an image of the given size.
std::vector<PixelBox> DrawBars(const BarOcclusionOptions& options, int width, int height, SeededRandom* random);
// Paints boxes (in order, later ones on top) with their gray in every channel; returns their mask.
ImageU8 PaintBoxes(const std::vector<PixelBox>& boxes, ImageU8* image);
// The frames [begin, end) of a sequence of `num_frames` over which the dropout hides the person (in
// its cameras): begin = floor(begin_fraction * num_frames), end = floor(end_fraction * num_frames).
// Empty (begin == end) when the fractions round to the same frame.
struct DropoutFrames {
  int begin = 0;
  int end = 0;
};
DropoutFrames DropoutFrameRange(const DropoutOptions& options, int num_frames);
// Whether the dropout hides the person in this camera and frame.
bool IsDroppedOut(const DropoutOptions& options, const std::string& camera, int frame, int num_frames);
// Replaces the pixels where `person_mask` is nonzero by `background`; returns the mask of them.
ImageU8 RemovePerson(const ImageU8& person_mask, const ImageU8& background, ImageU8* image);
// The normalised linear motion-blur kernel (sums to 1), size x size, row-major, odd size; the
// segment of `length_px` along `direction` through the centre, anti-aliased (bilinear splatting of
// dense samples). Length below 1: the 1x1 identity.
std::vector<float> MotionBlurKernel(double length_px, double direction, int* size);
// Convolves the image with MotionBlurKernel (borders reflected, rounded to 8 bits).
void ApplyMotionBlur(const MotionBlurOptions& options, ImageU8* image);
// Adds Normal(0, sigma) to every channel of every pixel, rounded and clamped to 0..255.
void AddSensorNoise(const SensorNoiseOptions& options, SeededRandom* random, ImageU8* image);

}  // namespace legtrack
