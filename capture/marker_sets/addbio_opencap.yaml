# Shipped marker set (legtrack_marker_set, see capture/marker_set.h).
format: legtrack_marker_set
version: 1
name: addbio_opencap
description: "OpenCap validation-study lab markers as processed by AddBiomechanics (nimblephysics data/grf/Subject4). Weights 1 as in walking1_ik_setup.xml; r_thigh5 is optional (missing in ~90% of walking frames); medial knee/ankle only in static1."
landmarks:
  r_asis: r.ASIS
  l_asis: L.ASIS
  r_psis: r.PSIS
  l_psis: L.PSIS
  r_knee_lateral: r_knee
  r_knee_medial: r_mknee
  r_ankle_lateral: r_ankle
  r_ankle_medial: r_mankle
  r_heel: r_calc
  r_toe: r_toe
  r_hip_centre: R_HJC
  l_knee_lateral: L_knee
  l_knee_medial: L_mknee
  l_ankle_lateral: L_ankle
  l_ankle_medial: L_mankle
  l_heel: L_calc
  l_toe: L_toe
  l_hip_centre: L_HJC
markers:
  - {name: r.ASIS, aliases: [RASI], segment: pelvis, weight: 1}
  - {name: L.ASIS, aliases: [LASI], segment: pelvis, weight: 1}
  - {name: r.PSIS, aliases: [RPSI], segment: pelvis, weight: 1}
  - {name: L.PSIS, aliases: [LPSI], segment: pelvis, weight: 1}
  # R_HJC / L_HJC (and the *_reg variants) are hip centres the lab computed from the pelvis markers.
  # A hip centre is both a point fixed in the pelvis and the femur's origin; which segment carries the
  # marker matters only where the model's hip centre is not the marker itself. On these recordings
  # R_HJC and L_HJC keep their distances to the four pelvis markers better than those keep theirs to
  # each other (largest standard deviation over the frames 2.2-3.1 mm against 3.6-5.9 mm; walking1/2,
  # DJ1/3), not those to the thigh markers (smallest 4.1-7.4 mm): they move with the pelvis. So here
  # they are pelvis points:
  #   scaling: with hip_centre virtual_markers the hip centre IS this point, on either segment the
  #     same place at every pose; with harrington2007 / functional the model keeps the lab's point
  #     where the recording has it, rigid with the pelvis. On the femur it would sit |lab centre - our
  #     centre| off the joint (2.1 cm in AddBiomechanics' optimized_scale_and_markers.osim, which puts
  #     it on femur_r/l, <fixed>false</fixed>, placed by its own fit) and swing with every hip angle,
  #     which the recorded point does not.
  #   IK: weight 0 and virtual: never fitted either way (on thigh_r / thigh_l every figure of the
  #     ConvertReal tests in tests/capture/convert_test.cc stays as it is; AddBioHipCentresMoveWithThePelvis
  #     there checks the rigidity above). A .osim model brings its own marker placement (the
  #     femur's), the set's segment is not used for it.
  - {name: R_HJC, segment: pelvis, weight: 0, virtual: true}
  - {name: L_HJC, segment: pelvis, weight: 0, virtual: true}
  - {name: R_HJC_reg, segment: pelvis, weight: 0, virtual: true}
  - {name: L_HJC_reg, segment: pelvis, weight: 0, virtual: true}
  # The thigh and shank clusters are tracking markers (tracking: true), as AddBiomechanics' model file
  # optimized_scale_and_markers.osim marks them (<fixed>false</fixed>); the knee and ankle markers, the
  # pelvis and the foot markers are anatomical (<fixed>true</fixed>). legtrack-convert --addbio-ik
  # without --model leaves the tracking ones out of the fit (ConvertOptions::exclude_tracking_markers).
  - {name: r_thigh1, segment: thigh_r, weight: 1, tracking: true}
  - {name: r_thigh2, segment: thigh_r, weight: 1, tracking: true}
  - {name: r_thigh3, segment: thigh_r, weight: 1, tracking: true}
  - {name: r_thigh4, segment: thigh_r, weight: 1, tracking: true}
  - {name: r_thigh5, segment: thigh_r, weight: 1, optional: true, tracking: true}
  - {name: r_knee, segment: thigh_r, weight: 1}
  - {name: r_mknee, segment: thigh_r, weight: 1, static_only: true}
  - {name: r_sh2, segment: shank_r, weight: 1, tracking: true}
  - {name: r_sh3, segment: shank_r, weight: 1, tracking: true}
  - {name: r_sh4, segment: shank_r, weight: 1, tracking: true}
  - {name: r_shank_antsup, segment: shank_r, weight: 1, tracking: true}
  - {name: r_ankle, segment: shank_r, weight: 1}
  - {name: r_mankle, segment: shank_r, weight: 1, static_only: true}
  - {name: r_calc, segment: foot_r, weight: 1}
  - {name: r_5meta, segment: foot_r, weight: 1}
  - {name: r_toe, segment: foot_r, weight: 1}
  - {name: L_thigh1, segment: thigh_l, weight: 1, tracking: true}
  - {name: L_thigh2, segment: thigh_l, weight: 1, tracking: true}
  - {name: L_thigh3, segment: thigh_l, weight: 1, tracking: true}
  - {name: L_thigh4, segment: thigh_l, weight: 1, tracking: true}
  - {name: L_knee, segment: thigh_l, weight: 1}
  - {name: L_mknee, segment: thigh_l, weight: 1, static_only: true}
  - {name: L_sh2, segment: shank_l, weight: 1, tracking: true}
  - {name: L_sh3, segment: shank_l, weight: 1, tracking: true}
  - {name: L_shank_antsup, segment: shank_l, weight: 1, tracking: true}
  - {name: L_ankle, segment: shank_l, weight: 1}
  - {name: L_mankle, segment: shank_l, weight: 1, static_only: true}
  - {name: L_calc, segment: foot_l, weight: 1}
  - {name: L_5meta, segment: foot_l, weight: 1}
  - {name: L_toe, segment: foot_l, weight: 1}
