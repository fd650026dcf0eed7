# Shipped marker set (legtrack_marker_set, see capture/marker_set.h).
format: legtrack_marker_set
version: 1
name: rajagopal_run
description: "Rajagopal et al. (2016) running subject markers (opensim-models Pipelines/Rajagopal, motion_capture_run.trc). Weights from ik_setup_run.xml; condyles, malleoli and joint centres only in static_run.trc."
landmarks:
  r_asis: RASI
  l_asis: LASI
  r_psis: RPSI
  l_psis: LPSI
  r_knee_lateral: RLFC
  r_knee_medial: RMFC
  r_ankle_lateral: RLMAL
  r_ankle_medial: RMMAL
  r_heel: RCAL
  r_toe: RTOE
  r_hip_centre: RHJC
  r_knee_centre: RKJC
  r_ankle_centre: RAJC
  l_knee_lateral: LLFC
  l_knee_medial: LMFC
  l_ankle_lateral: LLMAL
  l_ankle_medial: LMMAL
  l_heel: LCAL
  l_toe: LTOE
  l_hip_centre: LHJC
  l_knee_centre: LKJC
  l_ankle_centre: LAJC
markers:
  - {name: RASI, segment: pelvis, weight: 100}
  - {name: LASI, segment: pelvis, weight: 100}
  - {name: RPSI, segment: pelvis, weight: 100}
  - {name: LPSI, segment: pelvis, weight: 100}
  - {name: RHJC, segment: pelvis, weight: 0, virtual: true}
  - {name: LHJC, segment: pelvis, weight: 0, virtual: true}
  - {name: RTH1, segment: thigh_r, weight: 50}
  - {name: RTH2, segment: thigh_r, weight: 50}
  - {name: RTH3, segment: thigh_r, weight: 50}
  - {name: RLFC, segment: thigh_r, weight: 1, static_only: true}
  - {name: RMFC, segment: thigh_r, weight: 1, static_only: true}
  - {name: RKJC, segment: thigh_r, weight: 0, virtual: true}
  - {name: RTB1, segment: shank_r, weight: 50}
  - {name: RTB2, segment: shank_r, weight: 50}
  - {name: RTB3, segment: shank_r, weight: 50}
  - {name: RLMAL, segment: shank_r, weight: 1, static_only: true}
  - {name: RMMAL, segment: shank_r, weight: 1, static_only: true}
  - {name: RAJC, segment: shank_r, weight: 0, virtual: true}
  - {name: RCAL, segment: foot_r, weight: 50}
  - {name: RTOE, segment: foot_r, weight: 50}
  - {name: RMT5, segment: foot_r, weight: 50}
  - {name: LTH1, segment: thigh_l, weight: 50}
  - {name: LTH2, segment: thigh_l, weight: 50}
  - {name: LTH3, segment: thigh_l, weight: 50}
  - {name: LLFC, segment: thigh_l, weight: 1, static_only: true}
  - {name: LMFC, segment: thigh_l, weight: 1, static_only: true}
  - {name: LKJC, segment: thigh_l, weight: 0, virtual: true}
  - {name: LTB1, segment: shank_l, weight: 50}
  - {name: LTB2, segment: shank_l, weight: 50}
  - {name: LTB3, segment: shank_l, weight: 50}
  - {name: LLMAL, segment: shank_l, weight: 1, static_only: true}
  - {name: LMMAL, segment: shank_l, weight: 1, static_only: true}
  - {name: LAJC, segment: shank_l, weight: 0, virtual: true}
  - {name: LCAL, segment: foot_l, weight: 50}
  - {name: LTOE, segment: foot_l, weight: 50}
  - {name: LMT5, segment: foot_l, weight: 50}
