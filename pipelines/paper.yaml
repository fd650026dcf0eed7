# The paper's experiments in one run (Brox et al., section 4): the leg tracker on simulated sessions
# with each of its disturbances, with the walking prior and without it, each evaluated against the
# truth. `legtrack-run pipelines/paper.yaml --out runs/paper` (about 10 minutes on 2 cores: six
# sessions of 60 frames at 640x480, twelve tracked runs); the presets are docs/SIMULATION.md's.
#
# The prior is learned from three walks of other seeds and speeds than the sessions'; the jumping-
# jack session tests a motion the prior does not know. As in the paper, tracking starts from a known
# first pose (the session's true first frame) with the session's true subject model, so the figures
# are the tracker's alone (the demo finds its first pose and fits its model instead).
legtrack_pipeline: 1
name: paper
description: "The paper's disturbances, tracked with and without the walking prior"

sets:
  walks:
    walk1: {seed: 11, speed: 1.2}
    walk2: {seed: 12, speed: 1.3}
    walk3: {seed: 13, speed: 1.4}
  presets:                                 # legtrack-simulate --preset NAME (sim/scenario.h)
    clean: {}                              # no disturbance
    noise25: {}                            # 25% of the pixels replaced by noise (the paper's figure 5)
    boxes50: {}                            # moving boxes hiding up to half of the legs
    bars3: {}                              # three bars across the images
    dropout: {}                            # a camera lost for part of the sequence
    jumping: {}                            # jumping jacks: a motion the walking prior does not know
  runs:                                    # every preset with the prior and without it
    clean_prior: {preset: clean}
    clean_no_prior: {preset: clean, flags: {no-prior: true}}
    noise25_prior: {preset: noise25}
    noise25_no_prior: {preset: noise25, flags: {no-prior: true}}
    boxes50_prior: {preset: boxes50}
    boxes50_no_prior: {preset: boxes50, flags: {no-prior: true}}
    bars3_prior: {preset: bars3}
    bars3_no_prior: {preset: bars3, flags: {no-prior: true}}
    dropout_prior: {preset: dropout}
    dropout_no_prior: {preset: dropout, flags: {no-prior: true}}
    jumping_prior: {preset: jumping}
    jumping_no_prior: {preset: jumping, flags: {no-prior: true}}

stages:
  subject:
    tool: model measured
    flags: {height: 1.68, mass: 61}

  training:
    tool: model pose
    foreach: walks
    inputs: {model: "${subject}/subject.yaml"}
    flags: {motion: walking, cycles: 4, seed: "${item.seed}", speed: "${item.speed}", every: 1000, no-picture: true}

  prior:
    tool: prior build
    inputs: {args: ["${training}/angles.csv"]}

  session:
    tool: simulate
    foreach: presets
    flags: {preset: "${item}", frames: 60}

  track:
    tool: track
    foreach: runs
    options:
      session: "${session.${item.preset}}"
      rig: "${session.${item.preset}}/rig.yaml"
      model: "${session.${item.preset}}/truth/subject.yaml"
      prior: "${prior}/prior.yaml"
      init: "${session.${item.preset}}/truth/angles.csv"   # its first row: the true first frame

  evaluate:
    tool: evaluate
    foreach: presets
    inputs:
      tracked: ["prior=${track.${item}_prior}", "no_prior=${track.${item}_no_prior}"]
      reference: "${session}/truth/angles.csv"
