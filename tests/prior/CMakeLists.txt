legtrack_add_test(prior_test
  SOURCES
    kernel_sum_test.cc
    kernel_width_test.cc
    parzen_prior_test.cc
    training_set_test.cc
  # model: legtrack's own .mot files (model/motion_io.h) as training inputs.
  DEPS legtrack::prior legtrack::model CLI11::CLI11
  E2E "PriorTool.TheExecutableExitsWithTwoOnBadInputAndWritesNothing:PriorTool.QuietIsAcceptedAfterTheSubcommand:PriorTool.HelpDescribesEveryOption"
  REAL_DATA "TrainingSet.RealReferencesFromTwoModelFamiliesAgreeOnKneeFlexionSign"
)
# The end-to-end test runs the executable.
add_dependencies(prior_test legtrack-prior)
