// Simulated marker recordings of the subject: what a marker-based system (the paper's second camera
// ring) would record from skin markers on the leg suit, as MarkerRecording (capture/) for TRC files.
//
// Marker m sits on segment k at offset o_m (LegModel markers, segment frame, metres) and moves with
// the skin. Its recorded position at time t is
//
//   p_m(t) = world_from_k(t) * (o_m + a_m(t)) + e_m(t)
//   a_m(t) = C_m (theta(t) - theta_0) + sum_{q=1..3} A_mq sin(2 pi f_mq t + phi_mq)   (segment frame)
//
// - Soft-tissue artefact a_m: a coupling C_m (3 x 12, metres per radian) to the angles of the joints
//   adjacent to the marker's segment (its own joints and those of its child segments: skin over a
//   joint slides when the joint bends, the dominant artefact in the literature, e.g. Leardini et al.
//   2005, Gait & Posture 21:212, who report several mm to 2-3 cm on the thigh), each entry
//   Normal(0, soft_tissue_gain_sd); and a smooth random wobble: per axis three sinusoids with
//   frequencies uniform in [0.3, 2] Hz, random phases and amplitudes sqrt(2/3) soft_tissue_sd (so the
//   wobble's RMS per axis is soft_tissue_sd). theta_0 = 0, the zero pose of the static trial.
// - Measurement noise e_m: white, Normal(0, noise_sd) per coordinate and sample.
// Every coefficient comes from a generator seeded by DeriveSeed(random_seed, marker name, ...), the
// noise per (marker, sample index): the same seed gives the same recording. The static trial and the
// motion trial share the artefact model (the same skin), and their noise streams differ.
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
