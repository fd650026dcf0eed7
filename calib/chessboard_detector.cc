// Chessboard detection with OpenCV (calib/point_detector.h): the corners of a fully found board,
// identified by their position (row by row, OpenCV's patternSize order, put into the board's own
// numbering by CanonicalOrder), refined with cornerSubPix.
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

#include "calib/point_detector.h"
#include "core/cv_view.h"

namespace legtrack::internal {
namespace {

// Mean grey value in a 3 x 3 neighbourhood of a sub-pixel position; -1 outside the image.
double SampleGrey(const cv::Mat& gray, const cv::Point2f& p) {
  const int x = static_cast<int>(std::lround(p.x)), y = static_cast<int>(std::lround(p.y));
  if (x < 1 || y < 1 || x + 1 >= gray.cols || y + 1 >= gray.rows) return -1;
  double sum = 0;
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx) sum += gray.at<uint8_t>(y + dy, x + dx);
  return sum / 9;
}

// Puts OpenCV's corner list into the board's numbering (calib/point_target.h). OpenCV may start at
// any outer corner. Seen from the front, the board's x (along a row) and y (down the rows) keep the
// image's handedness, so a list whose first row and first column turn the other way is read with its
// rows in reverse order. Then square (0, 0), beyond corner 0, must be black: where it is white (and
// its neighbours along the outer row and column are darker), the list runs from the opposite end and
// is reversed. Boards with an odd number of squares one way and even the other look different after
// a half turn, so this fixes the numbering; for others the half turn stays open.
void CanonicalOrder(const cv::Mat& gray, const cv::Size& pattern, std::vector<cv::Point2f>* corners) {
  const int nx = pattern.width, ny = pattern.height;
  auto at = [&](int col, int row) -> cv::Point2f& { return (*corners)[row * nx + col]; };
  const cv::Point2f ex = at(1, 0) - at(0, 0), ey = at(0, 1) - at(0, 0);
  if (ex.x * ey.y - ex.y * ey.x < 0) {
    for (int row = 0; row < ny / 2; ++row)
      for (int col = 0; col < nx; ++col) std::swap(at(col, row), at(col, ny - 1 - row));
  }
  if ((nx + ny) % 2 == 0) return;  // squares nx + 1, ny + 1: one odd, one even
  const cv::Point2f p0 = at(0, 0), dx = at(1, 0) - p0, dy = at(0, 1) - p0;
  const double corner_square = SampleGrey(gray, p0 - 0.5f * dx - 0.5f * dy);    // square (0, 0)
  const double along_row = SampleGrey(gray, p0 + 0.5f * dx - 0.5f * dy);        // square (1, 0)
  const double along_column = SampleGrey(gray, p0 - 0.5f * dx + 0.5f * dy);     // square (0, 1)
  if (corner_square < 0 || along_row < 0 || along_column < 0) return;  // off the image: keep OpenCV's
  if (corner_square > 0.5 * (along_row + along_column)) std::reverse(corners->begin(), corners->end());
}

}  // namespace

std::vector<PointDetection> DetectChessboard(const PointBoard& board, const PointDetectorOptions& options,
                                             const ImageU8& image) {
  const cv::Mat gray = CvView(image);  // gray: checked by PointDetector::Detect
  const cv::Size pattern(board.InnerCornersX(), board.InnerCornersY());
  std::vector<cv::Point2f> corners;
  bool found = false;
  if (options.chessboard_method == ChessboardMethod::kClassic) {
    // The flags of OpenCV's calibration sample (samples/cpp/calibration.cpp).
    found = cv::findChessboardCorners(gray, pattern, corners,
                                      cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_FAST_CHECK |
                                          cv::CALIB_CB_NORMALIZE_IMAGE);
  } else {
    found = cv::findChessboardCornersSB(gray, pattern, corners,
                                        cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_EXHAUSTIVE | cv::CALIB_CB_ACCURACY);
  }
  if (!found || corners.size() != static_cast<size_t>(board.NumPoints())) return {};
  // Smallest distance between grid neighbours: bounds the refinement window.
  double spacing = std::numeric_limits<double>::infinity();
  for (int r = 0; r < pattern.height; ++r) {
    for (int c = 0; c < pattern.width; ++c) {
      const cv::Point2f& p = corners[r * pattern.width + c];
      if (c + 1 < pattern.width) spacing = std::min(spacing, static_cast<double>(cv::norm(p - corners[r * pattern.width + c + 1])));
      if (r + 1 < pattern.height) spacing = std::min(spacing, static_cast<double>(cv::norm(p - corners[(r + 1) * pattern.width + c])));
    }
  }
  const int h = SubPixHalfWindow(spacing, options);
  cv::cornerSubPix(gray, corners, cv::Size(h, h), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 30, 1e-4));
  CanonicalOrder(gray, pattern, &corners);
  std::vector<PointDetection> points;
  for (size_t k = 0; k < corners.size(); ++k) {
    points.push_back({static_cast<int>(k), Eigen::Vector2d(corners[k].x, corners[k].y)});
  }
  return points;
}

}  // namespace legtrack::internal
