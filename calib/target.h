// Calibration targets: tags with known 3-D corners in the target frame, read from and written to the
// target YAML of DESIGN.md.
//
// File format (units: metres):
//   family: tag36h11                # a name of calib/tag_family.h
//   kind: cube                      # optional: cube | board | aprilgrid | custom (informative)
//   tags:
//     - id: 0
//       face: "+x"                  # optional: the printed face (sheet) it is on
//       corners: [[x, y, z], [x, y, z], [x, y, z], [x, y, z]]
//   faces:                          # optional: the printed sheets (written by the generator)
//     - name: "+x"
//       image: target_px.png        # relative to the YAML's folder
//       dpi: 600
//       size_m: [0.5, 0.5]          # physical size of the whole image when printed at `dpi`
//       size_px: [11811, 11811]
//       origin: [x, y, z]           # target-frame position of the image's top-left corner
//       x_axis: [x, y, z]           # target-frame direction of the image's +column direction
//       y_axis: [x, y, z]           # target-frame direction of the image's +row direction (down)
//       corner_square_m: 0.0264     # optional: AprilGrid corner squares (edge length)
//
// Chessboards and ChArUco boards (kind chessboard | charuco) have `board:` and `points:` instead of
// `family` and `tags` (calib/point_target.h).
//
// Corner order is the AprilTag library's det->p[0..3] (calib/tag_family.h): bottom-left,
// bottom-right, top-right, top-left of the upright printed tag, at the corners of the detected quad
// (for tag36h11, the outer corners of the black border).
#pragma once

#include <Eigen/Core>

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "calib/image.h"
#include "calib/point_target.h"
#include "calib/tag_family.h"

namespace legtrack {

struct PrintedTag {
  int id = 0;
  // Corners in the target frame, metres, library order (bottom-left, bottom-right, top-right,
  // top-left of the upright tag).
  std::array<Eigen::Vector3d, 4> corners;
  // The face (printed sheet) the tag is on; empty if unknown.
  std::string face;

  bool operator==(const PrintedTag& other) const = default;
};

// One identified point of a point target (chessboard / ChArUco corner; calib/point_target.h).
struct TargetPoint {
  int id = 0;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // target frame, metres
  std::string face;

  bool operator==(const TargetPoint& other) const = default;
};

// One printed sheet: an image whose pixel (column u, row v) (OpenCV convention, centres at integers)
// covers the target-frame point origin + (u + 0.5) * pixel_size * x_axis + (v + 0.5) * pixel_size *
// y_axis, pixel_size = kMetresPerInch / dpi metres (PixelSize()).
struct PrintedFace {
  std::string name;
  std::string image;        // file name, relative to the target YAML's folder
  double dpi = 0;
  Eigen::Vector2d size_m = Eigen::Vector2d::Zero();
  Eigen::Vector2i size_px = Eigen::Vector2i::Zero();
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  Eigen::Vector3d x_axis = Eigen::Vector3d::UnitX();
  Eigen::Vector3d y_axis = Eigen::Vector3d::UnitY();
  // Edge of the black squares a Kalibr AprilGrid prints diagonally off every tag corner, metres;
  // 0: none.
  double corner_square_m = 0;

  double PixelSize() const { return kMetresPerInch / dpi; }  // metres per dot
  // Sets size_px to the whole dots (at `dpi`) that cover width_m x height_m, and size_m to exactly
  // their size (the stated size is the image's).
  void FitPrintSize(double width_m, double height_m);
  bool operator==(const PrintedFace& other) const = default;
};

struct Target {
  TagFamily family = TagFamily::kTag36h11;  // tag targets only
  std::string kind = "custom";  // cube | board | aprilgrid | custom | chessboard | charuco
  std::vector<PrintedTag> tags;
  std::vector<PrintedFace> faces;
  // Point targets (kind chessboard / charuco): the board and its points (no tags).
  std::optional<PointBoard> board;
  std::vector<TargetPoint> points;

  bool IsPointTarget() const { return board.has_value(); }

  // Index into `tags` of the tag with this id, or -1.
  int FindTag(int id) const;
  bool operator==(const Target& other) const = default;
};

// Tolerances of the geometric checks, relative to the tag's mean edge length.
struct TargetValidationOptions {
  // Largest distance of a corner from the best-fit plane of its tag's four corners.
  double planarity_tolerance = 1e-3;
  // Largest deviation of an edge or diagonal/sqrt(2) from the tag's mean edge length.
  double square_tolerance = 1e-3;
  // Two tags lie in one plane (TargetPlanes) when every corner of the one lies within this distance
  // of the plane fitted to the corners of the other (and of the tags already grouped with it). 1 %
  // of a 4 cm tag is 0.4 mm: far above the rounding of any written YAML, far below the offset of a
  // neighbouring cube face (a whole tag edge and more).
  double coplanar_tolerance = 1e-2;
};

// The target's tags grouped by geometry into planes: tags whose corners are coplanar (within
// coplanar_tolerance) form one group, whatever their face names. plane_of_tag[i] is the group of
// target.tags[i], groups numbered in the order of their first tag; a point target's points form one
// group (a board is flat).
struct TargetPlanes {
  std::vector<int> plane_of_tag;
  int num_planes = 0;
  // Tags per group.
  std::vector<int> tags_in_plane;
};
TargetPlanes FindTargetPlanes(const Target& target, const TargetValidationOptions& options = {});

// Throws InputError naming `where` (e.g. the file) and the tag when: the family is unknown to the
// range of ids (id outside 0 .. num_codes-1), an id repeats, a tag's corners are not coplanar, or
// they do not form a square (edges and diagonals inconsistent, or zero size); and, for the face
// names (optional; checked against FindTargetPlanes), naming the tag ids: a named face whose tags are
// not in one plane, or two face names on one plane.
void ValidateTarget(const Target& target, const std::string& where,
                    const TargetValidationOptions& options = {});

// Reads and validates a target YAML. InputError names file:line:col for: unknown family (listing
// the known ones), missing/unknown keys, a tag without exactly four corners of three numbers, a
// duplicate id (the line of the second one), non-planar or non-square corners (the tag's id and line).
Target ReadTarget(const std::filesystem::path& path);

// Writes the YAML atomically (numbers in shortest round-trip form, so ReadTarget gives back an equal
// Target).
void WriteTarget(const std::filesystem::path& path, const Target& target);

namespace internal {
// The generators' check of a print resolution: InputError "dpi" unless positive and finite.
void CheckDpi(double dpi);
}  // namespace internal

}  // namespace legtrack
