# calib_test: no image files, so no OpenCV imgcodecs (~200 shared libraries per process start, and
# ctest starts one process per test case): the global --as-needed (cmake/Toolchain.cmake) drops it, as nothing here reaches
# calib/image_io.cc. calib_image_test reads the real images in ../shared/data/calib.
legtrack_add_test(calib_test
  SOURCES
    detector_test.cc
    point_target_test.cc
    target_test.cc
  DEPS legtrack::calib
)

legtrack_add_test(calib_image_test
  SOURCES
    point_target_real_test.cc
    real_data_test.cc
  DEPS legtrack::calib opencv_core opencv_calib3d
  REAL_DATA "RealChessboard.*:RealCharuco.*:RealPointTargets.*:RealImages.*"
)

# The multi-camera calibration on synthetic detections (no images, no imgcodecs).
legtrack_add_test(calibration_test
  SOURCES
    calibration_test.cc
  DEPS legtrack::calib legtrack::sim
)

# The calibration's files and executable (rig.yaml, report read back, coverage and uncertainty PNGs: links
# imgcodecs; the one-step calibration of the real chessboard images in ../shared/data/calib).
legtrack_add_test(calibration_io_test
  SOURCES
    calibration_io_test.cc
  DEPS legtrack::calib legtrack::sim yaml-cpp
  E2E "CalibrationIo.*"
  REAL_DATA "CalibrationIo.OneStepCalibrationTakesTheDetectStepsPointTargetOptions"
)
add_dependencies(calibration_io_test legtrack-calibrate)

# Rig comparison (library and the executable's compare subcommand).
legtrack_add_test(rig_compare_test
  SOURCES rig_compare_test.cc
  DEPS legtrack::calib legtrack::sim yaml-cpp
  E2E "CompareRigs.ObservedPixelsAreEveryDetectedCornerAndPoint:CompareRigs.ExecutableWritesTheReport:CompareRigs.AnImplausibleRigIsNamedNotCompared"
)
add_dependencies(rig_compare_test legtrack-calibrate)

# Issue 5's first "must show" from rendered images: sim's cube views -> detection -> calibration
# (links imgcodecs: the views are PNG files). Slow under the sanitizers: label `heavy` (Makefile).
legtrack_add_test(cube_end_to_end_test
  SOURCES cube_end_to_end_test.cc
  DEPS legtrack::calib legtrack::sim legtrack::render_io yaml-cpp
  LABEL heavy
)

# Rigs of other tools (calib/rig_import.h): conventions and errors on texts the tests write; the shared
# Pose2Sim demo's Qualisys and TOML calibrations and its reference keypoints (REAL_DATA); the tool (E2E).
legtrack_add_test(rig_import_test
  SOURCES rig_import_test.cc
  DEPS legtrack::calib legtrack::markers
  E2E "RigImport.ToolWritesNothingOnBadInputAndKeepsAnExistingRig"
  REAL_DATA "RigImportReal.*"
)
add_dependencies(rig_import_test legtrack-calibrate)
