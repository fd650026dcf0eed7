# The tracker (sections 2 and 3 of the paper): docs/ARCHITECTURE.md, track/tracker.h.
#   track        segmentation (OpenCV imgproc: filters, distance transforms; private), the projected
#                model (render), correspondences, the pose solver with the prior rows, the frame loop
legtrack_add_library(track
  SOURCES
    contour_matching.cc
    local_statistics.cc
    model_view.cc
    pose_solver.cc
    segmentation.cc
    tracker.cc
  PUBLIC_DEPS legtrack::core legtrack::model legtrack::prior Eigen3::Eigen
  PRIVATE_DEPS legtrack::render opencv_core opencv_imgproc
)

# The track stage's library side: inputs read and checked, the frame loop over a session, outputs,
# overlays (OpenCV imgproc drawing and videoio's writer) and resume.
legtrack_add_library(track_tool
  SOURCES
    overlay.cc
    track_inputs.cc
    track_stage.cc
  PUBLIC_DEPS legtrack::track legtrack::session
  PRIVATE_DEPS legtrack::evaluate legtrack::capture_io legtrack::core_io opencv_core opencv_imgproc opencv_videoio
)

legtrack_add_executable(legtrack-track
  SOURCES legtrack_track_main.cc
  DEPS legtrack::track_tool CLI11::CLI11
)

# The fit stage's library side: the subject model by its route (a given file, a static marker
# trial through the capture's scaling, the generated model for a height, a surface scan through
# model's scan_fit), and with a session the
# first pose found from one frame's images (the floor search's summed-area tables and OpenCV's HOG
# person detector, objdetect, private; the candidates' silhouettes, the tracker's rounds), its inputs
# and outputs (subject.yaml, pose.yaml, fit.yaml, the overlays of track_tool); the shape fit from the
# images (the tracker's rounds over the shape parameters too).
legtrack_add_library(fit
  SOURCES
    first_pose.cc
    fit_model.cc
    fit_stage.cc
    person_detector.cc
    region_score.cc
    shape_fit.cc
  PUBLIC_DEPS legtrack::track legtrack::session legtrack::ik legtrack::markers legtrack::scan_fit
  PRIVATE_DEPS legtrack::track_tool legtrack::capture_io legtrack::core_io opencv_core opencv_imgproc opencv_objdetect
)

legtrack_add_executable(legtrack-fit
  SOURCES legtrack_fit_main.cc
  DEPS legtrack::fit CLI11::CLI11
)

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

# The program draws the pictures (render_io's PlotLineCharts, legtrack-plot, passed to Evaluate).
legtrack_add_executable(legtrack-evaluate
  SOURCES legtrack_evaluate_main.cc
  DEPS legtrack::evaluate legtrack::render_io CLI11::CLI11
)
# The step's loop and the Heaviside's vectorise only without errno from sqrt and with selects instead
# of branches (no floating-point traps: their inputs are finite, or caught after the step); like
# prior/'s kernel sums, the files then skip the shared precompiled header.
set_source_files_properties(segmentation.cc local_statistics.cc PROPERTIES
  COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math" SKIP_PRECOMPILE_HEADERS ON)
