// AprilTag detection (AprilTag library 3.3) with the project's pixel convention.
//
// Pixel convention: corners are returned in OpenCV's convention (pixel centres at integer
// coordinates). The library puts pixel centres at (0.5, 0.5) (its quad fitting works on pixel
// edges), so every corner is shifted by -0.5 at this boundary. Under decimation d the library scales
// quad corners by d from the subsampled image; the corner-bias tests (tests/calib) pin what 3.3 does
// at d = 1 and d = 2 and the conversion below keeps the bias under 0.1 px.
#pragma once

#include <Eigen/Core>

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "calib/image.h"
#include "calib/tag_family.h"

namespace legtrack {

enum class CornerRefinement {
  kNone,       // the library's corners (quad fit, edge refinement if refine_edges)
  // Edge-line fit: each quad edge is fitted to the raw pixels (no interpolation) whose centres lie
  // over its middle 70% within the search band, by Levenberg-Marquardt on five parameters (line
  // angle and offset, dark level, contrast, blur sigma) of the image-formation model: a step
  // integrated over the pixel square (its projection on the edge normal, a trapezoid) and blurred by
  // a Gaussian. The corners are the intersections of neighbouring lines. Unbiased where a 50%
  // crossing of interpolated profiles is not (up to 0.08 px on pixel-aligned edges), and unlike
  // cv::cornerSubPix (an L-corner under a window that must avoid the data bits: measured twice the
  // library's corner error here) it uses the whole edge. Rendered cube views (tests/sim): 0.015 px
  // mean at 1280x1024, 0.04 px at 640x480, against 0.10 / 0.18 px for the library's corners.
  kEdgeLines,
};
std::string CornerRefinementToString(CornerRefinement refinement);  // "none", "edgelines"
// InputError naming `where`, the name and the accepted names for an unknown name.
CornerRefinement StringToCornerRefinement(const std::string& name, const std::string& where = "refinement");

struct DetectorOptions {
  // Quad search on an image subsampled by this factor (library quad_decimate), >= 1. 2 is about 3x
  // faster and is what the Kalibr AprilGrid needs (its corner squares disturb the full-resolution
  // quad fit); 1 finds small tags (< ~25 px) that 2 loses. Bits are always decoded at full size.
  double decimation = 2.0;
  // Gaussian blur sigma (pixels) of the quad-search image (library quad_sigma); 0 = none, negative
  // sharpens. Noisy images: ~0.8.
  double blur = 0.0;
  // Snap quad edges to the strongest nearby gradient in the full image (library refine_edges). Keep
  // on with decimation > 1: it removes most of the decimation error.
  bool refine_edges = true;
  // Sharpening of the sampled bit values (library decode_sharpening), >= 0.
  double decode_sharpening = 0.25;
  // Threads inside one detection (library nthreads), >= 1. Detection runs parallelise over images
  // instead (DetectionRunOptions::num_threads), so the default is 1.
  int threads = 1;
  // Largest number of corrected bits accepted (0..2; the library's tables for 3 take gigabytes).
  // Higher finds damaged tags and more false positives; the calibration also sees `hamming`.
  int max_hamming = 2;
  // Optional sub-pixel refinement of the corners after the library.
  CornerRefinement refinement = CornerRefinement::kNone;
  // Half width of the band of pixels fitted across an edge for kEdgeLines, pixels (> 0); further
  // limited to a code cell less 0.8 px (at least 0.4 of a cell) so the band never reaches the data
  // bits or a neighbouring tag. Tags whose band would be under 0.8 px (~13 px wide) are not refined.
  double edge_search_px = 2.5;

  // InputError naming the field and the rule it breaks.
  void Validate() const;
};
// Canonical one-line text of every option (the detection cache key includes it).
std::string DetectorOptionsKey(TagFamily family, const DetectorOptions& options);

struct TagDetection {
  int id = 0;
  // Pixel corners, OpenCV convention, library order (calib/tag_family.h: bottom-left, bottom-right,
  // top-right, top-left of the upright tag).
  std::array<Eigen::Vector2d, 4> corners;
  int hamming = 0;               // corrected bits
  double decision_margin = 0;    // library's decoding quality (higher is better)

  bool operator==(const TagDetection& other) const = default;
};

// One library detector for one family. Not thread-safe: use one per thread (construction builds the
// family's decoding table, ~10 ms for tag36h11 with max_hamming 2).
class TagDetector {
 public:
  TagDetector(TagFamily family, const DetectorOptions& options);
  ~TagDetector();
  TagDetector(const TagDetector&) = delete;
  TagDetector& operator=(const TagDetector&) = delete;

  // Detections sorted by id (then by first corner), corners in OpenCV's convention. `image` is gray
  // (one channel); aborts otherwise (a programming error).
  std::vector<TagDetection> Detect(const ImageU8& image) const;

  TagFamily family() const { return family_; }
  const DetectorOptions& options() const { return options_; }

 private:
  struct Impl;
  TagFamily family_;
  DetectorOptions options_;
  std::unique_ptr<Impl> impl_;
};

namespace internal {
// The edge model of CornerRefinement::kEdgeLines (exposed for its tests): the bright fraction of a
// pixel whose centre is at signed distance x from a straight step edge, the pixel square projecting on
// the edge normal as two boxes of widths w1 >= w2 (|cos|, |sin| of the normal's angle), blurred by a
// Gaussian of standard deviation sigma (pixels, > 0). *slope = d/dx, *d_sigma = d/dsigma.
double EdgeProfileValue(double x, double sigma, double w1, double w2, double* slope, double* d_sigma);
// The model's standard normal distribution function Phi(z) (returned) and density (*pdf), tabulated
// for |z| < 9 (beyond it the model takes Phi as 0 or 1 and phi as 0).
double NormalCdf(double z, double* pdf);
}  // namespace internal

}  // namespace legtrack
