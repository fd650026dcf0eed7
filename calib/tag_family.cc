#include "calib/tag_family.h"

#include <cstring>

#include "calib/apriltag_family_internal.h"
#include "core/enum_names.h"
#include "core/error.h"
#include "core/text.h"

extern "C" {
#include <tag25h9.h>
#include <tag36h11.h>
#include <tagStandard41h12.h>
}

namespace legtrack {
namespace {

constexpr EnumName<TagFamily> kTagFamilyNames[] = {
    {TagFamily::kTag36h11, "tag36h11"},
    {TagFamily::kTag25h9, "tag25h9"},
    {TagFamily::kTagStandard41h12, "tagStandard41h12"},
    {TagFamily::kTag36h11Border2, "tag36h11_border2"},
};

}  // namespace

std::string TagFamilyToString(TagFamily family) {
  const char* name = EnumToName(kTagFamilyNames, family);
  LEGTRACK_CHECK(FindEnumByName(kTagFamilyNames, name)) << "unhandled TagFamily " << static_cast<int>(family);
  return name;
}

TagFamily StringToTagFamily(const std::string& name, const std::string& where) {
  return EnumFromName(kTagFamilyNames, name, where, "tag family");
}

std::string KnownTagFamilies() { return EnumNameList(kTagFamilyNames); }

namespace internal {

AprilTagFamilyHandle::AprilTagFamilyHandle(TagFamily family) : kind_(family) {
  switch (family) {
    case TagFamily::kTag36h11:
    case TagFamily::kTag36h11Border2: base_ = tag36h11_create(); break;
    case TagFamily::kTag25h9: base_ = tag25h9_create(); break;
    case TagFamily::kTagStandard41h12: base_ = tagStandard41h12_create(); break;
  }
  LEGTRACK_CHECK(base_ != nullptr) << "apriltag family creation failed";
  family_ = base_;
  if (family != TagFamily::kTag36h11Border2) return;

  // Kalibr's AprilGrid tags: tag36h11's codes inside a black border two cells wide. The library
  // measures bit positions in cells from the top-left cell of the detected quad (tag36h11: data in
  // cells 1..6 of 0..7, the black ring at 0 and 7). A second black ring pushes every data cell one
  // cell inwards (data in 2..7 of 0..9) and widens the quad by two cells; the white quiet zone stays
  // one cell wide, so total_width grows by two as well. The codes and their Hamming distance are
  // unchanged.
  derived_ = std::make_unique<apriltag_family_t>();
  std::memset(derived_.get(), 0, sizeof(apriltag_family_t));
  derived_->ncodes = base_->ncodes;
  derived_->codes = base_->codes;  // borrowed; base_ outlives derived_
  derived_->width_at_border = base_->width_at_border + 2;
  derived_->total_width = base_->total_width + 2;
  derived_->reversed_border = base_->reversed_border;
  derived_->nbits = base_->nbits;
  derived_bit_x_.assign(base_->bit_x, base_->bit_x + base_->nbits);
  derived_bit_y_.assign(base_->bit_y, base_->bit_y + base_->nbits);
  for (uint32_t& x : derived_bit_x_) ++x;
  for (uint32_t& y : derived_bit_y_) ++y;
  derived_->bit_x = derived_bit_x_.data();
  derived_->bit_y = derived_bit_y_.data();
  derived_->h = base_->h;
  const std::string name = TagFamilyToString(family);
  derived_name_.assign(name.begin(), name.end());
  derived_name_.push_back('\0');
  derived_->name = derived_name_.data();
  derived_->impl = nullptr;
  family_ = derived_.get();
}

AprilTagFamilyHandle::~AprilTagFamilyHandle() {
  switch (kind_) {
    case TagFamily::kTag36h11:
    case TagFamily::kTag36h11Border2: tag36h11_destroy(base_); break;
    case TagFamily::kTag25h9: tag25h9_destroy(base_); break;
    case TagFamily::kTagStandard41h12: tagStandard41h12_destroy(base_); break;
  }
}

}  // namespace internal

TagFamilyLayout GetTagFamilyLayout(TagFamily family) {
  internal::AprilTagFamilyHandle handle(family);
  const apriltag_family_t* f = handle.get();
  TagFamilyLayout layout;
  layout.num_codes = static_cast<int>(f->ncodes);
  layout.width_at_border = f->width_at_border;
  layout.total_width = f->total_width;
  layout.reversed_border = f->reversed_border;
  layout.min_hamming = static_cast<int>(f->h);
  return layout;
}

std::vector<uint8_t> TagCells(TagFamily family, int id) {
  internal::AprilTagFamilyHandle handle(family);
  const apriltag_family_t* f = handle.get();
  LEGTRACK_CHECK(id >= 0 && id < static_cast<int>(f->ncodes))
      << "tag id " << id << " outside " << TagFamilyToString(family);
  const int n = f->total_width;
  std::vector<uint8_t> cells(static_cast<size_t>(n) * n, 0);
  // The white ring: just outside the black border for the classic families, the inner ring of the
  // detected quad for reversed-border families (same construction as the library's
  // apriltag_to_image, so printed tags match what the decoder samples).
  const int ring_width = f->width_at_border + (f->reversed_border ? 0 : 2);
  const int ring_start = (n - ring_width) / 2;
  const int ring_end = ring_start + ring_width - 1;
  for (int i = ring_start; i <= ring_end; ++i) {
    cells[ring_start * n + i] = 255;
    cells[ring_end * n + i] = 255;
    cells[i * n + ring_start] = 255;
    cells[i * n + ring_end] = 255;
  }
  const int border_start = (n - f->width_at_border) / 2;
  const uint64_t code = f->codes[id];
  for (uint32_t i = 0; i < f->nbits; ++i) {
    if ((code >> (f->nbits - i - 1)) & 1u) {
      const int x = static_cast<int>(f->bit_x[i]) + border_start;
      const int y = static_cast<int>(f->bit_y[i]) + border_start;
      cells[y * n + x] = 255;
    }
  }
  return cells;
}

}  // namespace legtrack
