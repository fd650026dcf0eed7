#include "calib/target_generator.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <tuple>
#include <utility>

#include "core/csv.h"
#include "core/error.h"

namespace legtrack {
namespace {

// Cells of quiet zone (classic families) or outer data ring (reversed border) outside the quad.
double OuterCells(const TagFamilyLayout& layout) {
  return (layout.total_width - layout.width_at_border) / 2.0;
}

void CheckIds(TagFamily family, int first_id, int count, const std::string& field) {
  const TagFamilyLayout layout = GetTagFamilyLayout(family);
  if (first_id < 0 || first_id + count > layout.num_codes) {
    ThrowInputError(field, "ids " + std::to_string(first_id) + ".." + std::to_string(first_id + count - 1) +
                               " do not fit the family " + TagFamilyToString(family),
                    "It has ids 0.." + std::to_string(layout.num_codes - 1) + "; lower first_id or use fewer tags");
  }
}

PrintedFace MakeFace(const std::string& name, const std::string& image, double dpi, double width_m,
                    double height_m, const Eigen::Vector3d& origin, const Eigen::Vector3d& x_axis,
                    const Eigen::Vector3d& y_axis) {
  PrintedFace face;
  face.name = name;
  face.image = image;
  face.dpi = dpi;
  face.FitPrintSize(width_m, height_m);
  face.origin = origin;
  face.x_axis = x_axis;
  face.y_axis = y_axis;
  return face;
}

// A tag whose quad's top-left corner is at sheet position (x, y) (metres), edge `size`.
PrintedTag PlaceTag(int id, const PrintedFace& face, double x, double y, double size) {
  auto at = [&](double u, double v) -> Eigen::Vector3d { return face.origin + u * face.x_axis + v * face.y_axis; };
  PrintedTag tag;
  tag.id = id;
  tag.face = face.name;
  tag.corners = {at(x, y + size), at(x + size, y + size), at(x + size, y), at(x, y)};
  return tag;
}

Target MakePlanarGrid(TagFamily family, int rows, int cols, double tag_size, double gap, double margin,
                      double corner_square, int first_id, double dpi, const std::string& kind) {
  Target target;
  target.family = family;
  target.kind = kind;
  const double pitch = tag_size + gap;
  const double grid_w = cols * tag_size + (cols - 1) * gap;
  const double grid_h = rows * tag_size + (rows - 1) * gap;
  const double border = margin + corner_square;
  // Board frame: x right, y up, z towards the viewer; the sheet's rows run down (-y).
  PrintedFace face = MakeFace("front", "front.png", dpi, grid_w + 2 * border, grid_h + 2 * border,
                             Eigen::Vector3d(-border, grid_h + border, 0), Eigen::Vector3d::UnitX(),
                             -Eigen::Vector3d::UnitY());
  face.corner_square_m = corner_square;
  for (int row = 0; row < rows; ++row) {
    for (int col = 0; col < cols; ++col) {
      // Quad top-left in sheet coordinates: row 0 is the bottom row of the board.
      const double x = border + col * pitch;
      const double y = border + (rows - 1 - row) * pitch;
      target.tags.push_back(PlaceTag(first_id + row * cols + col, face, x, y, tag_size));
    }
  }
  target.faces.push_back(face);
  return target;
}

}  // namespace

void CubeTargetOptions::Validate() const {
  const CubeTargetOptions& o = *this;
  if (!(o.edge_length > 0)) ThrowInputError("edge_length", "must be positive");
  // A cube is carried through the capture volume by hand: an edge beyond 3 m is a slip of the unit.
  if (!(o.edge_length <= 3.0)) {
    ThrowInputError("edge_length (--edge)", "a cube of " + FormatDouble(o.edge_length) + " m edge cannot be carried",
                    "Give the edge in metres (e.g. 0.3 for 300 mm); at most 3 m");
  }
  if (o.tags_per_face < 1) ThrowInputError("tags_per_face", "must be at least 1");
  const double tag_size = o.edge_length / o.tags_per_face - 2 * o.margin;
  if (!(tag_size > 0)) {
    ThrowInputError("margin", "leaves no room for the tags (tag size " + std::to_string(tag_size) + " m)",
                    "Use a smaller margin or fewer tags per face");
  }
  const TagFamilyLayout layout = GetTagFamilyLayout(o.family);
  const double needed = OuterCells(layout) * tag_size / layout.width_at_border;
  if (o.margin < needed - 1e-12) {
    ThrowInputError("margin", std::to_string(o.margin) + " m is narrower than the family's quiet zone (" +
                                  std::to_string(needed) + " m)",
                    "Increase the margin");
  }
  CheckIds(o.family, o.first_id, 6 * o.tags_per_face * o.tags_per_face, "first_id");
}

void BoardTargetOptions::Validate() const {
  const BoardTargetOptions& o = *this;
  if (o.rows < 1 || o.cols < 1) ThrowInputError("rows/cols", "must be at least 1");
  if (!(o.tag_size > 0)) ThrowInputError("tag_size", "must be positive");
  if (o.margin < 0) ThrowInputError("margin", "must not be negative");
  const TagFamilyLayout layout = GetTagFamilyLayout(o.family);
  const double outer = OuterCells(layout) * o.tag_size / layout.width_at_border;
  if (o.spacing < 2 * outer - 1e-12 || o.margin < outer - 1e-12) {
    ThrowInputError("spacing", "spacing " + std::to_string(o.spacing) + " m / margin " + std::to_string(o.margin) +
                                   " m leave less than the family's quiet zone (" + std::to_string(outer) +
                                   " m per tag)",
                    "Increase them");
  }
  CheckIds(o.family, o.first_id, o.rows * o.cols, "first_id");
}

void AprilGridTargetOptions::Validate() const {
  const AprilGridTargetOptions& o = *this;
  if (o.rows < 1 || o.cols < 1) ThrowInputError("rows/cols", "must be at least 1");
  if (!(o.tag_size > 0)) ThrowInputError("tag_size", "must be positive");
  if (!(o.spacing_ratio > 0 && o.spacing_ratio <= 1)) ThrowInputError("spacing_ratio", "must be in (0, 1]");
  if (o.margin < 0) ThrowInputError("margin", "must not be negative");
  const TagFamilyLayout layout = GetTagFamilyLayout(o.family);
  if (o.spacing_ratio * layout.width_at_border < 2 * OuterCells(layout) - 1e-12) {
    ThrowInputError("spacing_ratio", "gap narrower than two quiet zones of " + TagFamilyToString(o.family));
  }
  CheckIds(o.family, o.first_id, o.rows * o.cols, "first_id");
}

Target MakeCubeTarget(const CubeTargetOptions& o, double dpi) {
  o.Validate();
  internal::CheckDpi(dpi);
  Target target;
  target.family = o.family;
  target.kind = "cube";
  const int n = o.tags_per_face;
  const double e = o.edge_length;
  const double cell = e / n;
  const double tag_size = cell - 2 * o.margin;
  struct FaceDef {
    const char* name;
    const char* image;
    Eigen::Vector3d normal;
    Eigen::Vector3d up;
  };
  const FaceDef defs[6] = {
      {"+x", "px.png", Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitZ()},
      {"-x", "nx.png", -Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitZ()},
      {"+y", "py.png", Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitZ()},
      {"-y", "ny.png", -Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitZ()},
      {"+z", "pz.png", Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitY()},
      {"-z", "nz.png", -Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitY()},
  };
  for (int f = 0; f < 6; ++f) {
    const FaceDef& d = defs[f];
    // Seen from outside: right = up x outward normal; sheet rows run down (-up).
    const Eigen::Vector3d right = d.up.cross(d.normal);
    const Eigen::Vector3d origin = d.normal * (e / 2) - right * (e / 2) + d.up * (e / 2);
    PrintedFace face = MakeFace(d.name, d.image, dpi, e, e, origin, right, -d.up);
    for (int row = 0; row < n; ++row) {
      for (int col = 0; col < n; ++col) {
        const int id = o.first_id + f * n * n + row * n + col;
        target.tags.push_back(PlaceTag(id, face, col * cell + o.margin, row * cell + o.margin, tag_size));
      }
    }
    target.faces.push_back(face);
  }
  return target;
}

Target MakeBoardTarget(const BoardTargetOptions& o, double dpi) {
  o.Validate();
  internal::CheckDpi(dpi);
  return MakePlanarGrid(o.family, o.rows, o.cols, o.tag_size, o.spacing, o.margin, 0.0, o.first_id, dpi, "board");
}

Target MakeAprilGridTarget(const AprilGridTargetOptions& o, double dpi) {
  o.Validate();
  internal::CheckDpi(dpi);
  const double gap = o.spacing_ratio * o.tag_size;
  return MakePlanarGrid(o.family, o.rows, o.cols, o.tag_size, gap, o.margin, gap, o.first_id, dpi, "aprilgrid");
}

FacePattern::FacePattern(const Target& target, const PrintedFace& face) : face_(face) {
  if (target.IsPointTarget()) {
    board_ = target.board;
    if (board_->kind == PointBoardKind::kCharuco) markers_ = ArucoMarkerCells(board_->dictionary, board_->NumMarkers());
    return;
  }
  const TagFamilyLayout layout = GetTagFamilyLayout(target.family);
  std::set<std::tuple<long, long>> square_keys;
  for (const PrintedTag& tag : target.tags) {
    if (tag.face != face.name) continue;
    // The quad's top-left corner is p[3]; p[3] -> p[2] runs along the sheet's x axis.
    const Eigen::Vector3d tl = tag.corners[3] - face.origin;
    const double x = tl.dot(face.x_axis);
    const double y = tl.dot(face.y_axis);
    const double size = (tag.corners[2] - tag.corners[3]).norm();
    const Eigen::Vector3d along = (tag.corners[2] - tag.corners[3]) / size;
    LEGTRACK_CHECK(along.dot(face.x_axis) > 1 - 1e-6 && std::abs(tl.dot(face.x_axis.cross(face.y_axis))) < 1e-6)
        << "tag " << tag.id << " is not upright on face " << face.name;
    const double cell = size / layout.width_at_border;
    const double outer = OuterCells(layout) * cell;
    tags_.push_back(
        {x - outer, y - outer, layout.total_width * cell, cell, layout.total_width, TagCells(target.family, tag.id)});
    if (face.corner_square_m > 0) {
      const double s = face.corner_square_m;
      for (const auto& [sx, sy] : {std::pair{x - s, y - s}, std::pair{x + size, y - s},
                                   std::pair{x - s, y + size}, std::pair{x + size, y + size}}) {
        // Neighbouring tags share corner squares; keep each once (keys at 1e-9 m).
        if (square_keys.emplace(std::lround(sx * 1e9), std::lround(sy * 1e9)).second) {
          squares_.emplace_back(sx, sy, s);
        }
      }
    }
  }
}

bool FacePattern::IsBlack(double x, double y) const {
  if (board_) {
    // Sheet -> board coordinates (the face's axes are the board's, calib/point_target.cc).
    const Eigen::Vector3d p = face_.origin + x * face_.x_axis + y * face_.y_axis;
    const double s = board_->square_size;
    const double col_f = p.x() / s, row_f = p.y() / s;
    if (col_f < 0 || row_f < 0 || col_f >= board_->squares_x || row_f >= board_->squares_y) return false;
    const int col = static_cast<int>(col_f), row = static_cast<int>(row_f);
    if ((row + col) % 2 == 0) return true;
    if (markers_.cells.empty()) return false;
    // Marker index: white squares before this one, row by row.
    const int id = (row * board_->squares_x + col) / 2;
    const double m0x = col * s + (s - board_->marker_size) / 2, m0y = row * s + (s - board_->marker_size) / 2;
    const double u = (p.x() - m0x) / board_->marker_size, v = (p.y() - m0y) / board_->marker_size;
    if (u < 0 || u >= 1 || v < 0 || v >= 1) return false;
    const std::vector<uint8_t>& cells = markers_.cells[id];
    const int n = markers_.side;
    return cells[std::min(n - 1, static_cast<int>(v * n)) * n + std::min(n - 1, static_cast<int>(u * n))] == 0;
  }
  for (const Placement& p : tags_) {
    const double u = (x - p.x0) / p.size, v = (y - p.y0) / p.size;
    if (u >= 0 && u < 1 && v >= 0 && v < 1) {
      const int cx = std::min(p.cells_across - 1, static_cast<int>(u * p.cells_across));
      const int cy = std::min(p.cells_across - 1, static_cast<int>(v * p.cells_across));
      return p.cells[cy * p.cells_across + cx] == 0;
    }
  }
  for (const Eigen::Vector3d& s : squares_) {
    if (x >= s.x() && x < s.x() + s.z() && y >= s.y() && y < s.y() + s.z()) return true;
  }
  return false;
}

std::vector<SheetRect> FacePattern::BlackRects() const {
  const double pixel = face_.PixelSize();
  std::vector<SheetRect> rects;
  if (board_) {
    // Board coordinates (metres), then pixel-edge coordinates of the sheet: the face's axes are the
    // board's x and y (calib/point_target.cc MakeBoardTarget), its origin at the margin.
    LEGTRACK_CHECK(face_.x_axis.isApprox(Eigen::Vector3d::UnitX()) && face_.y_axis.isApprox(Eigen::Vector3d::UnitY()))
        << "point-target face must be axis-aligned with the board";
    const PointBoard& b = *board_;
    int marker_id = 0;
    for (int row = 0; row < b.squares_y; ++row) {
      for (int col = 0; col < b.squares_x; ++col) {
        const double x0 = col * b.square_size, y0 = row * b.square_size;
        if ((row + col) % 2 == 0) {
          rects.push_back({x0, y0, x0 + b.square_size, y0 + b.square_size});
          continue;
        }
        if (markers_.cells.empty()) continue;
        const std::vector<uint8_t>& cells = markers_.cells[marker_id++];
        const int n = markers_.side;
        const double m0x = x0 + (b.square_size - b.marker_size) / 2, m0y = y0 + (b.square_size - b.marker_size) / 2;
        const double cell = b.marker_size / n;
        for (int cy = 0; cy < n; ++cy) {
          for (int cx = 0; cx < n; ++cx) {
            if (cells[cy * n + cx] != 0) continue;
            rects.push_back({m0x + cx * cell, m0y + cy * cell, m0x + (cx + 1) * cell, m0y + (cy + 1) * cell});
          }
        }
      }
    }
    for (SheetRect& r : rects) {
      r = {(r.x0 - face_.origin.x()) / pixel, (r.y0 - face_.origin.y()) / pixel, (r.x1 - face_.origin.x()) / pixel,
           (r.y1 - face_.origin.y()) / pixel};
    }
    return rects;
  }
  for (const Placement& p : tags_) {
    const int n = p.cells_across;
    for (int cy = 0; cy < n; ++cy) {
      for (int cx = 0; cx < n; ++cx) {
        if (p.cells[cy * n + cx] != 0) continue;
        rects.push_back({(p.x0 + cx * p.cell) / pixel, (p.y0 + cy * p.cell) / pixel, (p.x0 + (cx + 1) * p.cell) / pixel,
                         (p.y0 + (cy + 1) * p.cell) / pixel});
      }
    }
  }
  for (const Eigen::Vector3d& s : squares_) {
    rects.push_back({s.x() / pixel, s.y() / pixel, (s.x() + s.z()) / pixel, (s.y() + s.z()) / pixel});
  }
  return rects;
}

ImageU8 RenderFaceImage(const Target& target, const PrintedFace& face) {
  return RasterizeBlackRects(FacePattern(target, face).BlackRects(), face.size_px.x(), face.size_px.y());
}

}  // namespace legtrack
