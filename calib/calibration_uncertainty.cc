// The intrinsics' covariance propagated to the pixel (calib/calibration_uncertainty.h). OpenCV only
// for the observed region's convex hull.
#include "calib/calibration_uncertainty.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "core/error.h"
#include "core/csv.h"

namespace legtrack {
namespace {

std::string Px(double x, double digits = 1000) { return FormatDouble(std::round(x * digits) / digits); }

// Keeps the largest finite sigma and where.
struct Maximum {
  double sigma = -1;
  Eigen::Vector2d at = Eigen::Vector2d::Zero();
  void Offer(double s, const Eigen::Vector2d& p) {
    if (std::isfinite(s) && s > sigma) {
      sigma = s;
      at = p;
    }
  }
};

}  // namespace

void PixelUncertaintyOptions::Validate() const {
  const PixelUncertaintyOptions& o = *this;
  if (o.grid_cols < 2) ThrowInputError("pixel uncertainty option 'grid_cols'", "must be >= 2");
  if (o.grid_rows < 2) ThrowInputError("pixel uncertainty option 'grid_rows'", "must be >= 2");
  if (!(o.max_extrapolation_ratio > 1)) ThrowInputError("pixel uncertainty option 'max_extrapolation_ratio'", "must be > 1");
  if (!(o.min_extrapolation_px >= 0)) ThrowInputError("pixel uncertainty option 'min_extrapolation_px'", "must be >= 0");
}

bool PixelSigma(const Camera& camera, const Matrix9d& intrinsics_covariance, const Eigen::Vector2d& pixel,
                double* sigma_px, Eigen::Matrix2d* pixel_covariance) {
  const UndistortResult ray = camera.PixelToNormalized(pixel);
  if (!ray.IsUsable()) return false;
  Eigen::Vector2d projected;
  Matrix29d J;
  if (!camera.ProjectPointInCam(Eigen::Vector3d(ray.normalized.x(), ray.normalized.y(), 1.0), &projected, nullptr,
                                &J)) {
    return false;
  }
  const Eigen::Matrix2d cov = J * intrinsics_covariance * J.transpose();
  *sigma_px = std::sqrt(std::max(0.0, cov.trace()));
  if (pixel_covariance != nullptr) *pixel_covariance = cov;
  return true;
}

Eigen::Vector2d CameraPixelUncertainty::GridPixel(int col, int row) const {
  return Eigen::Vector2d(grid_cols > 1 ? col * (width - 1.0) / (grid_cols - 1) : 0.0,
                         grid_rows > 1 ? row * (height - 1.0) / (grid_rows - 1) : 0.0);
}

std::string ImageRegionName(const Eigen::Vector2d& pixel, int width, int height) {
  const int col = std::clamp(static_cast<int>(std::floor(3.0 * (pixel.x() + 0.5) / width)), 0, 2);
  const int row = std::clamp(static_cast<int>(std::floor(3.0 * (pixel.y() + 0.5) / height)), 0, 2);
  static const char* const kNames[3][3] = {{"top-left corner", "top edge", "top-right corner"},
                                           {"left edge", "centre", "right edge"},
                                           {"bottom-left corner", "bottom edge", "bottom-right corner"}};
  return kNames[row][col];
}

CameraPixelUncertainty ComputePixelUncertainty(const Camera& camera, const Matrix9d& intrinsics_covariance,
                                               const std::vector<Eigen::Vector2d>& observed_pixels,
                                               const PixelUncertaintyOptions& options) {
  options.Validate();
  CameraPixelUncertainty u;
  u.camera = camera.name;
  u.width = camera.width;
  u.height = camera.height;
  u.grid_cols = options.grid_cols;
  u.grid_rows = options.grid_rows;
  u.grid_px.assign(static_cast<size_t>(u.grid_cols) * u.grid_rows, std::numeric_limits<double>::quiet_NaN());
  if (!intrinsics_covariance.allFinite()) {
    u.why_not_valid = "no covariance (not finite)";
    return u;
  }
  auto sigma_at = [&](const Eigen::Vector2d& p) {
    double s = 0;
    return PixelSigma(camera, intrinsics_covariance, p, &s) ? s : std::numeric_limits<double>::quiet_NaN();
  };

  Maximum image;
  for (int row = 0; row < u.grid_rows; ++row) {
    for (int col = 0; col < u.grid_cols; ++col) {
      const Eigen::Vector2d p = u.GridPixel(col, row);
      const double s = sigma_at(p);
      u.grid_px[static_cast<size_t>(row) * u.grid_cols + col] = s;
      image.Offer(s, p);
    }
  }
  if (image.sigma < 0) {  // the distortion folds everywhere: nothing to say
    u.why_not_valid = "the lens distortion cannot be inverted at any of the " + std::to_string(u.grid_px.size()) +
                      " grid pixels, so no pixel has a ray to carry the covariance";
    return u;
  }
  u.valid = true;
  u.max_image_px = image.sigma;
  u.max_image_at = image.at;
  u.max_image_where = ImageRegionName(image.at, u.width, u.height);
  const double centre = sigma_at(Eigen::Vector2d(camera.cx, camera.cy));
  u.principal_point_px = std::isfinite(centre) ? centre : 0.0;

  if (observed_pixels.size() >= 3) {
    std::vector<cv::Point2f> points, hull;
    points.reserve(observed_pixels.size());
    for (const Eigen::Vector2d& p : observed_pixels) {
      points.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
    }
    cv::convexHull(points, hull);
    u.has_observed = true;
    u.observed_hull_fraction = cv::contourArea(hull) / (static_cast<double>(u.width) * u.height);
    Maximum observed;
    const double spacing = std::min((u.width - 1.0) / (u.grid_cols - 1), (u.height - 1.0) / (u.grid_rows - 1));
    for (size_t i = 0; i < hull.size(); ++i) {
      const Eigen::Vector2d a(hull[i].x, hull[i].y);
      const Eigen::Vector2d b(hull[(i + 1) % hull.size()].x, hull[(i + 1) % hull.size()].y);
      const int steps = std::max(1, static_cast<int>(std::ceil((b - a).norm() / spacing)));
      for (int k = 0; k < steps; ++k) {
        const Eigen::Vector2d p = a + (b - a) * (static_cast<double>(k) / steps);
        observed.Offer(sigma_at(p), p);
      }
    }
    for (int row = 0; row < u.grid_rows; ++row) {
      for (int col = 0; col < u.grid_cols; ++col) {
        const Eigen::Vector2d p = u.GridPixel(col, row);
        if (hull.size() >= 3 &&
            cv::pointPolygonTest(hull, cv::Point2f(static_cast<float>(p.x()), static_cast<float>(p.y())), false) >= 0) {
          observed.Offer(u.grid_px[static_cast<size_t>(row) * u.grid_cols + col], p);
        }
      }
    }
    if (observed.sigma >= 0) {
      u.max_observed_px = observed.sigma;
      u.max_observed_at = observed.at;
      u.max_observed_where = ImageRegionName(observed.at, u.width, u.height);
    }
  }
  return u;
}

std::string CameraPixelUncertainty::BriefReport() const {
  if (!valid) return camera + ": pixel standard deviation not available (" + why_not_valid + ")";
  std::ostringstream s;
  s << camera << ": pixel standard deviation from the intrinsics up to " << Px(max_image_px) << " px over the whole image (at "
    << max_image_where << ", pixel (" << Px(max_image_at.x(), 10) << ", " << Px(max_image_at.y(), 10) << "))";
  if (has_observed) {
    s << ", " << Px(max_observed_px) << " px over the region the target was seen in (hull "
      << Px(100 * observed_hull_fraction, 10) << " % of the image)";
  }
  s << ", " << Px(principal_point_px) << " px at the principal point";
  return s.str();
}

double PixelUncertaintyWarningLevel(const CameraPixelUncertainty& u, const PixelUncertaintyOptions& options) {
  if (!u.valid || !u.has_observed) return std::numeric_limits<double>::infinity();
  return std::max(options.max_extrapolation_ratio * u.max_observed_px, u.max_observed_px + options.min_extrapolation_px);
}

std::string PixelUncertaintyWarning(const CameraPixelUncertainty& u, const PixelUncertaintyOptions& options) {
  const double level = PixelUncertaintyWarningLevel(u, options);
  if (!options.warn || !(u.max_image_px > level)) return "";
  std::ostringstream s;
  s << "camera " << u.camera << ": its projection is uncertain by up to " << Px(u.max_image_px)
    << " px at the image's " << u.max_image_where << " against " << Px(u.max_observed_px)
    << " px over the region the target was seen in (" << Px(100 * u.observed_hull_fraction, 10)
    << " % of the image; standard deviations from the intrinsics' covariance, warning above "
    << Px(level) << " px): the lens distortion there is extrapolated, not measured; move the target into the "
       "image corners (nearer this camera, at the edges of its view) and calibrate again";
  return s.str();
}

}  // namespace legtrack
