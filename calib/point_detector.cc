// PointDetector: options, cache key and the dispatch to the chessboard / ChArUco detectors
// (calib/point_detector.h).
#include "calib/point_detector.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "core/csv.h"
#include "core/enum_names.h"
#include "core/error.h"

namespace legtrack {

namespace {

constexpr EnumName<ChessboardMethod> kChessboardMethodNames[] = {
    {ChessboardMethod::kClassic, "classic"},
    {ChessboardMethod::kSectorBased, "sb"},
};

}  // namespace

std::string ChessboardMethodToString(ChessboardMethod method) { return EnumToName(kChessboardMethodNames, method); }

ChessboardMethod StringToChessboardMethod(const std::string& name, const std::string& where) {
  return EnumFromName(kChessboardMethodNames, name, where, "chessboard method");
}

void PointDetectorOptions::Validate() const {
  const PointDetectorOptions& o = *this;
  if (o.max_subpix_half_window < 1) ThrowInputError("max_subpix_half_window", "must be >= 1 pixel");
  if (o.min_charuco_corners < 4) ThrowInputError("min_charuco_corners", "must be >= 4");
}

std::string PointDetectorOptionsKey(const Target& target, const PointDetectorOptions& o) {
  LEGTRACK_CHECK(target.IsPointTarget()) << "not a point target";
  const PointBoard& b = *target.board;
  std::ostringstream s;
  s << PointBoardKindToString(b.kind) << " squares=" << b.squares_x << "x" << b.squares_y
    << " square=" << FormatDouble(b.square_size);
  if (b.kind == PointBoardKind::kCharuco) {
    s << " marker=" << FormatDouble(b.marker_size) << " dictionary=" << b.dictionary
      << " min_corners=" << o.min_charuco_corners;
  } else {
    s << " method=" << ChessboardMethodToString(o.chessboard_method);
  }
  s << " subpix_half_window" << (o.limit_subpix_window ? "<=" : "=") << o.max_subpix_half_window
    << " refine=saddle-v1";
  return s.str();
}

struct PointDetector::Impl {
  PointBoard board;
  PointDetectorOptions options;
  std::shared_ptr<const internal::CharucoState> charuco;
};

PointDetector::PointDetector(const Target& target, const PointDetectorOptions& options)
    : impl_(std::make_unique<Impl>()) {
  LEGTRACK_CHECK(target.IsPointTarget()) << "PointDetector needs a chessboard or ChArUco target";
  options.Validate();
  impl_->board = *target.board;
  impl_->options = options;
  if (impl_->board.kind == PointBoardKind::kCharuco) impl_->charuco = internal::MakeCharucoState(target);
}

PointDetector::~PointDetector() = default;

std::vector<PointDetection> PointDetector::Detect(const ImageU8& image) const {
  LEGTRACK_CHECK(image.channels == 1 && image.IsValid())
      << "bad image " << image.width << "x" << image.height << "x" << image.channels << " (expected gray)";
  std::vector<PointDetection> points =
      impl_->board.kind == PointBoardKind::kChessboard
          ? internal::DetectChessboard(impl_->board, impl_->options, image)
          : internal::DetectCharuco(*impl_->charuco, impl_->options, image);
  std::sort(points.begin(), points.end(), [](const PointDetection& a, const PointDetection& b) { return a.id < b.id; });
  return points;
}

namespace internal {

int SubPixHalfWindow(double spacing_px, const PointDetectorOptions& options) {
  if (!options.limit_subpix_window) return options.max_subpix_half_window;
  const int h = static_cast<int>(std::floor(0.4 * spacing_px));
  return std::clamp(h, 2, std::max(2, options.max_subpix_half_window));
}

}  // namespace internal
}  // namespace legtrack
