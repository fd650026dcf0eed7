// Chessboard detection with OpenCV (calib/point_detector.h): the corners of a fully found board,
// identified by their position (row by row, OpenCV's patternSize order), refined with cornerSubPix.
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <limits>

#include "calib/point_detector.h"

namespace legtrack::calib::internal {

std::vector<PointDetection> DetectChessboard(const PointBoard& board, const PointDetectorOptions& options,
                                             const GrayImage& image) {
  const cv::Mat gray(image.height, image.width, CV_8UC1, const_cast<uint8_t*>(image.pixels.data()));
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
  std::vector<PointDetection> points;
  for (size_t k = 0; k < corners.size(); ++k) {
    points.push_back({static_cast<int>(k), Eigen::Vector2d(corners[k].x, corners[k].y)});
  }
  return points;
}

}  // namespace legtrack::calib::internal
