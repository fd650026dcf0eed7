// Correspondences of section 2.3 in one camera: each point of the model's occluding contour
// (track/model_view.h) is matched to the extracted contour, the zero level set of the view's Phi
// (track/segmentation.h), by searching along the model contour's normal for the nearest crossing
// where Phi goes from inside (> 0) to outside (< 0) in the direction of the normal. The matched image
// point's viewing ray (a world Pluecker line through the camera's exact undistortion) is the
// correspondence's line (track/pose_solver.h).
//
// Outliers. A match is rejected (and counted, by reason) when no crossing lies within
// max_distance; when the crossing runs the wrong way (Phi rising along the outward normal: the edge
// of something else, for example the other leg's inner side); or when its distance exceeds
// max(min_outlier_distance, outlier_factor * 1.4826 * median |distance|) over the camera's matches
// (a robust scale: the median absolute distance of a camera's matches tracks how well the model
// fits there, so the threshold follows it down as the fit improves).
#pragma once

#include <string>
#include <vector>

#include "core/camera.h"
#include "core/image.h"
#include "track/model_view.h"
#include "track/pose_solver.h"

namespace legtrack {

class OptionVisitor;

struct MatchingOptions {
  // Search range along the normal, both ways, px (> 0). About the largest image motion of a contour
  // between the prediction and the truth at 60 Hz.
  double max_distance = 20.0;
  // Robust rejection (file comment): a match farther than max(min_outlier_distance, outlier_factor *
  // robust scale) is an outlier. min_outlier_distance px (>= 0); outlier_factor > 0.
  double min_outlier_distance = 3.0;
  double outlier_factor = 3.0;
  // A match within this distance (px, > 0) counts as "fitting" for the view's confidence.
  double fit_tolerance = 2.0;
  void Validate() const;
};
void VisitFields(MatchingOptions& options, OptionVisitor& visit);

struct MatchingSummary {
  int model_points = 0;      // model contour points offered
  int matched = 0;           // correspondences produced
  int no_crossing = 0;       // no zero crossing within max_distance (or the ray failed)
  int wrong_direction = 0;   // the crossing ran the wrong way
  int outliers = 0;          // beyond the robust threshold
  double threshold = 0.0;    // the robust threshold used, px
  double median_distance = 0.0;  // median |distance| of the candidates, px
  int within_tolerance = 0;  // matched with |distance| <= fit_tolerance
  // Set by the caller from the image (track/tracker.h): matches whose edge the image's data term
  // supports (object-like inside, background-like outside), and of those, the ones within tolerance.
  int supported = 0;
  int supported_within_tolerance = 0;
  // Share of the model contour points that fit and that the image supports; 0 without points.
  double confidence() const { return model_points > 0 ? double(supported_within_tolerance) / model_points : 0.0; }
  // Share of the matches the image supports.
  double support() const { return matched > 0 ? double(supported) / matched : 0.0; }
  int rejected() const { return no_crossing + wrong_direction + outliers; }
};

// Per-camera matching with reused buffers (no allocation after the first frames).
class ContourMatcher {
 public:
  explicit ContourMatcher(const MatchingOptions& options = {});

  // Appends the correspondences of `contour` against `phi` in `camera` (camera index `camera_index`)
  // to *out (not cleared) and returns the counts.
  MatchingSummary Match(const std::vector<ModelContourPoint>& contour, const ImageF& phi, const Camera& camera,
                        int camera_index, std::vector<Correspondence>* out);

  // The last Match's accepted correspondences, in order: their image points (px), the model contour's
  // normals there and the signed distances along them (px).
  const std::vector<Eigen::Vector2d>& matched_pixels() const { return matched_pixels_; }
  const std::vector<Eigen::Vector2d>& matched_normals() const { return matched_normals_; }
  const std::vector<double>& matched_distances() const { return matched_distances_; }

 private:
  struct Candidate {
    int point = 0;        // index into the contour
    double distance = 0;  // signed, along the normal, px
  };
  MatchingOptions options_;
  std::vector<Candidate> candidates_;
  std::vector<double> scratch_;
  std::vector<Eigen::Vector2d> matched_pixels_;
  std::vector<Eigen::Vector2d> matched_normals_;
  std::vector<double> matched_distances_;
};

}  // namespace legtrack
