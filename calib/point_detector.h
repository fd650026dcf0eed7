// Detection of point targets (calib/point_target.h): chessboards (calib/chessboard_detector.cc) and
// ChArUco boards (calib/charuco_detector.cc), both with OpenCV 4.6 (calib3d, aruco).
//
// Pixel convention: OpenCV's, pixel centres at integer coordinates, the project's own (DESIGN.md), so
// cv::findChessboardCorners / cornerSubPix output passes unchanged. OpenCV 4.6's
// cv::aruco::interpolateCornersCharuco does not: its corners sit +0.5 px off the true saddle in x
// and y (measured on a drawn board: (150.0, 150.0) for a corner at (149.5, 149.5)), following the
// marker corners of detectMarkers. The ChArUco detector therefore refines every interpolated corner
// again with cv::cornerSubPix at the saddle, which the tests pin to < 0.05 px on rendered boards.
#pragma once

#include <Eigen/Core>

#include <memory>
#include <string>
#include <vector>

#include "calib/image.h"
#include "calib/target.h"

namespace legtrack {

// One identified point in an image (a chessboard or ChArUco corner).
struct PointDetection {
  int id = 0;                                        // calib/point_target.h point id
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();   // OpenCV convention

  bool operator==(const PointDetection& other) const = default;
};

enum class ChessboardMethod {
  // cv::findChessboardCorners (adaptive threshold, normalised image) and cv::cornerSubPix: what
  // OpenCV's calibration sample (the chessboard reference in ../shared/data) does.
  kClassic,
  // cv::findChessboardCornersSB (sector-based, CALIB_CB_ACCURACY): more robust to blur and noise.
  // Both methods end with the same cv::cornerSubPix refinement (below).
  kSectorBased,
};
std::string ChessboardMethodToString(ChessboardMethod method);  // "classic", "sb"
// InputError naming `where`, the name and the accepted names for an unknown name.
ChessboardMethod StringToChessboardMethod(const std::string& name, const std::string& where = "chessboard_method");

struct PointDetectorOptions {
  ChessboardMethod chessboard_method = ChessboardMethod::kClassic;
  // Largest half-size of the cornerSubPix window, pixels (>= 1): the window is (2h+1)^2 with
  // h = min(this, 0.4 x the smallest distance between neighbouring corners in the image, at least 2),
  // so it never reaches the next corner. 11: OpenCV's calibration sample (the reference's setting).
  int max_subpix_half_window = 11;
  // Bound the window by the corner spacing as above. Off: always (2 max + 1)^2, as OpenCV's
  // calibration sample does; on OpenCV's left chessboard set (../shared/data) that moves the six
  // corners of one edge row of left02 by 2-6 px (the 23 x 23 window reaches past the board's edge,
  // squares are 22 px there) and is what gives the sample's reference its 1.2 px RMS on that view.
  bool limit_subpix_window = true;
  // ChArUco: an image counts as showing the board with at least this many corners (>= 4; fewer give
  // no usable homography for the intrinsics' initialisation).
  int min_charuco_corners = 6;

  // InputError naming the field.
  void Validate() const;
};
// Canonical one-line text of the board and the options (the detection cache key includes it).
std::string PointDetectorOptionsKey(const Target& target, const PointDetectorOptions& options);

// Detector for one point target; thread-compatible (Detect is const and shares no state).
class PointDetector {
 public:
  PointDetector(const Target& target, const PointDetectorOptions& options);  // target.IsPointTarget()
  ~PointDetector();
  PointDetector(const PointDetector&) = delete;
  PointDetector& operator=(const PointDetector&) = delete;

  // Points sorted by id. Chessboard: all points or none (a board not fully found gives nothing);
  // ChArUco: the interpolated corners, none when fewer than min_charuco_corners. `image` is gray (one
  // channel); aborts otherwise (a programming error).
  std::vector<PointDetection> Detect(const ImageU8& image) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

namespace internal {
// The two detectors (chessboard_detector.cc, charuco_detector.cc).
std::vector<PointDetection> DetectChessboard(const PointBoard& board, const PointDetectorOptions& options,
                                             const ImageU8& image);
struct CharucoState;
std::shared_ptr<const CharucoState> MakeCharucoState(const Target& target);
std::vector<PointDetection> DetectCharuco(const CharucoState& state, const PointDetectorOptions& options,
                                          const ImageU8& image);
// Half-size of the cornerSubPix window for corners whose closest neighbours are `spacing_px` apart
// (max_subpix_half_window when limit_subpix_window is off).
int SubPixHalfWindow(double spacing_px, const PointDetectorOptions& options);
}  // namespace internal

}  // namespace legtrack
