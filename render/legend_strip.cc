#include "render/legend_strip.h"

#include <algorithm>
#include <cmath>
#include <utility>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "core/csv.h"
#include "core/cv_view.h"
#include "core/error.h"

namespace legtrack {
namespace {

constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;

struct TextSize {
  int width = 0, height = 0, baseline = 0;
};

TextSize Measure(const std::string& text, double scale, int thickness = 1) {
  if (text.empty()) return {};
  int baseline = 0;
  const cv::Size size = cv::getTextSize(text, kFont, scale, thickness, &baseline);
  return {size.width, size.height, baseline};
}

cv::Scalar Bgr(const Bgr8& c) { return cv::Scalar(c.b, c.g, c.r); }

void PutText(cv::Mat& image, const std::string& text, cv::Point bottom_left, double scale, const Bgr8& colour,
             int thickness = 1) {
  if (!text.empty()) cv::putText(image, text, bottom_left, kFont, scale, Bgr(colour), thickness, cv::LINE_AA);
}

}  // namespace

void LegendStripOptions::Validate() const {
  if (!(font_scale > 0) || !std::isfinite(font_scale)) {
    ThrowInputError("LegendStripOptions.font_scale = " + FormatDouble(font_scale), "expected a finite number > 0");
  }
}

ImageU8 DrawLegendStrip(const std::vector<LegendItem>& items, int width, const LegendStripOptions& options) {
  options.Validate();
  if (width < 1) ThrowInputError("legend width", "= " + std::to_string(width) + ", expected >= 1");
  if (items.empty()) return ImageU8();
  const double scale = options.font_scale;
  const int thickness = scale >= 1.0 ? 2 : 1;
  const TextSize ag = Measure("Ag", scale, thickness);
  const int text_height = ag.height + ag.baseline;
  const int pad = std::max(3, text_height / 3);      // margin around, and between rows
  const int swatch = std::max(6, ag.height);          // square side
  const int gap = std::max(4, text_height / 3);       // swatch to label
  const int spacing = std::max(8, 2 * text_height / 3);  // between items
  std::vector<int> item_width;
  int widest = 0;
  for (const LegendItem& item : items) {
    const int w = (item.swatch ? swatch + gap : 0) + Measure(item.label, scale, thickness).width;
    item_width.push_back(w);
    widest = std::max(widest, w);
  }
  const int strip_width = std::max(width, widest + 2 * pad);
  // Rows: place items while they fit (each row starts with an item even if only it fits).
  std::vector<std::pair<int, int>> at;  // x, row per item
  int x = pad, row = 0;
  for (size_t i = 0; i < items.size(); ++i) {
    // A note after a swatch stands further off, so it does not read as that swatch's label.
    if (i > 0 && !items[i].swatch && items[i - 1].swatch) x += 2 * spacing;
    if (x > pad && x + item_width[i] > strip_width - pad) {
      x = pad;
      ++row;
    }
    at.emplace_back(x, row);
    x += item_width[i] + spacing;
  }
  const int row_height = text_height + pad;
  const int height = pad + (row + 1) * row_height;
  cv::Mat image(height, strip_width, CV_8UC3, Bgr(options.background));
  for (size_t i = 0; i < items.size(); ++i) {
    const int top = pad + at[i].second * row_height;
    int left = at[i].first;
    if (items[i].swatch) {
      const int y0 = top + (ag.height - swatch) / 2;
      cv::rectangle(image, cv::Point(left, y0), cv::Point(left + swatch - 1, y0 + swatch - 1), Bgr(items[i].colour),
                    cv::FILLED);
      left += swatch + gap;
    }
    PutText(image, items[i].label, cv::Point(left, top + ag.height), scale, options.text_colour, thickness);
  }
  ImageU8 out(strip_width, height, 3);
  cv::Mat view = CvView(out);
  image.copyTo(view);
  return out;
}

}  // namespace legtrack
