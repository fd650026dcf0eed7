# legtrack-track options for Pose2Sim's demo footage (bench/track_pose2sim.sh; why: docs/VALIDATION.md,
# "Tracking real footage"). Everything else is the default.
tracker:
  # The support test leaves every camera out of frame 0 on these 1080x1920 videos (5-27 % of the
  # matched contour supported, the model on the person): keep every camera.
  min_support: 0
