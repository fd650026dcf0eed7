// Legend strips of other pictures (the model tool's poses, the scan fit's picture): image annotation
// stacked under a rendered image, drawn with OpenCV's Hershey text (in legtrack::render_io; plots
// are legtrack-plot's, render/chart.h).
#pragma once

#include <string>
#include <vector>

#include "core/image.h"

namespace legtrack {

// One legend entry: a filled swatch of `colour` and its label, or the label alone (a note on how the
// picture is laid out, e.g. which row is which view).
struct LegendItem {
  std::string label;
  Bgr8 colour = Bgr8::FromRgb(0, 0, 0);
  bool swatch = true;
};

struct LegendStripOptions {
  double font_scale = 0.5;  // OpenCV Hershey simplex scale of the labels (> 0)
  Bgr8 background = Bgr8::FromRgb(255, 255, 255);
  Bgr8 text_colour = Bgr8::FromRgb(0, 0, 0);
  // Throws InputError naming the field when a value is out of range.
  void Validate() const;
};

// A legend strip: the items left to right in rows, each kept whole (a row breaks between items; a
// note after a swatch item stands further off), with a margin around. Its width is `width`, or the widest item and the margins when that is wider (a
// caller stacking it under a narrower picture widens the picture: nothing is cut off); its height
// fits its rows. 3 channels (BGR). No item: a 0 x 0 image. InputError for width < 1 or bad options.
ImageU8 DrawLegendStrip(const std::vector<LegendItem>& items, int width, const LegendStripOptions& options = {});

}  // namespace legtrack
