# The renderer: camera-agnostic rasteriser, meshes, pictures, and the ray caster of textured planes
# through the distorted camera, and the line-chart specs and their files (no OpenCV).
legtrack_add_library(render
  SOURCES
    chart.cc
    mesh.cc
    picture.cc
    rasterizer.cc
    textured_scene.cc
  PUBLIC_DEPS legtrack::core
)

# Pictures to files: line charts drawn by legtrack-plot (chart_plot.h runs it; the chart spec itself,
# chart.h, is plain data in legtrack::render) and the legend strips under rendered images (imgproc's
# text), apart from the rasteriser so that its users and unit tests load no OpenCV. OpenCV is private:
# the headers show core/image.h images only.
legtrack_add_library(render_io
  SOURCES
    chart_plot.cc
    legend_strip.cc
  PUBLIC_DEPS legtrack::render
  PRIVATE_DEPS legtrack::core_io opencv_core opencv_imgproc
)

# legtrack-plot (scripts/legtrack_plot.py, Debian's python3 with matplotlib and yaml): copied into bin/
# at build time and made executable, beside the stage programs that run it; whatever links render_io
# is built after it.
set(_legtrack_plot "${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/legtrack-plot")
add_custom_command(OUTPUT "${_legtrack_plot}"
  COMMAND "${CMAKE_COMMAND}" -E copy "${PROJECT_SOURCE_DIR}/scripts/legtrack_plot.py" "${_legtrack_plot}"
  COMMAND chmod 755 "${_legtrack_plot}"
  DEPENDS "${PROJECT_SOURCE_DIR}/scripts/legtrack_plot.py"
  COMMENT "Copying legtrack-plot into bin/")
# legtrack_io.py (YAML with line numbers, atomic writes), imported by legtrack-plot and legtrack-report from bin/.
set(_legtrack_io_module "${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/legtrack_io.py")
add_custom_command(OUTPUT "${_legtrack_io_module}"
  COMMAND "${CMAKE_COMMAND}" -E copy "${PROJECT_SOURCE_DIR}/scripts/legtrack_io.py" "${_legtrack_io_module}"
  DEPENDS "${PROJECT_SOURCE_DIR}/scripts/legtrack_io.py"
  COMMENT "Copying legtrack_io.py into bin/")
add_custom_target(legtrack_python_modules ALL DEPENDS "${_legtrack_io_module}")
add_custom_target(legtrack_plot_script ALL DEPENDS "${_legtrack_plot}")
add_dependencies(legtrack_plot_script legtrack_python_modules)
add_dependencies(legtrack_render_io legtrack_plot_script)
