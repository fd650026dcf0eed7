// The evaluation's pictures as chart specs (render/chart.h, plain data; the caller draws them, e.g.
// with render_io's PlotLineCharts).
#pragma once

#include <vector>

#include "render/chart.h"
#include "track/motion_compare.h"

namespace legtrack {

// The paper's figure 5: the right and the left knee (degrees) over the reference's time, the
// reference in black and each tracked run in its own colour, shifted by its lag (at tracked time +
// lag); the x range covers the compared frames of every run. `tracked[i]` is the motion `runs[i]`
// compared.
LineChart KneeAnglesChart(const ComparedMotion& reference, const std::vector<const ComparedMotion*>& tracked,
                          const std::vector<RunEvaluation>& runs);

// One run's error curves (degrees over the tracked time): a panel per compared joint, right side in the
// left column and left side in the right, the pelvis distance (cm) and orientation (deg) where compared;
// zero and, on the knees, +-loss threshold as lines; the frames over the threshold shaded.
LineChart JointErrorChart(const RunEvaluation& run);

}  // namespace legtrack
