#include "track/contour_matching.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "core/error.h"
#include "core/option_fields.h"
#include "track/segmentation.h"

namespace legtrack {
namespace {

// Phi at an image point (px), the point clamped into the image.
double SamplePhi(const ImageF& phi, const Eigen::Vector2d& p) {
  const Eigen::Vector2d inside(std::clamp(p.x(), 0.0, phi.width - 1.0), std::clamp(p.y(), 0.0, phi.height - 1.0));
  double value = 0.0;
  BilinearPhi(phi, inside, &value);
  return value;
}

double Median(std::vector<double>* values) {
  if (values->empty()) return 0.0;
  auto mid = values->begin() + values->size() / 2;
  std::nth_element(values->begin(), mid, values->end());
  return *mid;
}

}  // namespace

void MatchingOptions::Validate() const {
  auto fail = [](const char* field, const auto& value, const char* rule) {
    std::ostringstream where;
    where << "MatchingOptions." << field << " = " << value;
    ThrowInputError(where.str(), rule);
  };
  if (!(max_distance > 0.0) || !std::isfinite(max_distance)) fail("max_distance", max_distance, "must be > 0 (px)");
  if (!(min_outlier_distance >= 0.0) || !std::isfinite(min_outlier_distance)) {
    fail("min_outlier_distance", min_outlier_distance, "must be >= 0 (px)");
  }
  if (!(outlier_factor > 0.0) || !std::isfinite(outlier_factor)) fail("outlier_factor", outlier_factor, "must be > 0");
  if (!(fit_tolerance > 0.0) || !std::isfinite(fit_tolerance)) fail("fit_tolerance", fit_tolerance, "must be > 0 (px)");
}

void VisitFields(MatchingOptions& o, OptionVisitor& v) {
  v.Field({"max_distance", "Search range along the model contour's normal, px", kNoFlag}, &o.max_distance);
  v.Field({"min_outlier_distance", "Matches within this distance are never outliers, px", kNoFlag},
          &o.min_outlier_distance);
  v.Field({"outlier_factor", "Outlier threshold in robust scales (1.4826 x median distance)", kNoFlag},
          &o.outlier_factor);
  v.Field({"fit_tolerance", "A match within this distance counts as fitting (confidence), px", kNoFlag},
          &o.fit_tolerance);
}

ContourMatcher::ContourMatcher(const MatchingOptions& options) : options_(options) { options_.Validate(); }

MatchingSummary ContourMatcher::Match(const std::vector<ModelContourPoint>& contour, const ImageF& phi,
                                      const Camera& camera, int camera_index, std::vector<Correspondence>* out) {
  MatchingSummary s;
  s.model_points = static_cast<int>(contour.size());
  candidates_.clear();
  scratch_.clear();
  matched_pixels_.clear();
  matched_normals_.clear();
  matched_distances_.clear();
  for (int i = 0; i < s.model_points; ++i) {
    const ModelContourPoint& p = contour[i];
    double t = 0.0;
    if (!FindZeroCrossing(phi, p.pixel, p.normal, options_.max_distance, &t)) {
      ++s.no_crossing;
      continue;
    }
    const Eigen::Vector2d q = p.pixel + t * p.normal;
    // Inside (> 0) behind the crossing, outside (< 0) ahead of it, along the outward normal.
    if (!(SamplePhi(phi, q - 0.75 * p.normal) > SamplePhi(phi, q + 0.75 * p.normal))) {
      ++s.wrong_direction;
      continue;
    }
    candidates_.push_back({i, t});
    scratch_.push_back(std::abs(t));
  }
  s.median_distance = Median(&scratch_);
  s.threshold = std::max(options_.min_outlier_distance, options_.outlier_factor * 1.4826 * s.median_distance);
  for (const Candidate& c : candidates_) {
    if (std::abs(c.distance) > s.threshold) {
      ++s.outliers;
      continue;
    }
    const ModelContourPoint& p = contour[c.point];
    const Eigen::Vector2d q = p.pixel + c.distance * p.normal;
    Correspondence corr;
    if (camera.PixelToPlueckerLine(q, &corr.line_in_world) != UndistortStatus::kConverged) {
      ++s.no_crossing;
      continue;
    }
    corr.vertex_a = p.vertex_a;
    corr.vertex_b = p.vertex_b;
    corr.edge_parameter = p.edge_parameter;
    corr.camera = camera_index;
    out->push_back(corr);
    matched_pixels_.push_back(q);
    matched_normals_.push_back(p.normal);
    matched_distances_.push_back(c.distance);
    ++s.matched;
    if (std::abs(c.distance) <= options_.fit_tolerance) ++s.within_tolerance;
  }
  return s;
}

}  // namespace legtrack
