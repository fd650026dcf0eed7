# Segmentation: the simulator draws the one real-image case's frame in-process (no files, no tool).
legtrack_add_test(segmentation_test
  SOURCES segmentation_test.cc
  DEPS legtrack::track legtrack::sim
)
