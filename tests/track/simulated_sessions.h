// Test helper: the simulated sessions of the track tests, made quietly and with only what they read.
#pragma once

#include <filesystem>

#include "core/progress.h"
#include "sim/scenario.h"
#include "sim/session_simulator.h"

namespace legtrack::test {

// The scenario's outputs cut to the camera images, the rig and the truth (no calibration views, marker
// trials, surface scan, preview or truth buffers); a test turns back on what it needs after this.
inline void KeepImagesAndTruthOnly(ScenarioOptions* s) {
  s->outputs.calibration = s->outputs.markers = s->outputs.scan = s->outputs.preview = s->outputs.truth_buffers =
      false;
}

// Simulates `s` into the folder `session`, with no progress output.
inline void SimulateQuietly(const ScenarioOptions& s, const std::filesystem::path& session) {
  SimulateRunOptions run;
  run.progress.mode = ProgressOptions::Mode::kNever;
  SimulateSession(s, session, run);
}

}  // namespace legtrack::test
