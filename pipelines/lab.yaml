# The template a lab edits for its own recordings: copy it next to the lab's data, change the paths
# and the options marked EDIT, and run
#
#   legtrack-run lab.yaml --out runs/lab            (--dry-run first: it checks every path and option)
#
# The data layout it expects (relative paths are relative to this file; docs/USER_GUIDE.md "Your own
# data, step by step" explains each step and what to look at):
#
#   calibration/target.yaml           the printed target (legtrack-calibrate make-target ... writes it)
#   calibration/images/<camera>/*.png the target filmed by every camera at once, one name per instant
#   markers/static.c3d                the subject's static marker trial (TRC or C3D)
#   markers/walk1.c3d, walk2.c3d ...  marker recordings of the motions the prior should know
#   sessions/<session>/session.yaml   each filmed session: frame rate, frame pattern, per-camera offsets,
#   sessions/<session>/<camera>/...   and one folder of frames (or one video) per camera, named as in
#                                     the calibration
#
# Add a session: one more item under `sets: sessions:`. Add marker recordings to the prior: one more
# entry under the convert stage's `args:` (then only convert and what reads its prior rerun; the
# calibration and the fit are kept).
legtrack_pipeline: 1
name: lab
description: "A lab's calibration, marker-based prior, subject fit and tracked sessions"

sets:
  sessions:                                  # EDIT: one item per filmed session; `markers`: the
    walk_01: {folder: sessions/walk_01, markers: walk1}   # marker trial recorded alongside it
    walk_02: {folder: sessions/walk_02, markers: walk2}

stages:
  calibration:
    tool: calibrate
    inputs: {target: calibration/target.yaml, images: calibration/images}
    flags:
      decimation: 1
      refinement: edgelines
      # floor-frame: "000120"                # EDIT: an image where the target stands on the floor:
      #                                        the world is then the floor plane, z up

  convert:
    tool: convert
    inputs:
      args: [markers/walk1.c3d, markers/walk2.c3d]   # EDIT: the recordings the prior learns from
      static: markers/static.c3d
    options:
      pictures: true

  fit:                                       # the subject model from the static trial, and the first
    tool: fit                                # pose from each session's first frame
    foreach: sessions
    options:
      static_trial: markers/static.c3d
      session: "${item.folder}"
      rig: "${calibration}/rig.yaml"
      first_pose: {posture: walking}         # EDIT: standing or walking in the first frame
      refine_shape: true                     # refine lengths and girths from the images

  track:
    tool: track
    foreach: sessions
    options:
      session: "${item.folder}"
      rig: "${calibration}/rig.yaml"
      model: "${fit}/subject.yaml"
      prior: "${convert}/prior.yaml"
      init: "${fit}/pose.yaml"
      # tracker: {prior_weight: 0.01}        # EDIT: how strongly the prior holds (docs/METHODS.md)

  evaluate:                                  # against the marker-based angles of the same session,
    tool: evaluate                           # when the markers were recorded alongside (else remove)
    foreach: sessions
    inputs:
      tracked: ["${track}"]
      reference: "${convert}/${item.markers}.mot"   # the angles converted from this session's markers
