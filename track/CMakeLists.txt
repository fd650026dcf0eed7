# The evaluate stage: tracked runs against a reference motion (no tracker, no OpenCV: the pictures are
# chart specs, drawn by the program through render_io).
#   evaluate   reading motions (model's angles CSV, prior's .mot reader with its model table), time
#              alignment, errors, loss of track, the report and the chart specs: model, prior, render
legtrack_add_library(evaluate
  SOURCES
    evaluate.cc
    evaluate_charts.cc
    motion_compare.cc
  PUBLIC_DEPS legtrack::model legtrack::prior legtrack::render
)

# The program draws the pictures (render_io's LineChartPng, passed to Evaluate).
legtrack_add_executable(legtrack-evaluate
  SOURCES legtrack_evaluate_main.cc
  DEPS legtrack::evaluate legtrack::render_io CLI11::CLI11
)
