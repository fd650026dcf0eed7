legtrack_add_test(render_test
  SOURCES
    mesh_test.cc
    picture_test.cc
    rasterizer_test.cc
  DEPS legtrack::render
)

# PNG round trips need imgcodecs: a separate executable, so render_test stays light to start.
legtrack_add_test(render_io_test
  SOURCES
    image_io_test.cc
  DEPS legtrack::render_io
)

# The textured-plane ray caster; OpenCV (core, imgproc) only as an independent reference in the test.
legtrack_add_test(textured_scene_test
  SOURCES
    textured_scene_test.cc
  DEPS legtrack::render opencv_core opencv_imgproc
)
