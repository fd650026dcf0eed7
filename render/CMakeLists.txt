# The renderer: camera-agnostic rasteriser, meshes, pictures, and the ray caster of textured planes
# through the distorted camera (no OpenCV).
legtrack_add_library(render
  SOURCES
    mesh.cc
    picture.cc
    rasterizer.cc
    textured_scene.cc
  PUBLIC_DEPS legtrack::core
)

# Line charts (chart.h: the spec is plain data, drawing uses imgproc's antialiased lines and text, the
# PNG encoding core/image_file.h), apart from the rasteriser so that its users and unit tests do not
# load imgcodecs. OpenCV is private: the headers show core/image.h images only.
legtrack_add_library(render_io
  SOURCES
    chart.cc
  PUBLIC_DEPS legtrack::render
  PRIVATE_DEPS legtrack::core_io opencv_core opencv_imgproc
)
