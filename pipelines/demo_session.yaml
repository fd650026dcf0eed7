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
  # The cube carried through most of the volume (the default is its middle: 0.6 m, 0.4-1.4 m), so its
  # views reach the image borders and the lens distortion there is measured, not extrapolated.
  volume_half_width: 1.2
  min_height: 0.3
  max_height: 2.2
  edge_length: 0.5
  tags_per_face: 2
