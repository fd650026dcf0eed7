#!/usr/bin/env bash
# The demo pipeline, on data the project generates itself (no external files):
#   1. a generic leg model and a measured subject model (YAML + PLY mesh),
#   2. the subject posed through a walking cycle and a jumping-jack cycle from the built-in motion
#      generators: angles.csv, angles.mot (OpenSim), one PLY per frame, and a picture of the poses,
#   3. a Parzen prior learned from three walking trials (legtrack-prior build / info),
#   4. the prior's log-density of an unseen walking trial and of the jumping jacks (legtrack-prior eval),
#   5. a printable AprilTag calibration cube (legtrack-calibrate make-target),
#   6. a synthetic lab session (legtrack-simulate, pipelines/demo_session.yaml): four cameras, walking,
#      25% pixel noise, cube calibration views, marker trials, ground truth,
#   7. the session's cameras calibrated from its cube views (legtrack-calibrate) and compared with
#      the true rig (legtrack-calibrate compare),
#   8. the session's marker trials converted to joint angles and a prior (legtrack-convert), compared
#      with the session's true angles (--reference), with pictures of the angles and marker errors,
#   9. the first pose found from the session's first frame (legtrack-fit, no truth used),
#  10. the legs tracked through the session's images from that pose (legtrack-track) with the walking
#      prior of step 3, and without the prior, both evaluated against the true angles (legtrack-evaluate:
#      the paper's figure 5). Tracking uses the true rig and the true subject model (the fit of the
#      subject's shape is still to come), so the pelvis is compared in the true rig's world frame (the
#      calibrated rig's world is the cube's frame in its first view).
# Until the pipeline runner lands, this is what `make demo` runs.
# Usage: scripts/demo.sh [BIN_DIR] [OUT_DIR]
set -euo pipefail
bin=${1:-build/bin}
out=${2:-out/demo}
rm -rf "$out"
mkdir -p "$out"
work="$out"
step() { printf '\n== %s\n' "$*"; }

step "leg models"
"$bin/legtrack-model" generic --out "$work/models/generic.yaml"
"$bin/legtrack-model" measured --height 1.68 --mass 61 --out "$work/models/subject.yaml"

step "the subject posed through walking and jumping jacks"
"$bin/legtrack-model" pose --model "$work/models/subject.yaml" --motion walking --cycles 2 --every 4 \
  --out "$work/walking"
"$bin/legtrack-model" pose --model "$work/models/subject.yaml" --motion jumping_jack --cycles 2 --every 4 \
  --out "$work/jumping_jack"

step "three more walking trials (other seeds and speeds) as training data"
for s in 1 2 3; do
  "$bin/legtrack-model" pose --model "$work/models/subject.yaml" --motion walking --cycles 4 --seed "$((s + 10))" \
    --speed "1.$((1 + s))" --every 1000 --no-picture --out "$work/training/walk$s"
done

step "a Parzen prior from the training walks"
"$bin/legtrack-prior" build --out "$work/prior/prior.yaml" \
  "$work/training/walk1/angles.csv" "$work/training/walk2/angles.csv" "$work/training/walk3/angles.csv"
"$bin/legtrack-prior" info "$work/prior/prior.yaml" | tee "$work/prior/info.txt"

step "log-density of an unseen walking trial and of the jumping jacks under the walking prior"
"$bin/legtrack-prior" eval "$work/prior/prior.yaml" "$work/walking/angles.csv" --out "$work/prior/eval_walking.csv"
"$bin/legtrack-prior" eval "$work/prior/prior.yaml" "$work/jumping_jack/angles.csv" --out "$work/prior/eval_jumping_jack.csv"
median() { tail -n +2 "$1" | cut -d, -f1 | sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }
printf 'median log-density: walking (unseen) %s, jumping jack %s\n' \
  "$(median "$work/prior/eval_walking.csv")" "$(median "$work/prior/eval_jumping_jack.csv")" | tee "$work/prior/summary.txt"

step "a printable AprilTag calibration cube"
"$bin/legtrack-calibrate" make-target cube --edge 0.5 --tags-per-face 2 --out "$work/target/cube.yaml"

step "a synthetic lab session: four cameras, walking, 25% pixel noise"
here=$(cd "$(dirname "$0")/.." && pwd)
"$bin/legtrack-simulate" --scenario "$here/pipelines/demo_session.yaml" --out "$work/session"

step "calibrate the session's cameras from its cube views"
"$bin/legtrack-calibrate" --target "$work/session/calibration/cube.yaml" --images "$work/session/calibration" \
  --decimation 1 --refinement edgelines --out "$work/calibration/rig.yaml"

step "compare the calibrated rig with the session's true rig"
# --detections: the distortion difference over the region the cameras saw the cube in, besides the
# whole image (outside the seen region the distortion is an extrapolation: with the cube only in the
# middle of the volume, a third of each image, it differed by up to 4.4 px at the image corners).
"$bin/legtrack-calibrate" compare "$work/session/rig.yaml" "$work/calibration/rig.yaml" \
  --detections "$work/calibration/rig_detections" --out "$work/calibration/compare.yaml"

step "convert the session's marker trials to joint angles and a prior, against the true angles"
"$bin/legtrack-convert" --out "$work/convert" --static "$work/session/markers/static.trc" \
  --reference "$work/session/truth/angles.mot" --reference-model legtrack "$work/session/markers/motion.trc"

step "find the subject's first pose from the first frame's images"
"$bin/legtrack-fit" --session "$work/session" --rig "$work/session/rig.yaml" \
  --model "$work/session/truth/subject.yaml" --posture walking --out "$work/fit"

step "track the legs through the session's images from it, with the walking prior and without it"
for run in prior no_prior; do
  flag=(--prior "$work/prior/prior.yaml"); [ "$run" = no_prior ] && flag=(--no-prior)
  "$bin/legtrack-track" --session "$work/session" --rig "$work/session/rig.yaml" \
    --model "$work/session/truth/subject.yaml" "${flag[@]}" --init "$work/fit/pose.yaml" \
    --out "$work/track_$run"
done
"$bin/legtrack-evaluate" --tracked prior="$work/track_prior" --tracked no_prior="$work/track_no_prior" \
  --reference "$work/session/truth/angles.csv" --out "$work/evaluation"

step "done: results in $out"
echo "  pictures: $out/walking/poses.png $out/jumping_jack/poses.png $out/session/preview.png"
echo "            $out/convert/motion_angles.png $out/convert/motion_marker_errors.png"
echo "  calibration: $out/calibration/rig.yaml (truth: $out/session/rig.yaml, comparison: $out/calibration/compare.yaml)"
echo "  joint angles for OpenSim: $out/convert/motion.mot (degrees; files otherwise in metres and radians)"
echo "  tracking: $out/track_prior/angles.csv, overlays in $out/track_prior/overlays/, evaluation $out/evaluation/evaluation.md"
echo "            the knees against the truth with and without the prior: $out/evaluation/knees.png"
echo "  next, your own data: docs/USER_GUIDE.md, section \"Your own data, step by step\""
