// Generators of printable targets: a tag cube, a flat tag board and a Kalibr-style AprilGrid. Each
// returns a Target whose faces describe the printed sheets, so the images rendered from it
// (RenderFaceImage) and its YAML cannot disagree: the images are drawn from the YAML's corners.
//
// Frames (metres):
// - Cube: origin at the cube's centre, axes along the face normals; faces named "+x" "-x" "+y" "-y"
//   "+z" "-z" by their outward normal, "-z" is the bottom (the face that lies on the floor, so the
//   cube frame is z up). Seen from outside, the sheet's "up" is +z on the four side faces and +y on
//   "+z" and "-z". Each face is split into n x n equal cells with one tag centred in each cell:
//   tag size = edge / n - 2 * margin (so the gap between tags is 2 * margin, from the face's edge
//   `margin`). Ids: first_id + face_index * n * n + row * n + col, faces in the order above, rows from
//   the top of the upright sheet, columns from its left.
// - Board and AprilGrid: Kalibr's convention: origin at the bottom-left outer corner of the
//   bottom-left tag's quad, x to the right, y up the board, z out of the board towards the viewer;
//   id = first_id + row * cols + col with row 0 at the bottom. Board: gap between neighbouring tags
//   `spacing` metres. AprilGrid: gap = spacing_ratio * tag_size, the black corner squares of Kalibr's
//   grid (edge = gap) drawn diagonally off every tag corner, and by default the 2-bit-border family.
//   The sheet has a white margin of `margin` metres around the tags (outside the corner squares).
// Tag size is always the edge of the detected quad (calib/tag_family.h).
#pragma once

#include "calib/image.h"
#include "calib/sheet_raster.h"
#include "calib/target.h"

namespace legtrack {

struct CubeTargetOptions {
  // Cube edge length, metres (> 0). The reference cube of the demo and the tests: 0.5 m.
  double edge_length = 0.5;
  // Tags per face along each side (n x n tags per face), >= 1.
  int tags_per_face = 2;
  // White space between a tag's quad and its cell's edge, metres; must leave room for the family's
  // quiet zone / outer data ring ((total_width - width_at_border) / 2 cells).
  double margin = 0.025;
  TagFamily family = TagFamily::kTag36h11;
  // Id of the first tag (+x face, top-left); ids then run without gaps.
  int first_id = 0;

  // Throws InputError naming the field when an option is out of range.
  void Validate() const;
};

struct BoardTargetOptions {
  int rows = 4;              // tag rows, >= 1
  int cols = 6;              // tag columns, >= 1
  double tag_size = 0.04;    // quad edge, metres (> 0)
  double spacing = 0.01;     // gap between neighbouring quads, metres (>= the quiet zone)
  double margin = 0.01;      // white margin of the sheet around the outer tags' quads, metres
  TagFamily family = TagFamily::kTag36h11;
  int first_id = 0;

  // Throws InputError naming the field when an option is out of range.
  void Validate() const;
};

struct AprilGridTargetOptions {
  int rows = 6;                // Kalibr tagRows
  int cols = 6;                // Kalibr tagCols
  double tag_size = 0.088;     // Kalibr tagSize: edge of the black square (= the quad), metres
  double spacing_ratio = 0.3;  // Kalibr tagSpacing: gap / tag_size, in (0, 1]
  double margin = 0.01;        // white margin outside the corner squares, metres
  TagFamily family = TagFamily::kTag36h11Border2;  // Kalibr grids have a 2-cell black border
  int first_id = 0;

  // Throws InputError naming the field when an option is out of range.
  void Validate() const;
};

// The targets, with `faces` filled for printing at `dpi` (dots per inch, > 0) and face image names
// "<face>.png" (WriteTargetAndImages prefixes them with the YAML's stem).
Target MakeCubeTarget(const CubeTargetOptions& options, double dpi = 300);
Target MakeBoardTarget(const BoardTargetOptions& options, double dpi = 300);
Target MakeAprilGridTarget(const AprilGridTargetOptions& options, double dpi = 300);

// The printed image of one face, drawn from the target's tags on that face with exact area-weighted
// anti-aliasing (0 black, 255 white). Pixel (u, v) covers the sheet square of PrintedFace's comment.
ImageU8 RenderFaceImage(const Target& target, const PrintedFace& face);

// A face's printed pattern (tag targets and point targets): the black cells of its tags, corner
// squares, chessboard squares and ArUco markers. Used by RenderFaceImage and the synthetic renderers.
class FacePattern {
 public:
  FacePattern(const Target& target, const PrintedFace& face);
  // Point sample at sheet coordinates (metres from the sheet's top-left, x right, y down): true for
  // black.
  bool IsBlack(double x, double y) const;
  // The black cells as rectangles in the face image's pixel-edge coordinates ([0, size_px]).
  std::vector<SheetRect> BlackRects() const;
  const PrintedFace& face() const { return face_; }

 private:
  struct Placement {
    double x0, y0, size;  // printed tag square (quiet zone included), metres
    double cell;          // code cell edge, metres (size / cells_across)
    int cells_across;
    std::vector<uint8_t> cells;
  };
  PrintedFace face_;
  std::vector<Placement> tags_;
  std::vector<Eigen::Vector3d> squares_;  // corner squares: x0, y0, size
  // Point targets (chessboard, ChArUco): the board and its markers' cells, looked up directly.
  std::optional<PointBoard> board_;
  ArucoMarkers markers_;  // ChArUco only
};

// The most pixels the face images of one target may have in all: 1e9 (1 GB of 8-bit pixels, about
// a minute of drawing), i.e. a 0.5 m cube at up to ~600 dpi, an A0 sheet at ~1200 dpi. The usual
// cause of more is a slip in the print resolution (3000 dpi for 300).
inline constexpr double kMaxPrintPixels = 1e9;
// InputError "dpi" saying what printing the target's faces would cost (pixels, memory) when it is more
// than kMaxPrintPixels.
void CheckPrintCost(const Target& target);

// Writes the face images beside `yaml_path` as "<stem>_<face image>" and the YAML, together (an
// OutputTransaction: a failure leaves none of them). The output path and CheckPrintCost are checked
// first. Returns the target as written.
Target WriteTargetAndImages(const std::filesystem::path& yaml_path, const Target& target);

}  // namespace legtrack
