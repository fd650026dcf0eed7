#include "calib/calibration_io.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <sstream>

#include "core/atomic_file.h"
#include "core/cli.h"
#include "core/cv_view.h"
#include "core/error.h"
#include "core/image_file.h"
#include "core/log.h"
#include "core/output_transaction.h"
#include "core/rig_io.h"
#include "core/yaml_io.h"

namespace legtrack {
namespace {

namespace fs = std::filesystem;

fs::path Beside(const fs::path& rig, const std::string& suffix) {
  return rig.parent_path() / (rig.stem().string() + suffix);
}

double Round(double x, double digits = 1e6) { return std::round(x * digits) / digits; }

// Green (0) -> yellow (0.5) -> red (1), BGR.
cv::Scalar Colour(double t) {
  t = std::clamp(t, 0.0, 1.0);
  if (t < 0.5) return cv::Scalar(0, 200 + 40 * t, 510 * t);
  return cv::Scalar(0, 220 * (2 - 2 * t), 255);
}

void WriteCoverage(const fs::path& path, const Camera& camera, const CalibrationResult& result) {
  ImageU8 picture = MakeBgrImage(camera.width, camera.height, Bgr8::Gray(40));
  cv::Mat image = CvView(picture);  // drawn into `picture`
  std::vector<double> norms;
  for (const auto& o : result.observations)
    if (o.camera == camera.name && !o.outlier) norms.push_back(o.Norm());
  std::sort(norms.begin(), norms.end());
  // Robust sigma of the norm (the median of a 2-D Gaussian's norm is 1.177 sigma).
  const double sigma = norms.empty() ? 1.0 : std::max(1e-3, norms[norms.size() / 2] / 1.1774);
  for (const auto& o : result.observations) {
    if (o.camera != camera.name) continue;
    const cv::Point p(static_cast<int>(std::lround(o.observed.x())), static_cast<int>(std::lround(o.observed.y())));
    if (o.outlier) {
      cv::drawMarker(image, p, cv::Scalar(0, 0, 255), cv::MARKER_TILTED_CROSS, 15, 2);
    } else {
      cv::circle(image, p, 4, Colour(o.Norm() / (4 * sigma)), cv::FILLED, cv::LINE_AA);
    }
  }
  // The legend in two lines, white on a dark outline over the dots, its font shrunk until the longer
  // line fits the image (at 640 pixels wide one line did not).
  const std::vector<std::string> legend = {
      camera.name + ": corners coloured by residual (pixels)",
      "green 0, yellow 2 sigma, red 4 sigma = " + std::to_string(4 * sigma).substr(0, 5) + " px; x = rejected outlier"};
  double font = std::clamp(camera.width / 1600.0, 0.35, 0.6);
  for (const std::string& line : legend) {
    int baseline = 0;
    const int width = cv::getTextSize(line, cv::FONT_HERSHEY_SIMPLEX, font, 1, &baseline).width;
    if (width > camera.width - 16) font *= (camera.width - 16.0) / width;
  }
  for (size_t i = 0; i < legend.size(); ++i) {
    const cv::Point org(8, static_cast<int>((i + 1) * 40 * font + 6));
    cv::putText(image, legend[i], org, cv::FONT_HERSHEY_SIMPLEX, font, cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
    cv::putText(image, legend[i], org, cv::FONT_HERSHEY_SIMPLEX, font, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  }
  WritePng(path, picture, {.compression = kPngOpenCvDefault});
}

// The iso-lines drawn: the multiples of a step of 1, 2 or 5 x 10^k px that give 4-10 lines between
// the grid's smallest and largest value.
std::vector<double> ContourLevels(double lo, double hi) {
  std::vector<double> levels;
  if (!(hi > lo)) return levels;
  const double base = std::pow(10.0, std::floor(std::log10((hi - lo) / 4)));
  double step = base;
  for (double m : {5.0, 2.0, 1.0}) {
    if ((hi - lo) / (m * base) >= 4) {
      step = m * base;
      break;
    }
  }
  for (double level = std::ceil(lo / step) * step; level < hi; level += step) {
    if (level > lo) levels.push_back(level);
  }
  return levels;
}

std::string Short(double x) {
  std::ostringstream s;
  s << std::setprecision(x < 0.1 ? 1 : 2) << x;
  return s.str();
}

// The pixel uncertainty map (calibration_io.h).
void WriteUncertaintyMap(const fs::path& path, const Camera& camera, const CameraPixelUncertainty& u,
                         const CalibrationResult& result, const CalibrationOptions& options) {
  const int w = camera.width, h = camera.height;
  // sigma_px at every pixel, bilinear between the grid's pixels (NaN where a grid pixel has none).
  cv::Mat sigma(h, w, CV_64F);
  double lo = std::numeric_limits<double>::infinity(), hi = 0;
  for (double v : u.grid_px) {
    if (!std::isfinite(v)) continue;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  for (int y = 0; y < h; ++y) {
    const double gy = y * (u.grid_rows - 1.0) / std::max(1, h - 1);
    const int r0 = std::min(static_cast<int>(gy), u.grid_rows - 2);
    const double fy = gy - r0;
    for (int x = 0; x < w; ++x) {
      const double gx = x * (u.grid_cols - 1.0) / std::max(1, w - 1);
      const int c0 = std::min(static_cast<int>(gx), u.grid_cols - 2);
      const double fx = gx - c0;
      auto g = [&](int c, int r) { return u.grid_px[static_cast<size_t>(r) * u.grid_cols + c]; };
      sigma.at<double>(y, x) = (1 - fy) * ((1 - fx) * g(c0, r0) + fx * g(c0 + 1, r0)) +
                               fy * ((1 - fx) * g(c0, r0 + 1) + fx * g(c0 + 1, r0 + 1));
    }
  }
  // Colour: green at the smallest value, yellow at the warning level, red at twice it (green 0 to red at
  // the largest value without an observed region), dimmed so the lines and corners stand out.
  const double level_px = PixelUncertaintyWarningLevel(u, options.pixel_uncertainty);
  const double threshold = std::isfinite(level_px) ? level_px : 0.0;
  const double top = threshold > 0 ? 2 * threshold : std::max(1e-6, hi);
  const std::vector<double> regular = ContourLevels(lo, hi);
  std::vector<double> levels = regular;
  if (threshold > lo && threshold < hi) {
    levels.push_back(threshold);
    std::sort(levels.begin(), levels.end());
  }
  auto band = [&](double v) {
    int b = 0;
    for (double level : levels) b += v >= level;
    return b;
  };
  ImageU8 picture(w, h, 3);
  cv::Mat image = CvView(picture);  // drawn into `picture`
  cv::Mat bands(h, w, CV_32S);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const double v = sigma.at<double>(y, x);
      if (!std::isfinite(v)) {
        image.at<cv::Vec3b>(y, x) = cv::Vec3b(60, 60, 60);
        bands.at<int>(y, x) = -1;
        continue;
      }
      // Green at the image's smallest value, yellow at the warning level, red at twice it.
      const double t = threshold > lo ? (v < threshold ? 0.5 * (v - lo) / (threshold - lo)
                                                       : 0.5 + 0.5 * (v - threshold) / (top - threshold))
                                      : v / top;
      const cv::Scalar c = Colour(t);
      image.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uchar>(0.7 * c[0]), static_cast<uchar>(0.7 * c[1]),
                                            static_cast<uchar>(0.7 * c[2]));
      bands.at<int>(y, x) = band(v);
    }
  }
  // Iso-lines: pixels whose band differs from the right or lower neighbour's; the threshold's in white.
  for (int y = 0; y + 1 < h; ++y) {
    for (int x = 0; x + 1 < w; ++x) {
      const int b = bands.at<int>(y, x);
      const int other = bands.at<int>(y, x + 1) != b ? bands.at<int>(y, x + 1) : bands.at<int>(y + 1, x);
      if (other == b || b < 0 || other < 0) continue;
      const double level = levels[std::min(b, other)];
      image.at<cv::Vec3b>(y, x) = std::abs(level - threshold) < 1e-12 ? cv::Vec3b(255, 255, 255) : cv::Vec3b(170, 170, 170);
    }
  }
  const double font = std::clamp(w / 1600.0, 0.35, 0.6);
  // Each level's label where its line crosses the diagonal from the bottom-right corner to the centre.
  for (size_t i = 0; i < levels.size(); ++i) {
    for (int k = 0; k + 1 < 1000; ++k) {
      const int x0 = static_cast<int>((1 - k / 2000.0) * (w - 1)), y0 = static_cast<int>((1 - k / 2000.0) * (h - 1));
      const int x1 = static_cast<int>((1 - (k + 1) / 2000.0) * (w - 1));
      const int y1 = static_cast<int>((1 - (k + 1) / 2000.0) * (h - 1));
      const int b0 = bands.at<int>(y0, x0), b1 = bands.at<int>(y1, x1);
      if (b0 < 0 || b1 < 0 || (b0 > static_cast<int>(i)) == (b1 > static_cast<int>(i))) continue;
      cv::putText(image, Short(levels[i]), cv::Point(x1 + 3, y1 - 3), cv::FONT_HERSHEY_SIMPLEX, font,
                  cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
      break;
    }
  }
  // The observed region: its corners and their convex hull.
  std::vector<cv::Point> corners, hull;
  for (const auto& o : result.observations) {
    if (o.camera != camera.name) continue;
    const cv::Point p(static_cast<int>(std::lround(o.observed.x())), static_cast<int>(std::lround(o.observed.y())));
    corners.push_back(p);
    cv::circle(image, p, 1, cv::Scalar(200, 200, 200), cv::FILLED);
  }
  if (corners.size() >= 3) {
    cv::convexHull(corners, hull);
    cv::polylines(image, hull, true, cv::Scalar(255, 255, 0), 2, cv::LINE_AA);
  }
  const cv::Point at(static_cast<int>(std::lround(u.max_image_at.x())), static_cast<int>(std::lround(u.max_image_at.y())));
  cv::circle(image, at, 12, cv::Scalar(255, 0, 255), 2, cv::LINE_AA);
  if (u.has_observed) {
    const cv::Point oat(static_cast<int>(std::lround(u.max_observed_at.x())),
                        static_cast<int>(std::lround(u.max_observed_at.y())));
    cv::drawMarker(image, oat, cv::Scalar(255, 255, 0), cv::MARKER_CROSS, 16, 2);
  }
  // Streams, not chains of std::string operator+ (GCC 12 warns falsely on those).
  std::ostringstream first, second, third;
  first << camera.name << ": pixel sd (intrinsics' covariance), green " << Short(threshold > lo ? lo : 0.0);
  if (threshold > 0) {
    first << ", yellow " << Short(threshold) << " px = warning level, red " << Short(top);
  } else {
    first << ", red " << Short(top) << " px";
  }
  second << "lines every " << Short(regular.size() >= 2 ? regular[1] - regular[0] : hi - lo)
         << " px (white: warning level); cyan: hull of the corners (dots)";
  third << "max " << Short(u.max_image_px) << " px at the " << u.max_image_where << " (magenta)";
  if (u.has_observed) third << ", " << Short(u.max_observed_px) << " px in the hull (cyan +)";
  const std::vector<std::string> legend = {first.str(), second.str(), third.str()};
  for (size_t i = 0; i < legend.size(); ++i) {
    const cv::Point org(8, static_cast<int>((i + 1) * 40 * font + 6));
    cv::putText(image, legend[i], org, cv::FONT_HERSHEY_SIMPLEX, font, cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
    cv::putText(image, legend[i], org, cv::FONT_HERSHEY_SIMPLEX, font, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  }
  WritePng(path, picture, {.compression = kPngOpenCvDefault});
}

}  // namespace

std::string CalibrationReportYaml(const CalibrationResult& r, const CalibrationOptions& options) {
  YAML::Emitter out;
  out << YAML::Comment("legtrack calibration report. Residual = projected - observed, pixels (OpenCV pixel "
                       "convention). Standard deviations from the covariance of the final solve.");
  out << YAML::BeginMap;
  const CalibrationSummary& s = r.summary;
  out << YAML::Key << "summary" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "termination" << YAML::Value << CalibrationTerminationToString(s.termination);
  out << YAML::Key << "usable" << YAML::Value << s.IsSolutionUsable();
  if (!s.unusable_because.empty()) {
    out << YAML::Key << "unusable_because" << YAML::Value << YAML::BeginSeq;
    for (const std::string& why : s.unusable_because) out << why;
    out << YAML::EndSeq;
  }
  out << YAML::Key << "message" << YAML::Value << s.message;
  out << YAML::Key << "iterations" << YAML::Value << s.iterations;
  out << YAML::Key << "initial_cost" << YAML::Value << YamlNumber(s.initial_cost);
  out << YAML::Key << "final_cost" << YAML::Value << YamlNumber(s.final_cost);
  out << YAML::Key << "initial_rms_px" << YAML::Value << YamlNumber(s.initial_rms_px);
  out << YAML::Key << "rms_px" << YAML::Value << YamlNumber(s.rms_px);
  out << YAML::Key << "observations" << YAML::Value << s.num_observations;
  out << YAML::Key << "outliers" << YAML::Value << s.num_outliers;
  out << YAML::Key << "cameras" << YAML::Value << s.num_cameras;
  out << YAML::Key << "instants" << YAML::Value << s.num_instants;
  out << YAML::Key << "world_frame_instant" << YAML::Value << r.world_frame_instant;
  if (!s.max_pixel_sigma_camera.empty()) {
    out << YAML::Key << "pixel_standard_deviation" << YAML::Value << YAML::Flow << YAML::BeginMap;
    out << YAML::Key << "max_image_px" << YAML::Value << YamlNumber(Round(s.max_pixel_sigma_px));
    out << YAML::Key << "camera" << YAML::Value << s.max_pixel_sigma_camera;
    out << YAML::Key << "max_observed_px" << YAML::Value << YamlNumber(Round(s.max_pixel_sigma_observed_px));
    out << YAML::EndMap;
  }
  out << YAML::Key << "seconds" << YAML::Value << YAML::Flow << YAML::BeginMap;
  out << YAML::Key << "initialization" << YAML::Value << YamlNumber(Round(s.initialization_seconds, 1e3));
  out << YAML::Key << "solve" << YAML::Value << YamlNumber(Round(s.solve_seconds, 1e3));
  out << YAML::Key << "covariance" << YAML::Value << YamlNumber(Round(s.covariance_seconds, 1e3));
  out << YAML::Key << "diagnostics" << YAML::Value << YamlNumber(Round(s.diagnostics_seconds, 1e3));
  out << YAML::Key << "total" << YAML::Value << YamlNumber(Round(s.total_seconds, 1e3));
  out << YAML::EndMap << YAML::EndMap;

  out << YAML::Key << "warnings" << YAML::Value << YAML::BeginSeq;
  for (const auto& w : r.warnings) out << w;
  out << YAML::EndSeq;

  out << YAML::Key << "cameras" << YAML::Value << YAML::BeginSeq;
  for (size_t c = 0; c < r.cameras.size(); ++c) {
    const CameraReport& cr = r.cameras[c];
    out << YAML::BeginMap;
    out << YAML::Key << "name" << YAML::Value << cr.camera;
    out << YAML::Key << "views" << YAML::Value << cr.num_views;
    out << YAML::Key << "posed_views" << YAML::Value << cr.num_posed_views;
    out << YAML::Key << "observations" << YAML::Value << cr.num_observations;
    out << YAML::Key << "outliers" << YAML::Value << cr.num_outliers;
    out << YAML::Key << "rms_px" << YAML::Value << YamlNumber(Round(cr.rms_px));
    out << YAML::Key << "initial_rms_px" << YAML::Value << YamlNumber(Round(cr.initial_rms_px));
    out << YAML::Key << "coverage" << YAML::Value << YamlNumber(Round(cr.coverage, 1e4));
    if (c < r.uncertainty.size() && r.uncertainty[c].valid) {
      const CameraUncertainty& u = r.uncertainty[c];
      out << YAML::Key << "standard_deviation" << YAML::Value << YAML::BeginMap;
      out << YAML::Key << "focal_px";
      EmitNumberList(out, {Round(u.fx_px), Round(u.fy_px)});
      out << YAML::Key << "principal_point_px";
      EmitNumberList(out, {Round(u.cx_px), Round(u.cy_px)});
      out << YAML::Key << "distortion";
      EmitNumberList(out, {Round(u.distortion(0), 1e9), Round(u.distortion(1), 1e9), Round(u.distortion(2), 1e9),
                           Round(u.distortion(3), 1e9), Round(u.distortion(4), 1e9)});
      out << YAML::Key << "centre_mm";
      EmitNumberList(out, {Round(u.centre_mm.x()), Round(u.centre_mm.y()), Round(u.centre_mm.z())});
      out << YAML::Key << "rotation_deg";
      EmitNumberList(out, {Round(u.rotation_deg.x()), Round(u.rotation_deg.y()), Round(u.rotation_deg.z())});
      out << YAML::EndMap;
    }
    if (c < r.pixel_uncertainty.size() && r.pixel_uncertainty[c].valid) {
      const CameraPixelUncertainty& u = r.pixel_uncertainty[c];
      out << YAML::Key << "pixel_standard_deviation" << YAML::Value << YAML::BeginMap;
      out << YAML::Key << "max_image_px" << YAML::Value << YamlNumber(Round(u.max_image_px));
      out << YAML::Key << "max_image_at_px";
      EmitNumberList(out, {Round(u.max_image_at.x()), Round(u.max_image_at.y())});
      out << YAML::Key << "max_image_where" << YAML::Value << u.max_image_where;
      if (u.has_observed) {
        out << YAML::Key << "max_observed_px" << YAML::Value << YamlNumber(Round(u.max_observed_px));
        out << YAML::Key << "max_observed_at_px";
        EmitNumberList(out, {Round(u.max_observed_at.x()), Round(u.max_observed_at.y())});
        out << YAML::Key << "max_observed_where" << YAML::Value << u.max_observed_where;
        out << YAML::Key << "observed_hull_fraction" << YAML::Value << YamlNumber(Round(u.observed_hull_fraction, 1e4));
      }
      out << YAML::Key << "principal_point_px" << YAML::Value << YamlNumber(Round(u.principal_point_px));
      out << YAML::EndMap;
    }
    out << YAML::EndMap;
  }
  out << YAML::EndSeq;

  const WandCheck& w = r.wand;
  out << YAML::Key << "wand_check" << YAML::Value << YAML::BeginMap;
  if (!w.not_applicable.empty()) out << YAML::Key << "not_applicable" << YAML::Value << w.not_applicable;
  out << YAML::Key << "distances" << YAML::Value << w.num_distances;
  out << YAML::Key << "instants" << YAML::Value << w.num_instants;
  out << YAML::Key << "mean_abs_error_mm" << YAML::Value << YamlNumber(Round(w.mean_abs_error_mm));
  out << YAML::Key << "rms_error_mm" << YAML::Value << YamlNumber(Round(w.rms_error_mm));
  out << YAML::Key << "max_abs_error_mm" << YAML::Value << YamlNumber(Round(w.max_abs_error_mm));
  out << YAML::Key << "worst" << YAML::Value << w.worst;
  out << YAML::EndMap;

  out << YAML::Key << "time_offsets" << YAML::Value << YAML::BeginSeq;
  for (const auto& t : r.time_offsets) {
    out << YAML::Flow << YAML::BeginMap;
    out << YAML::Key << "camera" << YAML::Value << t.camera;
    out << YAML::Key << "instants" << YAML::Value << t.num_instants;
    out << YAML::Key << "offset_frames" << YAML::Value << YamlNumber(Round(t.offset_frames));
    out << YAML::Key << "standard_error_frames" << YAML::Value << YamlNumber(Round(t.standard_error_frames));
    out << YAML::Key << "offset_seconds" << YAML::Value << YamlNumber(Round(t.offset_seconds, 1e9));
    out << YAML::Key << "suspicious" << YAML::Value << t.suspicious;
    out << YAML::EndMap;
  }
  out << YAML::EndSeq;

  auto emit_observation = [&](const ObservationResidual& o) {
    out << YAML::Flow << YAML::BeginMap;
    out << YAML::Key << "camera" << YAML::Value << o.camera;
    out << YAML::Key << "frame" << YAML::Value << o.frame;
    out << YAML::Key << "tag" << YAML::Value << o.tag_id;
    out << YAML::Key << "corner" << YAML::Value << o.corner;
    out << YAML::Key << "residual_px" << YAML::Value << YamlNumber(Round(o.Norm()));
    out << YAML::EndMap;
  };
  std::vector<const ObservationResidual*> sorted;
  for (const auto& o : r.observations) sorted.push_back(&o);
  std::sort(sorted.begin(), sorted.end(),
            [](const ObservationResidual* a, const ObservationResidual* b) { return a->Norm() > b->Norm(); });
  out << YAML::Key << "rejected_outliers" << YAML::Value << YAML::BeginSeq;
  for (const auto* o : sorted)
    if (o->outlier) emit_observation(*o);
  out << YAML::EndSeq;
  out << YAML::Key << "worst_observations" << YAML::Value << YAML::BeginSeq;
  int n = 0;
  for (const auto* o : sorted) {
    if (o->outlier) continue;
    if (n++ >= options.num_worst_observations) break;
    emit_observation(*o);
  }
  out << YAML::EndSeq;

  out << YAML::Key << "images" << YAML::Value << YAML::BeginSeq;
  for (const auto& i : r.images) {
    out << YAML::Flow << YAML::BeginMap << YAML::Key << "camera" << YAML::Value << i.camera << YAML::Key << "frame"
        << YAML::Value << i.frame << YAML::Key << "observations" << YAML::Value << i.num_observations << YAML::Key
        << "rms_px" << YAML::Value << YamlNumber(Round(i.rms_px)) << YAML::EndMap;
  }
  out << YAML::EndSeq;
  out << YAML::Key << "tags" << YAML::Value << YAML::BeginSeq;
  for (const auto& t : r.tags) {
    out << YAML::Flow << YAML::BeginMap << YAML::Key << "id" << YAML::Value << t.tag_id << YAML::Key
        << "observations" << YAML::Value << t.num_observations << YAML::Key << "rms_px" << YAML::Value
        << YamlNumber(Round(t.rms_px)) << YAML::EndMap;
  }
  out << YAML::EndSeq;
  out << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

std::string CalibrationOptionsYaml(const CalibrationOptions& o, const CalibrationRunInputs& in) {
  YAML::Emitter out;
  out << YAML::BeginMap;
  out << YAML::Key << "program" << YAML::Value << VersionString();
  out << YAML::Key << "inputs" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "target" << YAML::Value << in.target.string();
  out << YAML::Key << "images" << YAML::Value << in.images.string();
  out << YAML::Key << "detections" << YAML::Value << in.detections.string();
  out << YAML::Key << "fixed_intrinsics" << YAML::Value << in.fixed_intrinsics.string();
  out << YAML::Key << "out" << YAML::Value << in.out.string();
  out << YAML::EndMap;
  out << YAML::Key << "intrinsics" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "estimate_k3" << YAML::Value << o.intrinsics.estimate_k3;
  out << YAML::Key << "estimate_tangential" << YAML::Value << o.intrinsics.estimate_tangential;
  out << YAML::Key << "estimate_radial" << YAML::Value << o.intrinsics.estimate_radial;
  out << YAML::Key << "estimate_principal_point" << YAML::Value << o.intrinsics.estimate_principal_point;
  out << YAML::EndMap;
  out << YAML::Key << "plausibility" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "max_focal_change" << YAML::Value << YamlNumber(o.plausibility.max_focal_change);
  out << YAML::Key << "max_focal_sd_fraction" << YAML::Value << YamlNumber(o.plausibility.max_focal_sd_fraction);
  out << YAML::Key << "max_principal_point_sd_fraction" << YAML::Value
      << YamlNumber(o.plausibility.max_principal_point_sd_fraction);
  out << YAML::Key << "check_cols" << YAML::Value << o.plausibility.check_cols;
  out << YAML::Key << "check_rows" << YAML::Value << o.plausibility.check_rows;
  out << YAML::EndMap;
  out << YAML::Key << "floor_frame" << YAML::Value << o.world.floor_frame;
  out << YAML::Key << "reference_camera" << YAML::Value << o.reference_camera;
  out << YAML::Key << "min_face_tags" << YAML::Value << o.min_face_tags;
  out << YAML::Key << "min_pnp_tags" << YAML::Value << o.min_pnp_tags;
  out << YAML::Key << "min_planar_views" << YAML::Value << o.min_planar_views;
  out << YAML::Key << "max_planar_views" << YAML::Value << o.max_planar_views;
  out << YAML::Key << "huber_scale_px" << YAML::Value << YamlNumber(o.huber_scale_px);
  out << YAML::Key << "outlier_sigmas" << YAML::Value << YamlNumber(o.outlier_sigmas);
  out << YAML::Key << "min_outlier_px" << YAML::Value << YamlNumber(o.min_outlier_px);
  out << YAML::Key << "max_iterations" << YAML::Value << o.max_iterations;
  out << YAML::Key << "function_tolerance" << YAML::Value << YamlNumber(o.function_tolerance);
  out << YAML::Key << "parameter_tolerance" << YAML::Value << YamlNumber(o.parameter_tolerance);
  out << YAML::Key << "num_threads" << YAML::Value << o.num_threads;
  out << YAML::Key << "compute_covariance" << YAML::Value << o.compute_covariance;
  out << YAML::Key << "num_worst_observations" << YAML::Value << o.num_worst_observations;
  out << YAML::Key << "frame_rate" << YAML::Value << YamlNumber(o.frame_rate);
  out << YAML::Key << "time_offset_sigmas" << YAML::Value << YamlNumber(o.time_offset_sigmas);
  out << YAML::Key << "min_time_offset_frames" << YAML::Value << YamlNumber(o.min_time_offset_frames);
  out << YAML::Key << "min_views_warning" << YAML::Value << o.min_views_warning;
  out << YAML::Key << "min_coverage_warning" << YAML::Value << YamlNumber(o.min_coverage_warning);
  out << YAML::Key << "pixel_uncertainty" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "grid_cols" << YAML::Value << o.pixel_uncertainty.grid_cols;
  out << YAML::Key << "grid_rows" << YAML::Value << o.pixel_uncertainty.grid_rows;
  out << YAML::Key << "max_extrapolation_ratio" << YAML::Value << YamlNumber(o.pixel_uncertainty.max_extrapolation_ratio);
  out << YAML::Key << "min_extrapolation_px" << YAML::Value << YamlNumber(o.pixel_uncertainty.min_extrapolation_px);
  out << YAML::Key << "warn" << YAML::Value << o.pixel_uncertainty.warn;
  out << YAML::EndMap;
  out << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

void WriteCalibrationOutputs(const CalibrationResult& result, const CalibrationOptions& options,
                             const CalibrationRunInputs& inputs) {
  const fs::path& rig = inputs.out;
  WriteFileAtomically(Beside(rig, "_report.yaml"), CalibrationReportYaml(result, options));
  WriteFileAtomically(Beside(rig, "_options.yaml"), CalibrationOptionsYaml(options, inputs));
  for (const Camera& camera : result.rig.cameras) {
    WriteCoverage(Beside(rig, "_coverage_" + camera.name + ".png"), camera, result);
    for (const CameraPixelUncertainty& u : result.pixel_uncertainty) {
      if (u.camera == camera.name && u.valid) {
        WriteUncertaintyMap(Beside(rig, "_uncertainty_" + camera.name + ".png"), camera, u, result, options);
      }
    }
  }
  WriteRig(rig, result.rig);
}

CalibrationResult RunCalibration(const CalibrationRunInputs& inputs, const CalibrationOptions& options,
                                 const DetectionRunOptions& detection_options) {
  options.Validate();
  if (inputs.out.empty()) ThrowInputError("--out", "no output rig file given");
  if (inputs.images.empty() && inputs.detections.empty()) {
    ThrowInputError("--images/--detections", "neither given", "Give the images folder, a detections folder, or both");
  }
  CheckOutputFile(inputs.out, "--out");
  const Target target = ReadTarget(inputs.target);
  // Without --fixed-intrinsics every camera's intrinsics need the target's planar views.
  if (inputs.fixed_intrinsics.empty()) CheckTargetPlanes(target, inputs.target.string(), options.min_face_tags);
  std::optional<Rig> fixed;
  if (!inputs.fixed_intrinsics.empty()) fixed = ReadRig(inputs.fixed_intrinsics);
  // The detection cache, detections, rig, report, options and pictures together or not at all (a
  // folder at a destination, an image that cannot be read, a full disk: none of them is left).
  OutputTransaction transaction;
  Detections detections;
  CalibrationRunInputs resolved = inputs;
  if (!inputs.images.empty()) {
    if (resolved.detections.empty()) resolved.detections = Beside(inputs.out, "_detections");
    CheckOutputFolder(resolved.detections, "--detections");
    DetectionRunSummary summary;
    detections = RunDetection(target, inputs.images, resolved.detections, detection_options, &summary);
    LogInfo(summary.BriefReport());
    for (const auto& w : summary.warnings) LogWarning(w);
  } else {
    detections = ReadDetections(inputs.detections);
  }
  const std::string target_kind = target.IsPointTarget() ? target.kind : "";
  if (detections.point_target != target_kind) {
    ThrowInputError(inputs.detections.string(),
                    "detections of " + (detections.point_target.empty() ? std::string("tags") : detections.point_target) +
                        " but the target is " + (target_kind.empty() ? std::string("a tag target") : "a " + target_kind),
                    "Detect again with this target (legtrack-calibrate detect)");
  }
  if (!target.IsPointTarget() && detections.family != target.family) {
    ThrowInputError(inputs.detections.string(),
                    std::string("detections of family ") + TagFamilyToString(detections.family) +
                        " but the target is " + TagFamilyToString(target.family));
  }
  CalibrationResult result = Calibrate(target, detections, options, fixed ? &*fixed : nullptr);
  WriteCalibrationOutputs(result, options, resolved);
  transaction.Commit();
  return result;
}

}  // namespace legtrack
