// Rejection of marker samples next to gaps that disagree with the marker's own trajectory, before
// filtering and inverse kinematics.
//
// Test: every valid sample with a missing neighbour (frame f-1 or f+1 missing; the first and last
// frames of the recording do not count as gaps) is predicted from "support" samples of the same
// marker that are valid and have both neighbours valid, at most `window_frames` away:
//   - two support samples on each side: the cubic through those four (interpolation across the gap);
//   - otherwise three on one side: the quadratic through those three (extrapolation);
//   - otherwise the sample cannot be checked and is rejected as well (isolated samples of a marker
//     that is mostly missing, e.g. one or two frames between two gaps without support).
// The sample is rejected when it lies more than `threshold` from the prediction. Rejected samples
// become gaps (the IK treats them as missing) and are reported per frame and marker.
//
// Why gap edges, and why 3 cm by default: docs/METHODS.md#capture-gap-edge-outliers-capturemarker_outliersh.
#pragma once

#include <string>
#include <vector>

#include "capture/marker_recording.h"

namespace legtrack {

struct GapOutlierOptions {
  // Turn the test on (default true).
  bool enabled = true;
  // Largest distance (m) of a gap-edge sample from its prediction (> 0). Default 0.03 m, see above.
  double threshold = 0.03;
  // How far (frames, >= 3) support samples may lie from the tested sample. Default 10 (0.1 s at
  // 100 Hz).
  int window_frames = 10;
  // Throws InputError naming the field ("ik.gap_outliers.threshold") when a value is out of range.
  void Validate() const;
};

// GapOutlierOptions as declared fields (core/option_fields.h).
class OptionVisitor;
void VisitFields(GapOutlierOptions& options, OptionVisitor& visit);

struct RejectedSample {
  int frame = 0;
  int marker = 0;           // column of the recording
  double deviation = 0.0;   // m from the prediction; NaN when it could not be checked
};

struct GapOutlierResult {
  MarkerRecording cleaned;               // the recording with the rejected samples missing
  std::vector<RejectedSample> rejected;  // ordered by marker, then frame
  int num_tested = 0;                    // gap-edge samples tested
};

// Tests the marker columns `columns` of the recording (empty: every column; see the file comment).
// With `enabled` off the recording is returned as it is.
GapOutlierResult RejectGapOutliers(const MarkerRecording& recording, const GapOutlierOptions& options,
                                   const std::vector<int>& columns = {});

}  // namespace legtrack
