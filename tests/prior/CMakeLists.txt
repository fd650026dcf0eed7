legtrack_add_test(prior_test
  SOURCES
    kernel_sum_test.cc
    kernel_width_test.cc
    parzen_prior_test.cc
    training_set_test.cc
  DEPS legtrack::prior
)
# The end-to-end test runs the executable.
add_dependencies(prior_test legtrack-prior)
