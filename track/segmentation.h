// The level-set segmentation of the paper's section 2.2: per camera the contour is the zero level of
// Phi, evolved by the gradient descent of eq. (6) on the energy of eq. (4),
//
//   d_t Phi = H'(Phi) (log p1/p2 + nu div(grad Phi / |grad Phi|)) + 2 lambda (Phi0 - Phi),
//
// p1, p2 the local Gaussian densities (per colour channel, in a Gaussian window) of the object region
// H(Phi) and of the background 1 - H(Phi); Phi0 the signed distance of the model silhouette projected
// at the current pose. The shape term is what keeps the contour on the legs where the foreground also
// holds the trunk and arms the leg model lacks: the segmentation does not try to tell them apart.
//
// Conventions (DESIGN.md "Image term"): Phi > 0 inside the object, in pixels; pixel (x, y) is the
// image point (x, y) (core/image.h). H and H' are the smoothed Heaviside of heaviside_epsilon.
// Images are 8-bit, 1 channel (gray) or 3 (BGR); intensities enter the densities scaled to [0, 1]
// (value / 255). Everything happens inside a PixelRect `roi` (the projected model's box with a
// margin): outside it nothing is read from phi and nothing is written. The method (stability limit,
// statistics grid, narrow band and reinitialisation, measured figures):
// docs/METHODS.md#track-segmentation-tracksegmentationh.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/image.h"
#include "track/pixel_rect.h"

namespace legtrack {

struct SegmentationOptions {
  // Weight of the curvature (contour length) term, eq. (6) (>= 0). Paper: 1.5.
  double nu = 1.5;
  // Weight of the shape term 2 lambda (Phi0 - Phi), eq. (6) (>= 0; 0 = no shape knowledge). Paper: 0.05.
  double lambda = 0.05;
  // eps of the smoothed Heaviside H(s) = 1/2 (1 + 2/pi atan(s / eps)), px (> 0); its derivative
  // H'(s) = eps / (pi (eps^2 + s^2)) is at most 1 / (pi eps), on the contour. DESIGN.md: 1 px.
  double heaviside_epsilon = 1.0;
  // Standard deviation of the local Gaussian window of p1 and p2, px at 480 image rows (> 0), scaled
  // by height / 480 (WindowSigmaPx). DESIGN.md: about 10 px at 640x480.
  double window_sigma = 10.0;
  // Side of the statistics grid's cells, px at 480 rows (>= 1; scaled like window_sigma, rounded,
  // at least 1, at most the window sigma). The window sums are accumulated per cell, smoothed by a
  // Gaussian on the cell grid and read at a pixel by bilinear interpolation between cell centres;
  // that Gaussian is narrowed so that the whole window keeps the variance window_sigma^2
  // (docs/METHODS.md). 1 = an exact Gaussian window at every pixel; 4 costs about 1/16 of that.
  double statistics_cell = 4.0;
  // Explicit steps of eq. (6) per Evolve call (>= 1). 10: the data term moves the contour up to 4 px
  // per call at the default step (0.4 px per step), about what a pose update changes between calls,
  // and a call at a 200x400 roi costs ~3 ms (docs/METHODS.md); the tracker alternates calls and
  // pose updates.
  int iterations = 10;
  // The step as a fraction of the stability limit StableTimeStep (in (0, 1]): 0.8 leaves a margin.
  // Beyond 1 an explicit step can grow instead of decay (the curvature term's diffusion), so Validate
  // refuses it.
  double time_step = 0.8;
  // Clamp of the log-likelihood ratio log p1/p2 (summed over the channels), |.| <= this (> 0). In flat
  // regions the ratio of two narrow Gaussians is huge; the clamp bounds the data term's speed (the
  // contour moves at most time_step px per step from it, StableTimeStep) and its pull against the
  // shape term: where the image says "object" and Phi0 says "background", the contour settles at most
  // about log_ratio_clamp / (2 pi eps lambda) px from Phi0's (~10 px at the defaults).
  double log_ratio_clamp = 3.0;
  // Floor of the local standard deviations, gray levels of 0..255 (> 0): variances below
  // (min_standard_deviation / 255)^2 are raised to it, so a flat window gives a finite density.
  double min_standard_deviation = 2.0;
  // p1 and p2 are recomputed every this many steps (>= 1), always on the first step of a call and
  // after a reinitialisation. 10: once per call of 10 steps (the contour moves at most ~4 px in a
  // call; every 5 steps gave the same IoU in the tests within 0.002 and costs ~25% more).
  int statistics_interval = 10;
  // Half-width of the narrow band, px (>= 3): each step updates the pixels of the ROI with
  // |Phi| < band at the last reinitialisation; outside the band Phi keeps its signed distance.
  double band = 8.0;
  // Phi is reinitialised to the signed distance of {Phi > 0} (the same distance transform as
  // ShapeFromMask, pixels beside the zero level keeping their sub-pixel distance Phi / |grad Phi|) on
  // the first step of every call, after every this many steps (>= 1), and whenever the zero level
  // comes within 2 px of the band's edge.
  int reinitialise_interval = 10;
  // Signed distances are clamped to +-this, px (>= band): H(+-60) is 0 or 1 within 0.005.
  double distance_clamp = 60.0;
  // Also record the energy after every step (SegmentationSummary::energy_per_step; diagnostics and
  // tests: costs one more pass over the band per step).
  bool record_energy = false;

