# The evaluation: unit cases on motions the tests make (no OpenCV: the pictures are chart specs), the
# tool's exit codes and files, and the Pose2Sim references of the shared data.
legtrack_add_test(evaluate_test
  SOURCES evaluate_test.cc
  DEPS legtrack::evaluate
  E2E "EvaluateTool.*"
  REAL_DATA "Evaluate.ThePose2SimReferencesDisagreeAsTheirSourcesSay"
)
# The end-to-end cases run the executable.
add_dependencies(evaluate_test legtrack-evaluate)
