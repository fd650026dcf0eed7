# The demo pipeline (`make demo`, or `legtrack-run pipelines/demo.yaml --out out/demo`): a simulated
# lab session made from the built-in motions, no external files, from calibration to the report.
#
#   subject ─► motion.walking, motion.jumping_jack (the subject posed; pictures)
#           ─► training.walk1..3 ─► prior ─► prior_info, prior_eval.walking, prior_eval.jumping_jack
#   generic (a generic model), target (a printable calibration cube)
#   session (simulate) ─► calibration ─► calibration_compare
#                      ─► convert (its marker trials: angles, a prior of the session's own walk)
#                      ─► fit (the subject model fitted to the session's surface scan, and the
#                             first pose found from the first frame's images)
#                      ─► track.prior, track.no_prior ─► evaluate ─► the report
#
# Nothing the tracker uses comes from the session's truth but the rig: the model and the first pose
# are the fit's. (The calibrated rig is compared with the true one; tracking uses the true rig so
# that the pelvis is evaluated in the truth's world frame: the calibration's world is the cube's.)
# The tracker's prior is learned from three other walks (other seeds and speeds), never from the
# motion it tracks. Each stage writes into its own folder of the run folder; `legtrack-run` reruns a
# stage only when its inputs, options or the program changed (docs/USER_GUIDE.md "Pipelines").
legtrack_pipeline: 1
name: demo
description: "A simulated four-camera lab session, calibrated, converted, fitted, tracked and evaluated"

sets:
  # The three training walks: one `training` stage each, the items' keys substituted as ${item.KEY}.
  walks:
    walk1: {seed: 11, speed: 1.2}
    walk2: {seed: 12, speed: 1.3}
    walk3: {seed: 13, speed: 1.4}
  # Two built-in motions: the subject posed through them, and the walking prior's density of each.
  motions:
    walking: {cycles: 2}
    jumping_jack: {cycles: 2}
  # The two tracked runs, with the walking prior and without it (the paper's failure case).
  runs:
    prior: {}
    no_prior: {flags: {no-prior: true}}

stages:
  subject:
    tool: model measured
    flags: {height: 1.68, mass: 61}

  generic:
    tool: model generic

  motion:
    tool: model pose
    foreach: motions
    inputs: {model: "${subject}/subject.yaml"}
    flags: {motion: "${item}", cycles: "${item.cycles}", every: 4}

  training:
    tool: model pose
    foreach: walks
    inputs: {model: "${subject}/subject.yaml"}
    flags: {motion: walking, cycles: 4, seed: "${item.seed}", speed: "${item.speed}", every: 1000, no-picture: true}

  prior:
    tool: prior build
    inputs: {args: ["${training}/angles.csv"]}  # every training walk's angles

  prior_info:
    tool: prior info
    inputs: {args: ["${prior}/prior.yaml"]}

  prior_eval:
    tool: prior eval
    foreach: motions
    inputs: {args: ["${prior}/prior.yaml", "${motion}/angles.csv"]}

  target:
    tool: calibrate make-target cube
    flags: {edge: 0.5, tags-per-face: 2}

  session:
    tool: simulate
    inputs: {scenario: demo_session.yaml}

  calibration:
    tool: calibrate
    inputs: {target: "${session}/calibration/cube.yaml", images: "${session}/calibration"}
    flags: {decimation: 1, refinement: edgelines}

  calibration_compare:
    tool: calibrate compare
    inputs:
      args: ["${session}/rig.yaml", "${calibration}/rig.yaml"]
      # The distortion difference over the region the cameras saw the cube in, besides the whole image.
      detections: "${calibration}/rig_detections"

  convert:
    tool: convert
    inputs:
      args: ["${session}/markers/motion.trc"]
      static: "${session}/markers/static.trc"
      reference: "${session}/truth/angles.mot"
    flags: {reference-model: legtrack}

  fit:
    tool: fit
    options:
      session: "${session}"
      rig: "${session}/rig.yaml"
      scan: "${session}/truth/scan.ply"
      mass: 60                             # kg, the subject's (the girths start from its regression)
      first_pose: {posture: walking}

  track:
    tool: track
    foreach: runs
    options:
      session: "${session}"
      rig: "${session}/rig.yaml"
      model: "${fit}/subject.yaml"
      prior: "${prior}/prior.yaml"
      init: "${fit}/pose.yaml"

  evaluate:
    tool: evaluate
    inputs:
      tracked: ["prior=${track.prior}", "no_prior=${track.no_prior}"]
      reference: "${session}/truth/angles.csv"