  // Throws InputError naming the field ("SegmentationOptions.<field> = <value>: <rule>").
  void Validate() const;
};

class OptionVisitor;
// The fields of SegmentationOptions as declared options (core/option_fields.h).
void VisitFields(SegmentationOptions& options, OptionVisitor& visit);

// The explicit step's stability limit, in the time units of eq. (6) (px^2 for the curvature term):
//   min(pi eps / (4 nu)      the curvature term: a diffusion of coefficient nu H' <= nu / (pi eps),
//                            explicit on the 3x3 stencil for dt <= 1 / (4 coefficient),
//       pi eps / clamp       the data term moves the zero level at most 1 px per step,
//       1 / (2 lambda))      the shape term's relaxation 2 lambda decays without overshoot,
// leaving out a term whose weight is 0. The step taken is time_step x this.
double StableTimeStep(const SegmentationOptions& options);
// window_sigma and statistics_cell in pixels of an image of `image_height` rows.
double WindowSigmaPx(const SegmentationOptions& options, int image_height);
int StatisticsCellPx(const SegmentationOptions& options, int image_height);

// The outcome of one Evolve call (a Summary: numerical trouble is reported here, not thrown).
struct SegmentationSummary {
  int iterations = 0;  // steps taken
  // Eq. (4) over the call's narrow band (the pixels it evolves; outside them Phi does not change) at
  // the end of the call, with the densities of the last recomputation: energy = data + length +
  // shape. data_energy = -sum H(Phi) clamp(log p1/p2) (eq. (4)'s data term less -sum log p2, which
  // does not depend on Phi); length_energy = nu sum H'(Phi) |grad Phi|; shape_energy =
  // lambda sum (Phi - Phi0)^2. Per pixel of the band: divide by band_pixels to compare calls.
  double energy = 0.0;
  double data_energy = 0.0;
  double length_energy = 0.0;
  double shape_energy = 0.0;
  int band_pixels = 0;             // pixels in the band at the end of the call
  double mean_abs_update = 0.0;    // mean |Phi change| over the band in the last step, px per step
  double max_abs_update = 0.0;     // the largest, px per step (below 0.6 in the tests: stable)
  double time_step = 0.0;          // the step taken (time_step x StableTimeStep)
  int statistics_updates = 0;      // recomputations of p1, p2
  int reinitialisations = 0;       // including the one of the first step
  int inside_pixels = 0;           // pixels of the ROI with Phi > 0 at the end
  bool finite = true;              // false if a non-finite value appeared (Phi is then reinitialised)
  std::vector<double> energy_per_step;  // with options.record_energy: energy after each step

  std::string BriefReport() const;
};

namespace internal {
class LocalStatistics;
}

// One per camera (or per thread): it keeps its buffers between calls, so calls at the same or a
// smaller ROI allocate nothing (BufferAddresses shows it). Not thread-safe; run one per thread.
class LevelSetSegmenter {
 public:
  // Validates the options (InputError naming the field).
  explicit LevelSetSegmenter(const SegmentationOptions& options = {});
  ~LevelSetSegmenter();
  LevelSetSegmenter(LevelSetSegmenter&&) noexcept;
  LevelSetSegmenter& operator=(LevelSetSegmenter&&) noexcept;

  const SegmentationOptions& options() const { return options_; }

  // *phi0 (resized to the mask's size when it differs) := the signed distance of the 0/255 `mask`
  // (nonzero = inside) inside `roi`: for a pixel inside, its exact Euclidean distance to the nearest
  // outside pixel centre less 0.5 px, for one outside minus (its distance to the nearest inside pixel
  // less 0.5), so the zero level lies half-way between an inside and an outside pixel and the value
  // is within 0.5 px of the distance to that boundary. Only pixels of the roi count (as if the image
  // ended there); clamped to +-distance_clamp; outside the roi *phi0 is left as it was.
  // InputError for a mask that is not 1-channel or a roi not inside it.
  void ShapeFromMask(const ImageU8& mask, const PixelRect& roi, ImageF* phi0);

