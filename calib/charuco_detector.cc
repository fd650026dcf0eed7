// ArUco dictionaries and ChArUco detection with OpenCV 4.6 aruco (calib/point_detector.h,
// calib/point_target.h): detectMarkers, interpolateCornersCharuco (local homographies, no camera
// model), then cornerSubPix at the saddle (OpenCV 4.6's interpolated corners are +0.5 px off).
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <limits>
#include <map>

#include "calib/point_detector.h"
#include "calib/point_target.h"
#include "core/cv_view.h"
#include "core/error.h"
#include "core/text.h"

namespace legtrack {
namespace {

const std::vector<std::pair<std::string, cv::aruco::PREDEFINED_DICTIONARY_NAME>>& Dictionaries() {
  using namespace cv::aruco;  // NOLINT: the enum's names
  static const std::vector<std::pair<std::string, PREDEFINED_DICTIONARY_NAME>> kDictionaries = {
      {"DICT_4X4_50", DICT_4X4_50},           {"DICT_4X4_100", DICT_4X4_100},
      {"DICT_4X4_250", DICT_4X4_250},         {"DICT_4X4_1000", DICT_4X4_1000},
      {"DICT_5X5_50", DICT_5X5_50},           {"DICT_5X5_100", DICT_5X5_100},
      {"DICT_5X5_250", DICT_5X5_250},         {"DICT_5X5_1000", DICT_5X5_1000},
      {"DICT_6X6_50", DICT_6X6_50},           {"DICT_6X6_100", DICT_6X6_100},
      {"DICT_6X6_250", DICT_6X6_250},         {"DICT_6X6_1000", DICT_6X6_1000},
      {"DICT_7X7_50", DICT_7X7_50},           {"DICT_7X7_100", DICT_7X7_100},
      {"DICT_7X7_250", DICT_7X7_250},         {"DICT_7X7_1000", DICT_7X7_1000},
      {"DICT_ARUCO_ORIGINAL", DICT_ARUCO_ORIGINAL}, {"DICT_APRILTAG_16h5", DICT_APRILTAG_16h5},
      {"DICT_APRILTAG_25h9", DICT_APRILTAG_25h9},   {"DICT_APRILTAG_36h10", DICT_APRILTAG_36h10},
      {"DICT_APRILTAG_36h11", DICT_APRILTAG_36h11},
  };
  return kDictionaries;
}

cv::Ptr<cv::aruco::Dictionary> GetDictionary(const std::string& name) {
  for (const auto& [n, value] : Dictionaries()) {
    if (n == name) return cv::aruco::getPredefinedDictionary(value);
  }
  ThrowInputError("dictionary", "unknown ArUco dictionary '" + name + "'",
                  "Known dictionaries (OpenCV's predefined ones): " + KnownArucoDictionaries());
}

}  // namespace

bool IsKnownArucoDictionary(const std::string& name) {
  return std::any_of(Dictionaries().begin(), Dictionaries().end(), [&](const auto& d) { return d.first == name; });
}

std::string KnownArucoDictionaries() {
  return Join(Dictionaries(), ", ", [](const auto& d) { return d.first; });
}

bool ArucoDictionarySize(const std::string& name, int* marker_bits, int* num_markers) {
  if (!IsKnownArucoDictionary(name)) return false;
  const cv::Ptr<cv::aruco::Dictionary> d = GetDictionary(name);
  *marker_bits = d->markerSize;
  *num_markers = d->bytesList.rows;
  return true;
}

ArucoMarkers ArucoMarkerCells(const std::string& dictionary, int count) {
  const cv::Ptr<cv::aruco::Dictionary> d = GetDictionary(dictionary);
  if (count < 0 || count > d->bytesList.rows) {
    ThrowInputError("dictionary " + dictionary, CountOf(count, "marker") + " asked for, it has " +
                                                   std::to_string(d->bytesList.rows));
  }
  ArucoMarkers markers;
  const int n = markers.side = d->markerSize + 2;
  for (int id = 0; id < count; ++id) {
    cv::Mat cells;
    // One pixel per cell: drawMarker's own layout (1-cell black border, row 0 at the top).
    cv::aruco::drawMarker(d, id, n, cells, 1);
    std::vector<uint8_t>& out = markers.cells.emplace_back(static_cast<size_t>(n) * n);
    for (int r = 0; r < n; ++r)
      for (int c = 0; c < n; ++c) out[r * n + c] = cells.at<uint8_t>(r, c) > 127 ? 1 : 0;
  }
  return markers;
}

namespace internal {

struct CharucoState {
  cv::Ptr<cv::aruco::Dictionary> dictionary;
  cv::Ptr<cv::aruco::CharucoBoard> board;
  // Half-size of the refinement window relative to the corner spacing: the window must stay inside
  // the four squares around a corner and off the markers, which start (square - marker) / 2 away.
  double clear_fraction = 1.0;
  int inner_x = 0;
};

std::shared_ptr<const CharucoState> MakeCharucoState(const Target& target) {
  const PointBoard& b = *target.board;
  auto state = std::make_shared<CharucoState>();
  state->dictionary = GetDictionary(b.dictionary);
  state->board = cv::aruco::CharucoBoard::create(b.squares_x, b.squares_y, static_cast<float>(b.square_size),
                                                 static_cast<float>(b.marker_size), state->dictionary);
  state->clear_fraction = (b.square_size - b.marker_size) / b.square_size;
  state->inner_x = b.InnerCornersX();
  // The board frame of calib/point_target.h must be OpenCV's: the same corners, and marker i in the
  // i-th white square (row by row from the top) with its corner 0 at the top-left.
  LEGTRACK_CHECK(state->board->chessboardCorners.size() == target.points.size()) << "ChArUco corner count";
  for (size_t i = 0; i < target.points.size(); ++i) {
    const cv::Point3f& c = state->board->chessboardCorners[i];
    LEGTRACK_CHECK((Eigen::Vector3d(c.x, c.y, c.z) - target.points[i].position).norm() < 1e-6 &&
                   target.points[i].id == static_cast<int>(i))
        << "ChArUco corner " << i << " differs from OpenCV's board";
  }
  int marker = 0;
  for (int row = 0; row < b.squares_y; ++row) {
    for (int col = 0; col < b.squares_x; ++col) {
      if ((row + col) % 2 == 0) continue;
      const cv::Point3f& p = state->board->objPoints[marker][0];
      LEGTRACK_CHECK(state->board->ids[marker] == marker &&
                     std::abs(p.x - (col * b.square_size + (b.square_size - b.marker_size) / 2)) < 1e-6 &&
                     std::abs(p.y - (row * b.square_size + (b.square_size - b.marker_size) / 2)) < 1e-6)
          << "ArUco marker " << marker << " is not where OpenCV's board puts it";
      ++marker;
    }
  }
  return state;
}

std::vector<PointDetection> DetectCharuco(const CharucoState& state, const PointDetectorOptions& options,
                                          const ImageU8& image) {
  const cv::Mat gray = CvView(image);  // gray: checked by PointDetector::Detect
  std::vector<std::vector<cv::Point2f>> marker_corners, rejected;
  std::vector<int> marker_ids;
  const cv::Ptr<cv::aruco::DetectorParameters> params = cv::aruco::DetectorParameters::create();
  cv::aruco::detectMarkers(gray, state.dictionary, marker_corners, marker_ids, params, rejected);
  if (marker_ids.empty()) return {};
  std::vector<cv::Point2f> corners;
  std::vector<int> ids;
  cv::aruco::interpolateCornersCharuco(marker_corners, marker_ids, gray, state.board, corners, ids);
  if (static_cast<int>(ids.size()) < options.min_charuco_corners) return {};
  // Corner spacing in the image: smallest distance between corners that are neighbours on the board.
  std::map<int, cv::Point2f> by_id;
  for (size_t k = 0; k < ids.size(); ++k) by_id[ids[k]] = corners[k];
  double spacing = std::numeric_limits<double>::infinity();
  for (const auto& [id, p] : by_id) {
    for (int next : {id + 1, id + state.inner_x}) {
      if (next == id + 1 && (id + 1) % state.inner_x == 0) continue;  // end of a row
      const auto it = by_id.find(next);
      if (it != by_id.end()) spacing = std::min(spacing, static_cast<double>(cv::norm(it->second - p)));
    }
  }
  if (!std::isfinite(spacing)) {
    // No two neighbouring corners: estimate the spacing from the markers' edges instead.
    for (const auto& m : marker_corners) {
      spacing = std::min(spacing, static_cast<double>(cv::norm(m[1] - m[0])) / (1.0 - state.clear_fraction));
    }
  }
  const int h = SubPixHalfWindow(spacing * state.clear_fraction, options);
  cv::cornerSubPix(gray, corners, cv::Size(h, h), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 30, 1e-4));
  std::vector<PointDetection> points;
  for (size_t k = 0; k < ids.size(); ++k) points.push_back({ids[k], Eigen::Vector2d(corners[k].x, corners[k].y)});
  return points;
}

}  // namespace internal
}  // namespace legtrack
