// AprilTag families the project detects and prints, and their cell layout.
//
// A tag is a square of `total_width` x `total_width` cells. The detector finds the quad of the inner
// `width_at_border` x `width_at_border` cells (for the classic families the outer edge of the black
// border; for tagStandard41h12 the inner edge of its white ring, with data bits outside the quad) and
// reports its four corners in this order (the library's det->p[0..3]), naming them in the tag's own
// upright image (x right, y down, as printed):
//
//   p[3] top-left  +--------+ p[2] top-right
//                  |        |
//   p[0] bot-left  +--------+ p[1] bottom-right
//
// i.e. counter-clockwise as seen on the printed page, starting at the bottom-left corner. In the
// library's tag coordinates ([-1, 1] across the quad, y down) p[0] = (-1, 1), p[1] = (1, 1),
// p[2] = (1, -1), p[3] = (-1, -1) (apriltag.c, quad_decode_task). The "tag size" of a target is the
// edge length of that quad: `width_at_border` cells.
//
// kTag36h11Border2 is the Kalibr AprilGrid variant: the same 587 codes as tag36h11 with a black border
// two cells wide (width_at_border 10, total_width 12). The stock library does not ship it; it is built
// at run time from tag36h11's codes with every bit position shifted one cell inwards.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace legtrack {

enum class TagFamily {
  kTag36h11,
  kTag25h9,
  kTagStandard41h12,
  kTag36h11Border2,
};

// "tag36h11", "tag25h9", "tagStandard41h12", "tag36h11_border2".
std::string TagFamilyToString(TagFamily family);
// Inverse of TagFamilyToString; InputError naming `where`, the name and the known families otherwise.
TagFamily StringToTagFamily(const std::string& name, const std::string& where = "family");
// All names, comma separated (for error messages and help texts).
std::string KnownTagFamilies();

// Cell layout of a family (no library types).
struct TagFamilyLayout {
  int num_codes = 0;        // valid ids are 0 .. num_codes - 1
  int width_at_border = 0;  // cells across the detected quad
  int total_width = 0;      // cells across the whole printed tag, quiet zone / data ring included
  bool reversed_border = false;  // true when the detected quad's border is white inside black
  int min_hamming = 0;      // minimum Hamming distance between codes
};
TagFamilyLayout GetTagFamilyLayout(TagFamily family);

// The printed pattern of tag `id`: total_width x total_width cells, row-major from the top-left of
// the upright tag, 0 = black, 255 = white. Cells outside the code's border (the white quiet zone of the
// classic families, the outer ring of tagStandard41h12) are filled as the library's
// apriltag_to_image does. Aborts on an id outside the family (callers validate ids first).
std::vector<uint8_t> TagCells(TagFamily family, int id);

}  // namespace legtrack
