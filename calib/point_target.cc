// Chessboard and ChArUco targets: generators and YAML pieces (calib/point_target.h). The ArUco
// dictionaries (OpenCV) are in calib/charuco_detector.cc; the printed face is drawn with the tag
// targets' (calib/target_generator.h FacePattern).
#include "calib/point_target.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <utility>

#include "calib/target.h"
#include "core/csv.h"
#include "core/enum_names.h"
#include "core/error.h"
#include "core/yaml_io.h"
#include "core/text.h"

namespace legtrack {
namespace {

constexpr char kFaceName[] = "front";

constexpr EnumName<PointBoardKind> kPointBoardKindNames[] = {
    {PointBoardKind::kChessboard, "chessboard"},
    {PointBoardKind::kCharuco, "charuco"},
};

Target MakeBoardTarget(const PointBoard& board, double margin, double dpi) {
  ValidatePointBoard(board, "make-target " + PointBoardKindToString(board.kind));
  internal::CheckDpi(dpi);
  if (!(margin >= 0) || !std::isfinite(margin)) ThrowInputError("margin", "must not be negative");
  Target target;
  target.kind = PointBoardKindToString(board.kind);
  target.board = board;
  FillBoardPoints(board, kFaceName, &target);
  PrintedFace face;
  face.name = kFaceName;
  face.image = "front.png";
  face.dpi = dpi;
  face.FitPrintSize(board.squares_x * board.square_size + 2 * margin, board.squares_y * board.square_size + 2 * margin);
  face.origin = Eigen::Vector3d(-margin, -margin, 0);
  face.x_axis = Eigen::Vector3d::UnitX();
  face.y_axis = Eigen::Vector3d::UnitY();
  target.faces.push_back(face);
  return target;
}

}  // namespace

std::string PointBoardKindToString(PointBoardKind kind) { return EnumToName(kPointBoardKindNames, kind); }

PointBoardKind StringToPointBoardKind(const std::string& name, const std::string& where) {
  return EnumFromName(kPointBoardKindNames, name, where, "point target");
}

void ValidatePointBoard(const PointBoard& b, const std::string& where) {
  const std::string kind = PointBoardKindToString(b.kind);
  const int min_squares = b.kind == PointBoardKind::kChessboard ? 3 : 2;
  if (b.squares_x < min_squares || b.squares_y < min_squares) {
    ThrowInputError(where + " (board.squares)",
                    "a " + kind + " needs >= " + std::to_string(min_squares) + " squares each way, got " +
                        std::to_string(b.squares_x) + " x " + std::to_string(b.squares_y),
                    b.kind == PointBoardKind::kChessboard ? "A chessboard of n x m inner corners has (n+1) x (m+1) squares"
                                                          : "Give the squares of the ChArUco board, e.g. [5, 7]");
  }
  if (!(b.square_size > 0) || !std::isfinite(b.square_size)) {
    ThrowInputError(where + " (board.square_size)", "must be a positive length in metres");
  }
  // Bounded before its points are listed: 1e10 corners took minutes and all the memory. OpenCV's
  // detectors find boards of a few dozen squares a side; 1000 is far beyond any printed one.
  constexpr int kMaxSquares = 1000;
  if (b.squares_x > kMaxSquares || b.squares_y > kMaxSquares) {
    ThrowInputError(where + " (board.squares)",
                    std::to_string(b.squares_x) + " x " + std::to_string(b.squares_y) + " squares (" +
                        std::to_string(static_cast<long long>(b.squares_x - 1) * (b.squares_y - 1)) +
                        " corners) is more than any board can be printed with (at most " + std::to_string(kMaxSquares) +
                        " squares a side)",
                    "Check the counts (inner corners, or squares, per side): a slip of an extra digit?");
  }
  if (b.kind == PointBoardKind::kChessboard) {
    if (b.marker_size != 0 || !b.dictionary.empty()) {
      ThrowInputError(where + " (board)", "a chessboard has no markers (marker_size, dictionary)",
                      "Use kind: charuco for a board with ArUco markers");
    }
    return;
  }
  if (!(b.marker_size > 0 && b.marker_size < b.square_size)) {
    ThrowInputError(where + " (board.marker_size)",
                    "must be in (0, square_size = " + FormatDouble(b.square_size) + " m), got " + FormatDouble(b.marker_size));
  }
  int bits = 0, count = 0;
  if (!ArucoDictionarySize(b.dictionary, &bits, &count)) {
    ThrowInputError(where + " (board.dictionary)", "unknown ArUco dictionary '" + b.dictionary + "'",
                    "Known dictionaries (OpenCV's predefined ones): " + KnownArucoDictionaries());
  }
  if (b.NumMarkers() > count) {
    ThrowInputError(where + " (board.dictionary)",
                    b.dictionary + " has " + CountOf(count, "marker") + ", the board needs " +
                        std::to_string(b.NumMarkers()),
                    "Use a larger dictionary (e.g. DICT_6X6_250) or fewer squares");
  }
}

void FillBoardPoints(const PointBoard& board, const std::string& face, Target* target) {
  target->points.clear();
  for (int row = 1; row < board.squares_y; ++row) {
    for (int col = 1; col < board.squares_x; ++col) {
      TargetPoint p;
      p.id = (row - 1) * board.InnerCornersX() + (col - 1);
      p.position = Eigen::Vector3d(col * board.square_size, row * board.square_size, 0);
      p.face = face;
      target->points.push_back(p);
    }
  }
}

Target MakeChessboardTarget(const ChessboardTargetOptions& o, double dpi) {
  if (o.inner_corners_x < 2 || o.inner_corners_y < 2) {
    ThrowInputError("inner corners (--inner-corners-x, --inner-corners-y)", "need >= 2 x 2 inner corners, got " + std::to_string(o.inner_corners_x) + " x " +
                                         std::to_string(o.inner_corners_y));
  }
  PointBoard board;
  board.kind = PointBoardKind::kChessboard;
  board.squares_x = o.inner_corners_x + 1;
  board.squares_y = o.inner_corners_y + 1;
  board.square_size = o.square_size;
  return MakeBoardTarget(board, o.margin, dpi);
}

Target MakeCharucoTarget(const CharucoTargetOptions& o, double dpi) {
  PointBoard board;
  board.kind = PointBoardKind::kCharuco;
  board.squares_x = o.squares_x;
  board.squares_y = o.squares_y;
  board.square_size = o.square_size;
  board.marker_size = o.marker_size;
  board.dictionary = o.dictionary;
  return MakeBoardTarget(board, o.margin, dpi);
}

namespace internal {

PointBoard ParsePointBoard(const YamlMap& m, PointBoardKind kind) {
  PointBoard b;
  b.kind = kind;
  const std::vector<int> squares = m.Get<std::vector<int>>("squares");
  if (squares.size() != 2) m.Fail("squares", "expected [squares_x, squares_y]");
  b.squares_x = squares[0];
  b.squares_y = squares[1];
  b.square_size = m.Get<double>("square_size");
  if (kind == PointBoardKind::kCharuco) {
    b.marker_size = m.Get<double>("marker_size");
    b.dictionary = m.Get<std::string>("dictionary");
    if (!IsKnownArucoDictionary(b.dictionary)) {
      m.Fail("dictionary", "unknown ArUco dictionary '" + b.dictionary + "'",
             "Known dictionaries (OpenCV's predefined ones): " + KnownArucoDictionaries());
    }
  }
  m.Finish();
  ValidatePointBoard(b, m.Where());
  return b;
}

void EmitPointBoard(YAML::Emitter& out, const PointBoard& b) {
  out << YAML::Key << "board" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "squares" << YAML::Value << YAML::Flow << YAML::BeginSeq << b.squares_x << b.squares_y
      << YAML::EndSeq;
  out << YAML::Key << "square_size" << YAML::Value << YamlNumber(b.square_size);
  if (b.kind == PointBoardKind::kCharuco) {
    out << YAML::Key << "marker_size" << YAML::Value << YamlNumber(b.marker_size);
    out << YAML::Key << "dictionary" << YAML::Value << b.dictionary;
  }
  out << YAML::EndMap;
}

void EmitPoints(YAML::Emitter& out, const Target& target) {
  out << YAML::Key << "points" << YAML::Value << YAML::BeginSeq;
  for (const TargetPoint& p : target.points) {
    out << YAML::Flow << YAML::BeginMap << YAML::Key << "id" << YAML::Value << p.id;
    out << YAML::Key << "face" << YAML::Value << YAML::DoubleQuoted << p.face;
    out << YAML::Key << "position" << YAML::Value;
    EmitNumberList(out, {p.position.x(), p.position.y(), p.position.z()});
    out << YAML::EndMap;
  }
  out << YAML::EndSeq;
}

void CheckListedPoints(const YamlMap& root, const Target& target) {
  std::map<int, const TargetPoint*> by_id;
  for (const TargetPoint& p : target.points) by_id[p.id] = &p;
  const std::vector<YamlMap> listed = root.MapList("points");
  std::set<int> seen;
  for (const YamlMap& m : listed) {
    const int id = m.Get<int>("id");
    const auto it = by_id.find(id);
    if (it == by_id.end()) m.Fail("id", "point id " + std::to_string(id) + " is not on the board");
    if (!seen.insert(id).second) m.Fail("id", "duplicate point id " + std::to_string(id));
    const std::string face = m.GetOr<std::string>("face", it->second->face);
    const std::vector<double> x = m.GetVector("position", 3);
    if (face != it->second->face ||
        (Eigen::Vector3d(x[0], x[1], x[2]) - it->second->position).norm() > 1e-9) {
      m.Fail("position", "point " + std::to_string(id) + " does not match the board's geometry",
             "The points follow from `board:` (calib/point_target.h); fix the board or remove `points:`");
    }
    m.Finish();
  }
  if (listed.size() != target.points.size()) {
    root.Fail("points", CountOf(listed.size(), "point") + " listed, the board has " +
                            std::to_string(target.points.size()),
              "List every point or none");
  }
}

}  // namespace internal
}  // namespace legtrack
