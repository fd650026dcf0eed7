// Pictures of line charts (render/chart.h) drawn by legtrack-plot (scripts/legtrack_plot.py: Debian's
// python3 with matplotlib), the project's one way to draw a plot. In legtrack::render_io.
#pragma once

#include <filesystem>
#include <vector>

#include "render/chart.h"

namespace legtrack {

// The legtrack-plot program to run: $LEGTRACK_PLOT when set (not empty), else legtrack-plot in the
// running executable's folder (/proc/self/exe's), else the first one on PATH; empty when none is found.
std::filesystem::path FindLegtrackPlot();

// Draws each chart into its PNG with one run of legtrack-plot, and keeps each chart's spec beside its
// picture (ChartSpecPath: "knees.png" -> "knees.chart.yaml"). Both files go through AtomicFileWriter:
// inside an OutputTransaction they are renamed at its Commit() (so a failed run changes neither),
// else at once. InputError for a bad chart (ValidateLineChart, before anything is written) and, with
// legtrack-plot's message, when it fails on a spec.
// Pictures are secondary outputs: when legtrack-plot is not found or cannot run (no python3, no
// matplotlib: its exit code 3), the specs are written all the same, one warning per process names
// what to install, and the result is false. True: every picture was drawn.
bool PlotLineCharts(const std::vector<ChartPicture>& pictures);

}  // namespace legtrack
