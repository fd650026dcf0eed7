// The synthetic calibration tests' shared acceptance check (issue 5): a calibrated rig against the
// truth, next to the noise-limited optimum (the same bundle adjustment started at the truth on the same
// detections) and OpenCV's per-camera calibration, all after a rigid alignment (calib/rig_compare.h).
#pragma once

#include <gtest/gtest.h>

#include "calib/rig_compare.h"

namespace legtrack::test {

// Within 1.5x of the optimum (small absolute floors: both land in the same minimum), the issue's
// expectations (focal near 0.03 %, centres within a few mm, RMS per point <= 0.3 px) and a clear margin
// over OpenCV.
inline void ExpectNearNoiseLimitedOptimum(const RigComparison& ours, const RigComparison& optimum,
                                          const RigComparison& opencv, double rms_px) {
  EXPECT_LE(ours.max_focal_rel, 1.5 * optimum.max_focal_rel + 2e-5);
  EXPECT_LE(ours.max_principal_px, 1.5 * optimum.max_principal_px + 0.02);
  EXPECT_LE(ours.max_centre_mm, 1.5 * optimum.max_centre_mm + 0.1);
  EXPECT_LE(ours.max_rotation_deg, 1.5 * optimum.max_rotation_deg + 0.001);
  EXPECT_LT(ours.max_focal_rel, 1e-3);
  EXPECT_LT(ours.max_centre_mm, 5.0);
  EXPECT_LE(rms_px, 0.3);
  EXPECT_LT(ours.max_focal_rel, 0.5 * opencv.max_focal_rel);
  EXPECT_LT(ours.max_centre_mm, 0.5 * opencv.max_centre_mm);
}

}  // namespace legtrack::test
