legtrack_add_library(prior
  SOURCES
    kernel_sum.cc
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
# The kernel sums: no errno from sqrt (so loops vectorise); on x86-64 a second build for AVX2 + FMA,
# chosen at run time (the rest of the project is built for the baseline instruction set).
set_source_files_properties(kernel_sum.cc PROPERTIES COMPILE_OPTIONS "-fno-math-errno")
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  target_sources(legtrack_prior PRIVATE kernel_sum_avx2.cc)
  set_source_files_properties(kernel_sum_avx2.cc PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma;-fno-math-errno")
  set_source_files_properties(kernel_sum.cc PROPERTIES COMPILE_DEFINITIONS LEGTRACK_HAVE_AVX2_KERNEL=1)
endif()
# Their own code-generation flags would invalidate the shared precompiled header (cmake/LegtrackHelpers.cmake).
set_source_files_properties(vector_exp.cc kernel_sum.cc kernel_sum_avx2.cc PROPERTIES SKIP_PRECOMPILE_HEADERS ON)
