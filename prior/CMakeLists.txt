legtrack_add_library(prior
  SOURCES
    kernel_width.cc
    parzen_prior.cc
    prior_file.cc
    prior_tool.cc
    synthetic.cc
    training_set.cc
    vector_exp.cc
  PUBLIC_DEPS legtrack::core Eigen3::Eigen
  PRIVATE_DEPS flann::flann_cpp
)

legtrack_add_executable(legtrack-prior
  SOURCES legtrack_prior_main.cc
  DEPS legtrack::prior CLI11::CLI11
)
# Only this file: lets GCC call glibc's vectorised exp (libmvec). Its inputs are finite by contract.
set_source_files_properties(vector_exp.cc PROPERTIES COMPILE_OPTIONS "-ffast-math;-fopenmp-simd")
