# The calibration issue's synthetic check from rendered images (README "Accuracy figures"): the clean
# lab's 4-camera ring (3.5 m radius) at 1280x1024, 50 views of the 0.5 m cube with 2 x 2 tags per
# face (the last on the floor), no subject images. Same seed and views as
# tests/calib/cube_end_to_end_test.cc.
preset: clean
frames: 1
image_size: [1280, 1024]
scene: {supersample: 1}
calibration: {num_views: 50, edge_length: 0.5, tags_per_face: 2, samples_per_axis: 2}
outputs: {images: false, truth_buffers: false, markers: false, scan: false, calibration: true, preview: false}
