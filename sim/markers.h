// Simulated marker recordings of the subject: what a marker-based system (the paper's second camera
// ring) would record from skin markers on the leg suit, as MarkerRecording (capture/) for TRC files.
//
// The marker model (skin motion coupled to the adjacent joints plus a smooth wobble, white
// measurement noise, every coefficient from the seed, so the same seed gives the same recording):
// docs/METHODS.md#sim-simulated-markers-simmarkersh.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "capture/marker_recording.h"
#include "model/leg_model.h"
#include "model/motion.h"
#include "sim/scenario.h"

namespace legtrack {

// Markers of `model` over `motion` (its clock: sample k at motion_start + k / options.frame_rate for
// `num_samples` samples; PoseAtTime interpolates). Recording times start at 0 (k / frame_rate), frame
// numbers at 1. `trial` names the noise stream ("static", "motion").
MarkerRecording SimulateMarkerTrial(const LegModel& model, const Motion& motion, double motion_start, int num_samples,
                                    const SimMarkerOptions& options, std::uint64_t random_seed, const std::string& trial);

// The static trial: the zero pose standing (LegModel::StandingPose) at `world_from_pelvis`'s place,
// options.static_duration seconds.
MarkerRecording SimulateStaticTrial(const LegModel& model, const Rigid3d& world_from_pelvis,
                                    const SimMarkerOptions& options, std::uint64_t random_seed);

}  // namespace legtrack
