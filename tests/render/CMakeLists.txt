legtrack_add_test(render_test
  SOURCES
    mesh_test.cc
    picture_test.cc
    rasterizer_test.cc
  DEPS legtrack::render
)

# PNG round trips and line charts need imgcodecs: a separate executable, so render_test stays light
# to start (OpenCV's imread: the reference reader of the PNG test).
legtrack_add_test(render_io_test
  SOURCES
    chart_test.cc
    image_io_test.cc
  DEPS legtrack::render_io opencv_core opencv_imgcodecs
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