  // Evolves *phi (image-sized, px, Phi > 0 inside) by eq. (6) on `image` toward `phi0`,
  // options.iterations steps, inside `roi` only (phi outside the roi is neither read nor changed).
  // Phi needs only the right sign where it is far from the contour (the first step reinitialises it
  // to the signed distance of {Phi > 0}); phi0 is read inside the roi. p1, p2: local Gaussian
  // densities per channel, the object's with weights H(Phi) and the background's with 1 - H(Phi),
  // over the roi's pixels in the window (the window stops at the roi's edge), recomputed every
  // statistics_interval steps; the log-likelihood is the sum over the channels.
  // InputError for sizes that do not match (image 1 or 3 channels; phi, phi0 1-channel of the
  // image's size) or a roi that is empty or not inside the image.
  const SegmentationSummary& Evolve(const ImageU8& image, const ImageF& phi0, const PixelRect& roi, ImageF* phi);

  const SegmentationSummary& summary() const { return summary_; }

  // The data term clamp(log p1/p2) at pixel (x, y) of `image` (the image of the last Evolve) with the
  // densities of that call's last recomputation: > 0 where the pixel looks like the object, < 0 like
  // the background, near 0 where the two regions look alike (for example where nothing of the person
  // is in the image). 0 outside the last call's roi.
  float DataTermAt(const ImageU8& image, int x, int y) const;

  // The data pointers of every internal buffer (for tests: calls that allocate nothing keep them).
  std::vector<const void*> BufferAddresses() const;

 private:
  struct Band;
  void ReserveBuffers(const PixelRect& roi);
  void Reinitialise(const PixelRect& roi, ImageF* phi);
  void UpdateDensities(const ImageU8& image, const ImageF& phi, const PixelRect& roi);
  void Step(const ImageF& phi0, const PixelRect& roi, ImageF* phi);
  void ComputeEnergy(const ImageF& phi0, const PixelRect& roi, const ImageF& phi);
  void SignedDistance(const PixelRect& roi, float clamp);  // mask_ -> distance_

  SegmentationOptions options_;
  SegmentationSummary summary_;
  std::unique_ptr<internal::LocalStatistics> statistics_;
  std::unique_ptr<Band> band_;
  std::vector<std::uint8_t> mask_;    // roi-sized: Phi > 0
  std::vector<float> distance_;       // roi-sized: signed distance of mask_
  std::vector<float> distance_out_;   // roi-sized scratch of the distance transform
  std::vector<std::uint8_t> mask_complement_;  // roi-sized: Phi <= 0
  bool needs_reinitialisation_ = true;  // the zero level reached the band's rim
  PixelRect last_roi_;                  // the roi of the last density update
};

// Phi at an image point (px) by bilinear interpolation; false outside [0, w-1] x [0, h-1].
bool BilinearPhi(const ImageF& phi, const Eigen::Vector2d& p, double* value);

// The sub-pixel zero crossing of phi along a ray: from `start` (image point, px) in the unit
// direction `dir`, the crossing nearest to t = 0 with t in [-max_distance, max_distance] (phi
// sampled bilinearly every 0.5 px from t = 0 outwards both ways, the crossing interpolated linearly
// between two samples of opposite sign; a sample exactly 0 is a crossing). Returns false if there is
// none, or if the ray leaves the image before one is found. The tracker matches each model contour
// point along its normal with this.
bool FindZeroCrossing(const ImageF& phi, const Eigen::Vector2d& start, const Eigen::Vector2d& dir,
                      double max_distance, double* t);

// Copies phi0 into phi over the pixels of `roi` outside `valid` (the part of Phi not evolved yet):
// a view's Phi starts from the shape term's signed distance where the region of interest grew.
void FillNewRoi(const ImageF& phi0, const PixelRect& roi, const PixelRect& valid, ImageF* phi);

// The support test's distances are pixels at 480 image rows; larger images scale them with their
// height (as the segmentation's window is), smaller ones keep them (a pixel there is coarse already).
double SupportScale(const ImageU8& image);

// Whether the image's data term (segmenter.DataTermAt, the densities of its last Evolve on `image`)
// supports an edge at `pixel` with outward unit `normal`: two samples a side (at `offset` px and 1.5
// px beyond, both times SupportScale, averaged: one noisy pixel does not decide), above `threshold`
// inside and below minus it outside.
bool EdgeSupported(const LevelSetSegmenter& segmenter, const ImageU8& image, const Eigen::Vector2d& pixel,
                   const Eigen::Vector2d& normal, double threshold, double offset);

}  // namespace legtrack
