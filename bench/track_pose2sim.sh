#!/usr/bin/env bash
# Tracks the real footage of ../shared/data/video/pose2sim_balancing (Pose2Sim's single-person demo:
# four calibrated portrait cameras, 100 frames at 60 Hz) and compares the run with Pose2Sim's results:
#   1. the rig from Calib_scene.toml (legtrack-calibrate import), cam01 and cam02 letterboxed: their
#      videos are 1080x1920, the calibrated image 1088x1920 (scaled by 1080/1088, 7 black rows above and
#      below; SOURCES.md);
#   2. a session folder referring to the shared videos (nothing copied);
#   3. the subject model sized from the keypoints (pose2sim_keypoints measure -> legtrack-model measured);
#   4. the first pose fitted to frame 0's keypoints (pose2sim_keypoints init -> pose YAML);
#   5. a walking prior from a shared walking trial (legtrack-convert on OpenSim's subject01_walk1.trc,
#      never this trial);
#   6. legtrack-track on all 100 frames without the prior, with it (default weight 0.01), and with it at
#      the first default weight 0.05;
#   7. knee and ankle centres against Pose2Sim's triangulated keypoints (pose2sim_keypoints distances),
#      as the TRC has them and moved into the tracked run's calibration's world;
#   8. legtrack-evaluate against both of Pose2Sim's OpenSim results (LSTM and body25b keypoint models);
#   9. the reference's pose against the tracked one in the images (pose2sim_reference_support, every
#      5th frame against LSTM, every 10th against body25b; about a minute a frame on a busy machine).
# Every command is printed before it runs. Figures in docs/VALIDATION.md ("Tracking real footage").
#
# Usage: bench/track_pose2sim.sh [OUT_DIR]   (default build/bench/pose2sim; LEGTRACK_DATA overrides the
# shared data folder; BIN the folder of the built programs, default build/bin)
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
bin="${BIN:-$here/build/bin}"
data="${LEGTRACK_DATA:-$here/../shared/data}"
demo="$data/video/pose2sim_balancing"
mocap="$data/mocap/opensim_subject01_walk"
out="${1:-$here/build/bench/pose2sim}"
trc="$demo/reference/pose-3d/S00_P00_T01_BalancingTrial_0-100_filt_butterworth.trc"
for f in "$demo/calibration/Calib_scene.toml" "$trc" "$mocap/subject01_walk1.trc"; do
  [[ -f "$f" ]] || { echo "error: $f not found (set LEGTRACK_DATA to the shared data folder)" >&2; exit 2; }
done
for tool in legtrack-calibrate legtrack-model legtrack-convert legtrack-track legtrack-evaluate pose2sim_keypoints \
            pose2sim_reference_support; do
  [[ -x "$bin/$tool" ]] || { echo "error: $bin/$tool not built (make build)" >&2; exit 2; }
done
run() { echo "+ $*" >&2; "$@"; }
mkdir -p "$out"

# 1. The rig.
run "$bin/legtrack-calibrate" import --from "$demo/calibration/Calib_scene.toml" --out "$out/rig.yaml" \
  --resize-camera int_cam01_img=1080x1920:letterbox --resize-camera int_cam02_img=1080x1920:letterbox
# The calibration Pose2Sim triangulated its keypoints with (its demo converts the Qualisys file), for
# step 7: the keypoints moved into the tracked run's world.
run "$bin/legtrack-calibrate" import --from "$demo/calibration/Calib_qualisys.toml" --out "$out/rig_qualisys.yaml" \
  --resize-camera cam_01=1080x1920:letterbox --resize-camera cam_02=1080x1920:letterbox

# 2. The session: the shared videos by absolute path (session.yaml's `video` is relative to the
#    session folder; an absolute one is taken as it is).
mkdir -p "$out/session"
{
  echo "frame_rate: 60"
  # Pose2Sim's TRC and .mot rows (video frames 0..99) are timed from 1/60 s: so are ours, so that
  # legtrack-evaluate's alignment by timestamps compares the same frames.
  echo "start_time: 0.016666666666666666"
  echo "frame_pattern: \"{frame:06d}.png\""  # required by the format; unused with videos
  echo "num_frames: 100"
  echo "cameras:"
  for i in 1 2 3 4; do
    echo "  - name: int_cam0${i}_img"
    echo "    video: $demo/videos/cam0${i}.mp4"
  done
} > "$out/session/session.yaml"
echo "+ wrote $out/session/session.yaml" >&2

