legtrack_add_test(model_test
  SOURCES
    kinematics_test.cc
    model_files_test.cc
    motion_test.cc
  DEPS legtrack::model
  REAL_DATA "MotionNormativeWalking.RangesAgreeWithAReferenceIkRecording"
)

# The tool's functions and executable (links OpenCV's imgcodecs through the picture path).
legtrack_add_test(model_tool_test
  SOURCES
    model_tool_test.cc
  DEPS legtrack::model_tool legtrack::core_io CLI11::CLI11
  E2E "ModelTool.CommandLineWritesModelsAndMeshesAndRejectsBadInput:ModelTool.HelpDescribesEveryOptionAndToolFlagsMayFollowTheSubcommand:ModelTool.TheToolValidatesBeforeWritingAndAFullDiskLeavesNothing"
)
add_dependencies(model_tool_test legtrack-model)

# The subject fit from a surface scan, on scans the tests simulate (sim/scan.h).
legtrack_add_test(scan_fit_test
  SOURCES
    scan_fit_test.cc
  DEPS legtrack::scan_fit legtrack::sim legtrack::core_io
)
