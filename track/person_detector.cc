#include "track/person_detector.h"

#include <algorithm>
#include <opencv2/imgproc.hpp>
#include <opencv2/objdetect.hpp>
#include <sstream>

#include "core/cv_view.h"
#include "core/error.h"
#include "core/option_fields.h"

namespace legtrack {

void PersonDetectorOptions::Validate() const {
  auto fail = [](const char* field, const auto& value, const char* rule) {
    std::ostringstream where;
    where << "PersonDetectorOptions." << field << " = " << value;
    ThrowInputError(where.str(), rule);
  };
  if (rows < 128 || rows > 4096) fail("rows", rows, "must be in [128, 4096] (the detector's window is 128 rows)");
  if (!(min_score >= 0.0 && min_score <= 10.0)) fail("min_score", min_score, "must be in [0, 10]");
  if (!(median_aperture == 0 || median_aperture == 1 || median_aperture == 3 || median_aperture == 5)) {
    fail("median_aperture", median_aperture, "must be 0 or 1 (no filter), 3 or 5");
  }
}

void VisitFields(PersonDetectorOptions& o, OptionVisitor& v) {
  v.Field({"enabled", "Find people with OpenCV's HOG person detector for the floor search", kNoFlag}, &o.enabled);
  v.Field({"rows", "Rows the image is scaled to before detection", kNoFlag}, &o.rows);
  v.Field({"min_score", "Boxes with a lower detector score are dropped", kNoFlag}, &o.min_score);
  v.Field({"median_aperture", "Median filter aperture before detection (0: none; 3 or 5)", kNoFlag}, &o.median_aperture);
}

std::vector<PersonBox> DetectPeople(const ImageU8& image, const PersonDetectorOptions& options) {
  options.Validate();
  std::vector<PersonBox> out;
  if (!options.enabled || image.empty()) return out;
  const cv::Mat view = CvView(image);
  cv::Mat gray;
  if (image.channels == 3) {
    cv::cvtColor(view, gray, cv::COLOR_BGR2GRAY);
  } else {
    gray = view;
  }
  if (options.median_aperture > 1) {
    cv::Mat filtered;
    cv::medianBlur(gray, filtered, options.median_aperture);
    gray = filtered;
  }
  const double scale = std::min(1.0, static_cast<double>(options.rows) / image.height);
  cv::Mat scaled;
  if (scale < 1.0) {
    cv::resize(gray, scaled, cv::Size(), scale, scale, cv::INTER_AREA);
  } else {
    scaled = gray;
  }
  if (scaled.rows < 128 || scaled.cols < 64) return out;
  cv::HOGDescriptor hog;  // 64 x 128 window, OpenCV's defaults
  hog.setSVMDetector(cv::HOGDescriptor::getDefaultPeopleDetector());
  std::vector<cv::Rect> boxes;
  std::vector<double> weights;
  // Window stride 8, padding 16, pyramid step 1.05, group threshold 2: OpenCV's example settings.
  hog.detectMultiScale(scaled, boxes, weights, 0.0, cv::Size(8, 8), cv::Size(16, 16), 1.05, 2.0);
  for (size_t i = 0; i < boxes.size(); ++i) {
    const double w = i < weights.size() ? weights[i] : 0.0;
    if (w < options.min_score) continue;
    const cv::Rect& b = boxes[i];
    out.push_back({b.x / scale, b.y / scale, (b.x + b.width) / scale, (b.y + b.height) / scale, w});
  }
  std::sort(out.begin(), out.end(), [](const PersonBox& a, const PersonBox& b) { return a.score > b.score; });
  return out;
}

double BoxIoU(const PersonBox& a, const PersonBox& b) {
  const double w = std::min(a.x1, b.x1) - std::max(a.x0, b.x0), h = std::min(a.y1, b.y1) - std::max(a.y0, b.y0);
  if (w <= 0.0 || h <= 0.0) return 0.0;
  const double inter = w * h;
  const double area_a = (a.x1 - a.x0) * (a.y1 - a.y0), area_b = (b.x1 - b.x0) * (b.y1 - b.y0);
  return inter / (area_a + area_b - inter);
}

}  // namespace legtrack
