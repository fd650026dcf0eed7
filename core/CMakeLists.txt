find_package(OpenSSL REQUIRED)

legtrack_add_library(core
  SOURCES
    atomic_file.cc
    output_transaction.cc
    parallel.cc
    camera.cc
    camera_rays.cc
    camera_io.cc
    cli.cc
    csv.cc
    data_dir.cc
    error.cc
    hash.cc
    joints.cc
    log.cc
    opensim_storage.cc
    process.cc
    progress.cc
    rig.cc
    rig_io.cc
    rigid.cc
    text.cc
    yaml_io.cc
    option_yaml.cc
    option_schema.cc
  PUBLIC_DEPS Eigen3::Eigen yaml-cpp Threads::Threads
  PRIVATE_DEPS OpenSSL::Crypto TBB::tbb
)
target_compile_definitions(legtrack_core PRIVATE
  LEGTRACK_DEFAULT_DATA_DIR="${LEGTRACK_DATA_DIR}"
  LEGTRACK_VERSION="${PROJECT_VERSION}")

# Image files (core/image_file.h): OpenCV's imgcodecs loads about 200 shared libraries at process
# start, so apart from legtrack::core; link it only where pixels meet files. OpenCV is private: the
# header shows core/image.h images only. zlib (crc32, for the PNG pHYs chunk) is private too.
legtrack_add_library(core_io
  SOURCES
    image_file.cc
  PUBLIC_DEPS legtrack::core
  PRIVATE_DEPS opencv_core opencv_imgcodecs opencv_imgproc ZLIB::ZLIB
)
