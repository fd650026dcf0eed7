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

# PNG files, and line charts (chart.h: the spec is plain data, drawing uses imgproc's antialiased
# lines and text), apart from the rasteriser so that its users and unit tests do not load imgcodecs.
# OpenCV is private: the headers show core/image.h images only.
legtrack_add_library(render_io
  SOURCES
    chart.cc
    image_io.cc
  PUBLIC_DEPS legtrack::render
  PRIVATE_DEPS opencv_core opencv_imgcodecs opencv_imgproc
)
