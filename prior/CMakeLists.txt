legtrack_add_library(prior
  SOURCES
    kernel_width.cc
    parzen_prior.cc
    prior_file.cc
    prior_tool.cc
    synthetic.cc
    training_set.cc
  PUBLIC_DEPS legtrack::core Eigen3::Eigen
  PRIVATE_DEPS flann::flann_cpp
)

legtrack_add_executable(legtrack-prior
  SOURCES legtrack_prior_main.cc
  DEPS legtrack::prior CLI11::CLI11
)
