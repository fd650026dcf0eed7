// The pictures of one converted trial as chart specs (render/chart.h; drawn by legtrack::render_io,
// which this library does not link): the joint angles and the per-frame marker errors.
#pragma once

#include "capture/convert.h"
#include "render/chart.h"

namespace legtrack {

// The 12 joint angles in degrees against time (s): six panels (hip flexion, hip adduction, hip
// rotation, knee flexion, ankle dorsiflexion, subtalar; 2 columns), right and left in two colours,
// with a reference (ConvertedTrial::reference, in our signs) dashed in the same colours, flagged
// frames NaN and shaded (each frame's half interval either side). Title: the trial's file name. A
// panel whose joint has one value in every solved frame (held by InverseKinematicsOptions::locked_joints
// at 0, or locked by the model at its value) says so in its title: "(held at 0)", "(held at 5.0 deg)",
// or "(right held at 0)" / "(left held at 0)" for one side.
LineChart TrialAnglesChart(const ConvertedTrial& trial);

// The per-frame RMS and max marker error (mm) over the markers IK fitted, with OpenSim's IK
// guidelines (RMS 2 cm, max 4 cm) dashed in the same colours, flagged frames shaded. With markers
// excluded from the fit (InverseKinematicsOptions::excluded_markers) a second panel below shows
// their RMS and max (no guideline: they are not fitted), and each panel's title says which it is.
LineChart TrialMarkerErrorChart(const ConvertedTrial& trial);

// The shaded x-ranges of runs of flagged frames: [t_first - dt/2, t_last + dt/2], dt the median frame
// interval (a single frame gets a band one interval wide).
std::vector<ChartShadedRange> FlaggedFrameRanges(const IkTrialResult& ik);

}  // namespace legtrack
