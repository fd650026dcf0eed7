legtrack_add_library(calib
  SOURCES
    calibration.cc
    calibration_uncertainty.cc
    calibrate_tool.cc
    calibration_io.cc
    charuco_detector.cc
    chessboard_detector.cc
    detection_run.cc
    detections.cc
    detector.cc
    image_io.cc
    point_detector.cc
    point_target.cc
    rig_compare.cc
    rig_import.cc
    sheet_raster.cc
    synthetic_detections.cc
    tag_family.cc
    target.cc
    target_generator.cc
    target_quads.cc
    target_print.cc
  PUBLIC_DEPS legtrack::core legtrack::core_io legtrack::render  # calib/image.h includes core/image_file.h, target_quads.h render/textured_scene.h
  PRIVATE_DEPS Ceres::ceres apriltag::apriltag apriltag::apriltag-utils opencv_core opencv_imgproc opencv_calib3d opencv_aruco
    pugixml::pugixml tomlplusplus::tomlplusplus  # rig_import.cc
)

legtrack_add_executable(legtrack-calibrate
  SOURCES legtrack_calibrate_main.cc
  DEPS legtrack::calib CLI11::CLI11
)
