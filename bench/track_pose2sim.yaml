# legtrack-track options for Pose2Sim's demo footage (bench/track_pose2sim.sh; why: docs/VALIDATION.md,
# "Tracking real footage"). Everything else is the default.
tracker:
  # Keep every camera in every frame: at the default 0.3 the support test leaves single cameras out of
  # single frames on these compressed 1080x1920 videos, and the left foot then wanders.
  min_support: 0
