# The demo's synthetic lab session (legtrack-simulate --scenario): half a second of walking seen by four
# cameras at 640x480, the paper's 25% pixel noise, cube calibration views and marker trials.
# Every key not given here keeps its documented default (sim/scenario.h).
name: "demo"
random_seed: 7
frames: 30
frame_rate: 60
image_size: [640, 480]
motion:
  source: "walking"
disturbances:
  pixel_noise: {fraction: 0.25}
calibration:
  num_views: 30
  edge_length: 0.5
  tags_per_face: 2
