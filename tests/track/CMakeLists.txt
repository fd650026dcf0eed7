legtrack_add_test(track_test
  SOURCES
    pose_solver_test.cc
    segmentation_test.cc
  # sim: the generated ring rig the solver tests' cameras come from, and the frame the segmentation's
  # real-image case draws in-process (no files, no tool).
  DEPS legtrack::track legtrack::sim
)

# The track stage on a small session the test simulates itself (library calls, no tool run).
legtrack_add_test(track_stage_test
  SOURCES
    track_stage_test.cc
  DEPS legtrack::track_tool legtrack::sim legtrack::core_io
)

# The evaluation: unit cases on motions the tests make (no OpenCV: the pictures are chart specs), the
# tool's exit codes and files, and the Pose2Sim references of the shared data.
legtrack_add_test(evaluate_test
  SOURCES evaluate_test.cc
  DEPS legtrack::evaluate
  E2E "EvaluateTool.*"
  REAL_DATA "Evaluate.ThePose2SimReferencesDisagreeAsTheirSourcesSay"
)
# The end-to-end cases run the executable.
add_dependencies(evaluate_test legtrack-evaluate)

# The paper's figure-5 experiment on a 48-frame clip at 640x480 (about a minute in Release): heavy,
# so the sanitizer run leaves it out; the 300-frame runs are bench/track_validation.sh's.
legtrack_add_test(track_heavy_test
  SOURCES track_heavy_test.cc
  DEPS legtrack::track_tool legtrack::sim
  LABEL heavy
)

# The tracker's per-frame loop allocates nothing (every allocation of the binary counted, so a case of
# its own executable).
legtrack_add_test(tracker_allocation_test
  SOURCES tracker_allocation_test.cc
  DEPS legtrack::track legtrack::sim
)

# The fit stage's first pose, its person detector and the model routes on small sessions the tests
# simulate themselves (library calls; the tools' cases run the executable).
legtrack_add_test(fit_test
  SOURCES fit_test.cc person_detector_test.cc shape_fit_test.cc
  DEPS legtrack::fit legtrack::track_tool legtrack::sim
  E2E "FirstPoseTool.*:FitTool.*"
)
add_dependencies(fit_test legtrack-fit)

# The first pose on the paper's disturbed sessions at 640x480 (about 10 s a case in Release): heavy.
legtrack_add_test(first_pose_heavy_test
  SOURCES first_pose_heavy_test.cc
  DEPS legtrack::fit legtrack::sim
  LABEL heavy
)

# The static route on the shared static trials, the lengths against the scaled models shipped beside
# them (OpenSim .osim) and Plug-in Gait's own joint centres.
legtrack_add_test(fit_real_data_test
  SOURCES fit_real_data_test.cc
  DEPS legtrack::fit legtrack::osim
  LABEL real_data
)

# Pose2Sim's reference pose against the tracker's, scored in the real footage's images: the tools
# make the rig, model and a short track from the shared files, bench/pose2sim_reference_support
# scores them (docs/VALIDATION.md "Tracking real footage").
legtrack_add_test(reference_support_test
  SOURCES reference_support_test.cc
  DEPS legtrack::core
  LABEL real_data
)
add_dependencies(reference_support_test legtrack-calibrate legtrack-model legtrack-track)
if(LEGTRACK_BUILD_BENCH)
  add_dependencies(reference_support_test pose2sim_keypoints pose2sim_reference_support)
endif()

# After every route of the fit stage, the fitted model's silhouette at the found first pose against
# the truth's, per camera, on a session at 640x480 (about 10-40 s a case in Release): heavy.
legtrack_add_test(fit_routes_iou_test
  SOURCES fit_routes_iou_test.cc
  DEPS legtrack::fit legtrack::sim
  LABEL heavy
)
