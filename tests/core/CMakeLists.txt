legtrack_add_test(core_test
  SOURCES
    camera_test.cc
    enum_names_test.cc
    image_test.cc
    io_test.cc
    opensim_storage_test.cc
    option_fields_test.cc
    output_transaction_test.cc
    parallel_test.cc
    progress_test.cc
    rig_io_test.cc
    rigid_test.cc
    text_test.cc
  # OpenCV is the reference for the camera model here only; core itself is Eigen-only. Ceres for its
  # Jets (the templated distortion as the calibration's cost evaluates it).
  DEPS legtrack::core opencv_core opencv_calib3d Ceres::ceres CLI11::CLI11
  REAL_DATA "OpenSimStorage.TextReaderGivesWhatTheFileReaderGivesOnSharedFiles:OpenSimStorage.ReadsTheSharedReferenceFiles"
)

# Image files (core/image_file.h): links imgcodecs, so apart from core_test (OpenCV's imread /
# imencode are the independent reference of the files' layout and headers).
legtrack_add_test(core_io_test
  SOURCES
    image_file_test.cc
  DEPS legtrack::core_io opencv_core opencv_imgcodecs
)
