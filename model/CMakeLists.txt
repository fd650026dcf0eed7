# model: filled in by its component

# Procedural motion (walking from normative curves, jumping jack), angles CSV and .mot output.
legtrack_add_library(motion
  SOURCES
    motion.cc
    motion_io.cc
  PUBLIC_DEPS legtrack::core
)
