// The printable sheets of every target are black axis-aligned rectangles (tag
// cells, chessboard squares, ArUco cells, corner squares) on white; this draws them with exact area
// coverage per pixel, so the print and the target YAML agree to a fraction of a dot.
#pragma once

#include <vector>

#include "calib/image.h"

namespace legtrack {

// A black rectangle in pixel-edge coordinates of the sheet ([0, width] x [0, height]).
struct SheetRect {
  double x0, y0, x1, y1;
};

// White sheet with the rectangles in black, each pixel's gray the uncovered share of its area.
// The rectangles must not overlap (their areas add).
ImageU8 RasterizeBlackRects(std::vector<SheetRect> rects, int width, int height);

}  // namespace legtrack
