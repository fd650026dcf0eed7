// Private to calib/: owning handles of AprilTag library families (library types stay out of the
// public headers).
#pragma once

extern "C" {
#include <apriltag.h>
}

#include <memory>
#include <vector>

#include "calib/tag_family.h"

namespace legtrack::internal {

// Owns one apriltag_family_t. The library keeps per-detector decoding tables in family->impl, so a
// family instance must serve exactly one detector: create one handle per detector.
class AprilTagFamilyHandle {
 public:
  explicit AprilTagFamilyHandle(TagFamily family);
  ~AprilTagFamilyHandle();
  AprilTagFamilyHandle(const AprilTagFamilyHandle&) = delete;
  AprilTagFamilyHandle& operator=(const AprilTagFamilyHandle&) = delete;

  apriltag_family_t* get() const { return family_; }

 private:
  TagFamily kind_;
  // The library-created family (for the derived 2-bit family, the tag36h11 it borrows codes from).
  apriltag_family_t* base_ = nullptr;
  // What get() returns: base_ itself, or derived_ for kTag36h11Border2.
  apriltag_family_t* family_ = nullptr;
  // Storage of the derived family.
  std::unique_ptr<apriltag_family_t> derived_;
  std::vector<uint32_t> derived_bit_x_;
  std::vector<uint32_t> derived_bit_y_;
  std::vector<char> derived_name_;
};

}  // namespace legtrack::internal
