legtrack_add_test(render_test
  SOURCES
    mesh_test.cc
    picture_test.cc
    rasterizer_test.cc
  DEPS legtrack::render
)

# Line charts and legend strips: the pictures are read back through core_io (imgcodecs), so a separate
# executable and render_test stays light to start. The ChartPlot cases run legtrack-plot.
legtrack_add_test(render_io_test
  SOURCES
    chart_test.cc
  DEPS legtrack::render_io legtrack::core_io
  E2E "ChartPlot.*"
)

# The textured-plane ray caster; OpenCV (core, imgproc) only as an independent reference in the test.
legtrack_add_test(textured_scene_test
  SOURCES
    textured_scene_test.cc
  DEPS legtrack::render opencv_core opencv_imgproc
)

# The sub-pixel occluding contour against OpenCV's projection and filling (imgproc, calib3d), on
# spheres and the generated leg model (model: test-only dependency, render sits below it).
legtrack_add_test(render_contour_test
  SOURCES
    contour_test.cc
  DEPS legtrack::render legtrack::model opencv_core opencv_imgproc opencv_calib3d
)
