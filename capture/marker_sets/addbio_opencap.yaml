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
  - {name: R_HJC, segment: pelvis, weight: 0, virtual: true}
  - {name: L_HJC, segment: pelvis, weight: 0, virtual: true}
  - {name: R_HJC_reg, segment: pelvis, weight: 0, virtual: true}
  - {name: L_HJC_reg, segment: pelvis, weight: 0, virtual: true}
  - {name: r_thigh1, segment: thigh_r, weight: 1}
  - {name: r_thigh2, segment: thigh_r, weight: 1}
  - {name: r_thigh3, segment: thigh_r, weight: 1}
  - {name: r_thigh4, segment: thigh_r, weight: 1}
  - {name: r_thigh5, segment: thigh_r, weight: 1, optional: true}
  - {name: r_knee, segment: thigh_r, weight: 1}
  - {name: r_mknee, segment: thigh_r, weight: 1, static_only: true}
  - {name: r_sh2, segment: shank_r, weight: 1}
  - {name: r_sh3, segment: shank_r, weight: 1}
  - {name: r_sh4, segment: shank_r, weight: 1}
  - {name: r_shank_antsup, segment: shank_r, weight: 1}
  - {name: r_ankle, segment: shank_r, weight: 1}
  - {name: r_mankle, segment: shank_r, weight: 1, static_only: true}
  - {name: r_calc, segment: foot_r, weight: 1}
  - {name: r_5meta, segment: foot_r, weight: 1}
  - {name: r_toe, segment: foot_r, weight: 1}
  - {name: L_thigh1, segment: thigh_l, weight: 1}
  - {name: L_thigh2, segment: thigh_l, weight: 1}
  - {name: L_thigh3, segment: thigh_l, weight: 1}
  - {name: L_thigh4, segment: thigh_l, weight: 1}
  - {name: L_knee, segment: thigh_l, weight: 1}
  - {name: L_mknee, segment: thigh_l, weight: 1, static_only: true}
  - {name: L_sh2, segment: shank_l, weight: 1}
  - {name: L_sh3, segment: shank_l, weight: 1}
  - {name: L_shank_antsup, segment: shank_l, weight: 1}
  - {name: L_ankle, segment: shank_l, weight: 1}
  - {name: L_mankle, segment: shank_l, weight: 1, static_only: true}
  - {name: L_calc, segment: foot_l, weight: 1}
  - {name: L_5meta, segment: foot_l, weight: 1}
  - {name: L_toe, segment: foot_l, weight: 1}
