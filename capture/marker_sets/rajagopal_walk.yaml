# Shipped marker set (legtrack_marker_set, see capture/marker_set.h).
format: legtrack_marker_set
version: 1
name: rajagopal_walk
description: "Rajagopal et al. (2016) walking subject11 markers (opensim-models Pipelines/Rajagopal). Weights from ik_setup_walk.xml; medial knee/ankle and the joint-centre points only in static_walk_1."
landmarks:
  r_asis: R.ASIS
  l_asis: L.ASIS
  r_psis: R.PSIS
  l_psis: L.PSIS
  r_knee_lateral: R.Knee
  r_knee_medial: R.MKnee
  r_ankle_lateral: R.Ankle
  r_ankle_medial: R.MAnkle
  r_heel: R.Heel
  r_toe: R.Toe
  r_hip_centre: R_HJC
  r_knee_centre: R.KneeJoint
  r_ankle_centre: R.AnkleJoint
  l_knee_lateral: L.Knee
  l_knee_medial: L.MKnee
  l_ankle_lateral: L.Ankle
  l_ankle_medial: L.MAnkle
  l_heel: L.Heel
  l_toe: L.Toe
  l_hip_centre: L_HJC
  l_knee_centre: L.KneeJoint
  l_ankle_centre: L.AnkleJoint
markers:
  - {name: R.ASIS, segment: pelvis, weight: 50}
  - {name: L.ASIS, segment: pelvis, weight: 50}
  - {name: R.PSIS, segment: pelvis, weight: 40}
  - {name: L.PSIS, segment: pelvis, weight: 40}
  - {name: S2, segment: pelvis, weight: 5, optional: true}
  - {name: R_HJC, segment: pelvis, weight: 0, virtual: true}
  - {name: L_HJC, segment: pelvis, weight: 0, virtual: true}
  - {name: MidASIS, segment: pelvis, weight: 0, virtual: true}
  - {name: MidPSIS, segment: pelvis, weight: 0, virtual: true}
  - {name: R.TH1, segment: thigh_r, weight: 5}
  - {name: R.TH2, segment: thigh_r, weight: 5}
  - {name: R.TH3, segment: thigh_r, weight: 5}
  - {name: R.Knee, segment: thigh_r, weight: 35}
  - {name: R.MKnee, segment: thigh_r, weight: 1, static_only: true}
  - {name: R.KneeJoint, segment: thigh_r, weight: 0, virtual: true}
  - {name: R.SH1, segment: shank_r, weight: 1}
  - {name: R.SH2, segment: shank_r, weight: 1}
  - {name: R.SH3, segment: shank_r, weight: 1}
  - {name: R.SH4, segment: shank_r, weight: 1}
  - {name: R.Ankle, segment: shank_r, weight: 25}
  - {name: R.MAnkle, segment: shank_r, weight: 1, static_only: true}
  - {name: R.AnkleJoint, segment: shank_r, weight: 0, virtual: true}
  - {name: R.Heel, segment: foot_r, weight: 15}
  - {name: R.MT5, segment: foot_r, weight: 10}
  - {name: R.Toe, segment: foot_r, weight: 1}
  - {name: L.TH1, segment: thigh_l, weight: 15}
  - {name: L.TH2, segment: thigh_l, weight: 15}
  - {name: L.TH3, segment: thigh_l, weight: 15}
  - {name: L.TH4, segment: thigh_l, weight: 15}
  - {name: L.Knee, segment: thigh_l, weight: 35}
  - {name: L.MKnee, segment: thigh_l, weight: 1, static_only: true}
  - {name: L.KneeJoint, segment: thigh_l, weight: 0, virtual: true}
  - {name: L.SH1, segment: shank_l, weight: 1}
  - {name: L.SH2, segment: shank_l, weight: 1}
  - {name: L.SH3, segment: shank_l, weight: 1}
  - {name: L.Ankle, segment: shank_l, weight: 25}
  - {name: L.MAnkle, segment: shank_l, weight: 1, static_only: true}
  - {name: L.AnkleJoint, segment: shank_l, weight: 0, virtual: true}
  - {name: L.Heel, segment: foot_l, weight: 15}
  - {name: L.MT5, segment: foot_l, weight: 10}
  - {name: L.Toe, segment: foot_l, weight: 1}