# 3. The subject model.
measures="$(run "$bin/pose2sim_keypoints" measure --trc "$trc")"
echo "  measured: $measures" >&2
# shellcheck disable=SC2086
run "$bin/legtrack-model" measured --out "$out/model/subject.yaml" --mass 70 $measures

# 4. The first pose.
run "$bin/pose2sim_keypoints" init --trc "$trc" --model "$out/model/subject.yaml" --frame 0 --out "$out/init.yaml"

# 5. The walking prior (another person's walk; subtalar locked as in USER_GUIDE's example).
run "$bin/legtrack-convert" --out "$out/walk_prior" --no-pictures --lock subtalar_angle_r,subtalar_angle_l \
  --static "$mocap/subject01_static.trc" "$mocap/subject01_walk1.trc"

# 6. Tracking.
# bench/track_pose2sim.yaml: the tracker's options for this footage (why: docs/VALIDATION.md).
common=(--config "$here/bench/track_pose2sim.yaml" --session "$out/session" --rig "$out/rig.yaml"
        --model "$out/model/subject.yaml" --init "$out/init.yaml" --overlay-every 10 --overwrite)
run "$bin/legtrack-track" "${common[@]}" --no-prior --out "$out/track_no_prior"
run "$bin/legtrack-track" "${common[@]}" --prior "$out/walk_prior/prior.yaml" --out "$out/track_prior"
# The same prior at the first default weight, 0.05 (five times today's): this pose is far from every
# walking sample, and at 0.05 the prior pulls the legs off the person.
run "$bin/legtrack-track" "${common[@]}" --prior "$out/walk_prior/prior.yaml" --prior-weight 0.05 \
  --out "$out/track_prior_w0.05"

# 7. Knee and ankle centres against the keypoints: as the TRC has them (Calib_qualisys.toml's world),
#    and moved into the tracked run's world (Calib_scene.toml's: projected through the first,
#    triangulated through the second; the two worlds differ by 3-4 cm at the legs).
for r in track_no_prior track_prior track_prior_w0.05; do
  run "$bin/pose2sim_keypoints" distances --trc "$trc" --model "$out/model/subject.yaml" \
    --angles "$out/$r/angles.csv" --out "$out/$r/keypoint_distances.csv"
  run "$bin/pose2sim_keypoints" distances --trc "$trc" --model "$out/model/subject.yaml" \
    --angles "$out/$r/angles.csv" --keypoints-rig "$out/rig_qualisys.yaml" --rig "$out/rig.yaml" \
    --out "$out/$r/keypoint_distances_in_rig.csv"
done

# 8. Joint angles against both OpenSim results.
for ref in LSTM body25b; do
  run "$bin/legtrack-evaluate" --tracked no_prior="$out/track_no_prior" --tracked prior="$out/track_prior" \
    --tracked prior_w0.05="$out/track_prior_w0.05" \
    --reference "$demo/reference/opensim/S00_P00_T01_BalancingTrial_filt_butterworth_0-100_$ref.mot" \
    --out "$out/eval_$ref"
done
# 9. Which pose the images support, the reference's or the tracked one.
every=(5 10)
i=0
for ref in LSTM body25b; do
  run "$bin/pose2sim_reference_support" --session "$out/session" --rig "$out/rig.yaml" \
    --model "$out/model/subject.yaml" --tracked "$out/track_prior/angles.csv" \
    --reference "$demo/reference/opensim/S00_P00_T01_BalancingTrial_filt_butterworth_0-100_$ref.mot" --trc "$trc" \
    --prior "$out/walk_prior/prior.yaml" --every "${every[$i]}" \
    --out "$out/reference_support_$ref.csv" --summary "$out/reference_support_$ref.md"
  i=$((i + 1))
done
echo "done: $out" >&2
