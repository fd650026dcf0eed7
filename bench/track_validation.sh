#!/usr/bin/env bash
# The tracker's validation on long simulated sessions (issue 18's "Must show", docs/VALIDATION.md
# "Tracking (legtrack-track)"): real walking converted by legtrack-convert, looped in place as the
# simulated subject's motion, a prior from OTHER recordings only, four scenarios of FRAMES frames
# (4 cameras, 640x480, 60 Hz), each tracked with and without the prior and evaluated against the
# session's truth. Writes OUT/track_validation_<scenarios>.md (the tables) and OUT/<scenario>/eval/ (reports and
# pictures). Takes long (minutes per session on 2 cores); steps whose output exists are skipped, so a
# rerun continues (delete OUT/<step> to redo it).
#
# Usage: bench/track_validation.sh BUILD_DIR OUT_DIR [SCENARIO...]
#   (default every scenario: clean boxes50 bars3_dropout jumping; LEGTRACK_DATA: the shared data;
#   FRAMES: frames per session, default 300)
set -euo pipefail
if [[ $# -lt 2 ]]; then
  echo "usage: $0 BUILD_DIR OUT_DIR [SCENARIO...]" >&2
  exit 2
fi
BIN=$(cd "$1" && pwd)/bin
mkdir -p "$2"
OUT=$(cd "$2" && pwd)
DATA=${LEGTRACK_DATA:-/work/shared/data}
MOCAP=$DATA/mocap
FRAMES=${FRAMES:-300}
for tool in legtrack-convert legtrack-prior legtrack-simulate legtrack-track legtrack-evaluate; do
  [[ -x $BIN/$tool ]] || { echo "error: $BIN/$tool is missing: build first (make build)" >&2; exit 2; }
done

run() {  # prints the command, then runs it at low priority
  echo "+ $*" >&2
  nice "$@"
}

# (a) Real trials -> .mot. Tracked: OpenSim's subject01 walk (2.5 s, 60 Hz, progression already
# removed). Prior: three other subjects' walking (Vicon PiG, Rajagopal subject 11, AddBiomechanics
# subject 4), never subject01.
convert() {  # convert OUT_SUBDIR ARGS...
  local dir=$OUT/convert/$1
  shift
  [[ -d $dir ]] || run "$BIN/legtrack-convert" --quiet --no-prior --no-pictures --out "$dir" "$@"
}
convert subject01 --static "$MOCAP/opensim_subject01_walk/subject01_static.trc" \
  --lock subtalar_angle_r,subtalar_angle_l --functional-knee-axis \
  "$MOCAP/opensim_subject01_walk/subject01_walk1.trc"
convert vicon --static "$MOCAP/vicon_pig_flatFoot/PiG_Calibration3_FF.c3d" "$MOCAP/vicon_pig_flatFoot/PiG_Motion3_FF.c3d"
convert rajagopal --static "$MOCAP/rajagopal_walk_subject11/static_walk_1.trc" \
  "$MOCAP/rajagopal_walk_subject11/motion_capture_walk.trc"
D=$MOCAP/addbio_opencap_subject4
convert addbio --cutoff 0 --model "$D/Models/optimized_scale_and_markers.osim" --osim-reading nimble \
  --addbio-ik --marker-set addbio_opencap --ik-setup "$D/IK/walking1_ik_setup.xml" \
  "$D/MarkerData/walking1.trc" "$D/MarkerData/walking4.trc"

# (c) The walking-only prior, from the other subjects' trials.
PRIOR=$OUT/prior/prior.yaml
[[ -f $PRIOR ]] || run "$BIN/legtrack-prior" build --out "$PRIOR" "$OUT/convert/vicon/PiG_Motion3_FF.mot" \
  "$OUT/convert/rajagopal/motion_capture_walk.mot" "$OUT/convert/addbio/walking1.mot" "$OUT/convert/addbio/walking4.mot"

# (b, d) The scenarios: subject01's walk looped in place (sim/scenario.h motion.loop) for 1-3, the
# simulator's jumping jacks for 4.
WALK=$OUT/convert/subject01/subject01_walk1.mot
scenario() {  # scenario NAME YAML_BODY
  mkdir -p "$OUT/$1"
  cat > "$OUT/$1/scenario.yaml" <<YAML
$2
name: $1
frames: $FRAMES
outputs: {markers: false, scan: false, calibration: false, preview: false}
YAML
  [[ -f $OUT/$1/session/session.yaml ]] ||
    run "$BIN/legtrack-simulate" --quiet --scenario "$OUT/$1/scenario.yaml" --out "$OUT/$1/session" --overwrite
}
WALK_MOTION="motion: {source: file, file: $WALK, loop: true, start_time: 0}"
SCENARIOS=(clean boxes50 bars3_dropout jumping)
[[ $# -gt 2 ]] && SCENARIOS=("${@:3}")
declare -A BODY=(
  [clean]="preset: clean
$WALK_MOTION"
  [boxes50]="preset: boxes50
$WALK_MOTION"
  [bars3_dropout]="preset: bars3
$WALK_MOTION
disturbances: {preset: bars3, dropout: {cameras: [\"@first\"], begin_fraction: 0.75, end_fraction: 1.0}}"
  [jumping]="preset: jumping"
)

# (e, f) Track with and without the prior, evaluate against the truth.
for name in "${SCENARIOS[@]}"; do
  scenario "$name" "${BODY[$name]}"
  S=$OUT/$name/session
  for mode in prior no_prior; do
    flags=(--prior "$PRIOR")
    [[ $mode == no_prior ]] && flags+=(--no-prior)
    [[ -f $OUT/$name/$mode/angles.csv ]] ||
      run "$BIN/legtrack-track" --quiet --session "$S" --rig "$S/rig.yaml" --model "$S/truth/subject.yaml" \
        --init "$S/truth/angles.csv" --overlay-every 50 --overlay-video false "${flags[@]}" \
        --out "$OUT/$name/$mode" --overwrite
  done
  # A run whose pelvis ran away after losing track (to NaN: the constant-velocity prediction compounded
  # over frames with no camera, docs/VALIDATION.md) is evaluated up to its last frame with the pelvis
  # within 100 m; say so.
  tracked=()
  for mode in prior no_prior; do
    local_end=$(awk -F, 'NR > 1 && (/nan/ || $3 * $3 + $4 * $4 + $5 * $5 > 1e4) { print $1; exit }' "$OUT/$name/$mode/angles.csv")
    if [[ -n $local_end ]]; then
      awk -F, -v end="$local_end" 'NR > 1 && $1 == end { exit } { print }' "$OUT/$name/$mode/angles.csv" > "$OUT/$name/${mode}_finite.csv"
      echo "note: $name/$mode/angles.csv: the pelvis is beyond 100 m or NaN from frame $local_end: evaluated up to there" >&2
      tracked+=(--tracked "$mode=$OUT/$name/${mode}_finite.csv")
    else
      tracked+=(--tracked "$mode=$OUT/$name/$mode")
    fi
  done
  run "$BIN/legtrack-evaluate" "${tracked[@]}" --reference "$S/truth/angles.csv" --out "$OUT/$name/eval"
done

# Where the prior held the pose back: diagnostics.csv's prior_pull (rad, |0.125 (m - theta)| over the
# joints at the frame's end) per frame; "large" is the run's top tenth (over its 90th percentile).
# Prints the median, the 90th percentile, the largest and the frame ranges of large pull.
prior_pull_summary() {  # prior_pull_summary DIAGNOSTICS_CSV
  local column median p90
  column=$(head -1 "$1" | tr ',' '\n' | grep -nx prior_pull | cut -d: -f1)
  read -r median p90 < <(tail -n +2 "$1" | cut -d, -f"$column" | sort -g |
    awk '{ v[NR] = $1 } END { print v[int((NR + 1) / 2)], v[int(0.9 * NR + 0.5)] }')
  tail -n +2 "$1" | awk -F, -v p="$column" -v median="$median" -v p90="$p90" '
    { big = $p > p90; if ($p > max) max = $p
      if (big) { ++count; if (start == "") start = $1; last = $1 }
      if (!big && start != "") { ranges = ranges (ranges == "" ? "" : ", ") start "-" last; start = "" } }
    END { if (start != "") ranges = ranges (ranges == "" ? "" : ", ") start "-" last
          printf "prior_pull median %.4f rad, 90th percentile %.4f, max %.4f; %d frames over the 90th percentile: %s\n", median, p90, max, count, ranges }'
}

# The table: each scenario's evaluation.md, and the frame rates from track.yaml's summary.
{
  echo "# Tracker validation ($FRAMES frames per scenario)"
  for name in "${SCENARIOS[@]}"; do
    echo
    echo "## $name"
    echo
    cat "$OUT/$name/eval/evaluation.md"
    for mode in prior no_prior; do
      echo
      echo "$mode (track.yaml summary): $(sed -n '/^summary:/,/^[a-z]/p' "$OUT/$name/$mode/track.yaml" |
        grep -E '^  (frames|lost_frames|suspected_swaps|mean_confidence|frames_per_second|  [a-z]+):' | tr -s ' ' | tr '\n' ';')"
      [[ $mode == prior ]] && echo && echo "prior: $(prior_pull_summary "$OUT/$name/$mode/diagnostics.csv")"
    done
  done
} > "$OUT/track_validation_$(IFS=_; echo "${SCENARIOS[*]}").md"
echo "wrote $OUT/track_validation_$(IFS=_; echo "${SCENARIOS[*]}").md" >&2
