// Zero-lag low-pass filtering of marker trajectories before inverse kinematics: a 2nd-order
// Butterworth filter run forward and backward (4th order overall, no phase lag), the standard
// treatment of marker data in gait analysis (D. A. Winter, "Biomechanics and Motor Control of Human
// Movement", 4th ed. 2009, sec. 3.4.4). The cut-off is corrected for the double pass as Winter gives
// it, f_design = f_c / C with C = (2^(1/2) - 1)^(1/4) = 0.802, so that the combined filter is -3 dB at
// f_c. Each run of consecutive valid samples of a marker is filtered on its own (gaps stay gaps);
// runs shorter than `min_run_frames` are left as recorded. Ends are padded by odd reflection over
// 3 x the filter order (as scipy's filtfilt) to keep start-up transients out of the data.
#pragma once

#include "capture/marker_recording.h"

namespace legtrack {

struct MarkerFilterOptions {
  // -3 dB cut-off of the zero-lag filter, Hz (>= 0; 0 turns filtering off). Default 6 Hz, Winter's
  // choice for walking (Winter 2009, sec. 3.4.4.4). Raise it for running and jumps (10-15 Hz); it
  // must stay below half the frame rate (checked per recording: InputError otherwise).
  double cutoff_hz = 6.0;
  // Runs of valid samples shorter than this are not filtered (>= 4). Default 12.
  int min_run_frames = 12;
  // Throws InputError naming the field when a value is out of range.
  void Validate() const;
};

// A filtered copy of the recording (non-marker points and metadata kept as they are).
MarkerRecording LowPassFilterMarkers(const MarkerRecording& recording, const MarkerFilterOptions& options);

}  // namespace legtrack
