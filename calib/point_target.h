// Point targets: chessboards and ChArUco boards. Unlike a tag target (calib/target.h: tags with four
// corners each), a point target is a set of identified 3-D points (the inner chessboard corners) on
// one planar face; the calibration treats a tag's four corners and a board's points alike.
//
// Board frame (metres), the one of OpenCV 4.6's cv::aruco::CharucoBoard, used for both kinds: origin
// at the top-left outer corner of the printed board (the top-left square's outer corner), x to the
// right along the first row of squares, y down the board, z = x cross y into the board (away from
// the viewer). Squares (col, row), col 0..squares_x-1, row 0..squares_y-1; square (0, 0) is black,
// squares with col + row odd are white. Point id = (row - 1) * (squares_x - 1) + (col - 1) for the
// inner corner at (col * square_size, row * square_size, 0), col 1..squares_x-1, row 1..squares_y-1
// (OpenCV's ChArUco corner ids; for a chessboard the order in which cv::findChessboardCorners lists
// the corners, row by row).
// - Chessboard: inner corners (squares_x - 1) x (squares_y - 1), OpenCV patternSize. Its corners carry
//   no ids: the detector identifies them by their position in a fully found board, the handedness of
//   the image and the colour of square (0, 0) (calib/chessboard_detector.cc). With an odd number of
//   squares one way and even the other (OpenCV's 9 x 6 inner corners: 10 x 7 squares) that numbers
//   every view alike; with both odd or both even a half turn of the board looks the same, the
//   numbering may then run from either end, which each view's pose absorbs (intrinsics are
//   unaffected) but extrinsics between cameras are not: use such boards for one camera only.
// - ChArUco: an ArUco marker (edge marker_size, from an OpenCV predefined dictionary) centred in every
//   white square, ids 0, 1, ... row by row from the top; corners carry ids, partial views count.
//
// Target YAML of a point target (calib/target.h holds the tag form; `faces` is the same):
//   kind: chessboard | charuco
//   board:
//     squares: [10, 7]             # squares_x, squares_y (a 9 x 6 inner-corner chessboard)
//     square_size: 0.025
//     marker_size: 0.02            # charuco only
//     dictionary: DICT_6X6_250     # charuco only
//   points:                        # written for readers; on reading they must match the board
//     - {id: 0, face: front, position: [x, y, z]}
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <string>
#include <vector>

#include "calib/image.h"

namespace legtrack {
class YamlMap;
}
namespace YAML {
class Emitter;
}

namespace legtrack {

struct Target;
struct PrintedFace;

enum class PointBoardKind { kChessboard, kCharuco };
std::string PointBoardKindToString(PointBoardKind kind);  // "chessboard", "charuco"
// InputError naming `where`, the name and the accepted names for an unknown name.
PointBoardKind StringToPointBoardKind(const std::string& name, const std::string& where = "");

struct PointBoard {
  PointBoardKind kind = PointBoardKind::kChessboard;
  int squares_x = 10;         // squares along x (columns), >= 2 (>= 3 for a chessboard)
  int squares_y = 7;          // squares along y (rows)
  double square_size = 0.025;  // metres, > 0
  double marker_size = 0;     // ChArUco: marker edge, metres, in (0, square_size); chessboard: 0
  std::string dictionary;     // ChArUco: OpenCV predefined dictionary name (DICT_6X6_250, ...)

  int InnerCornersX() const { return squares_x - 1; }
  int InnerCornersY() const { return squares_y - 1; }
  int NumPoints() const { return InnerCornersX() * InnerCornersY(); }
  int NumMarkers() const { return (squares_x * squares_y) / 2; }  // white squares
  bool operator==(const PointBoard& other) const = default;
};

// InputError naming `where` and the field: sizes, marker size, an unknown dictionary (listing the
// known names) or a dictionary with fewer markers than the board needs.
void ValidatePointBoard(const PointBoard& board, const std::string& where);

// OpenCV's predefined ArUco dictionaries by name ("DICT_4X4_50" ... "DICT_APRILTAG_36h11").
bool IsKnownArucoDictionary(const std::string& name);
std::string KnownArucoDictionaries();  // comma-separated, for messages
// Marker edge in bits (without the border) and number of markers; false for an unknown name.
bool ArucoDictionarySize(const std::string& name, int* marker_bits, int* num_markers);
// Markers 0..count-1 of one dictionary (built once for all of them).
struct ArucoMarkers {
  int side = 0;  // cells along an edge: the marker's bits + 2 (a 1-cell black border)
  // Per id, side^2 cells row-major, 0 black / 1 white, row 0 at the marker's top (its corner 0 at the
  // top-left).
  std::vector<std::vector<uint8_t>> cells;
};
// InputError for an unknown name or a count beyond the dictionary's size.
ArucoMarkers ArucoMarkerCells(const std::string& dictionary, int count);

struct ChessboardTargetOptions {
  int inner_corners_x = 9;     // OpenCV patternSize.width, >= 2
  int inner_corners_y = 6;     // OpenCV patternSize.height, >= 2
  double square_size = 0.025;  // metres
  double margin = 0.01;        // white margin of the sheet around the board, metres (>= 0)
};
struct CharucoTargetOptions {
  int squares_x = 5;
  int squares_y = 7;
  double square_size = 0.04;
  double marker_size = 0.02;
  std::string dictionary = "DICT_6X6_250";
  double margin = 0.01;
};

// Targets with one face "front" for printing at `dpi` (image "front.png"; WriteTargetAndImages
// prefixes the YAML's stem). InputError naming the option on bad values.
Target MakeChessboardTarget(const ChessboardTargetOptions& options, double dpi = 300);
Target MakeCharucoTarget(const CharucoTargetOptions& options, double dpi = 300);

// The board's points (ids and positions of the comment above), on face `face`.
void FillBoardPoints(const PointBoard& board, const std::string& face, Target* target);

namespace internal {
// YAML pieces used by calib/target.cc.
PointBoard ParsePointBoard(const YamlMap& board_map, PointBoardKind kind);
void EmitPointBoard(YAML::Emitter& out, const PointBoard& board);
// Checks a file's `points:` list against the board's points (ids, faces, positions within 1e-9 m).
void CheckListedPoints(const YamlMap& root, const Target& target);
void EmitPoints(YAML::Emitter& out, const Target& target);
}  // namespace internal

}  // namespace legtrack
