# Shipped marker set (legtrack_marker_set, see capture/marker_set.h).
format: legtrack_marker_set
version: 1
name: plug_in_gait
description: "Vicon Plug-in Gait lower-body markers (BTKData PiG samples BELT_C and flatFoot). No medial markers: knee and ankle centres from the lateral markers and default knee/ankle widths (capture/scaling.h)."
landmarks:
  r_asis: RASI
  l_asis: LASI
  r_psis: RPSI
  l_psis: LPSI
  r_knee_lateral: RKNE
  r_ankle_lateral: RANK
  r_heel: RHEE
  r_toe: RTOE
  l_knee_lateral: LKNE
  l_ankle_lateral: LANK
  l_heel: LHEE
  l_toe: LTOE
markers:
  - {name: RASI, aliases: [R.ASIS], segment: pelvis, weight: 1}
  - {name: LASI, aliases: [L.ASIS], segment: pelvis, weight: 1}
  - {name: RPSI, aliases: [R.PSIS], segment: pelvis, weight: 1}
  - {name: LPSI, aliases: [L.PSIS], segment: pelvis, weight: 1}
  - {name: RTHI, segment: thigh_r, weight: 1}
  - {name: RKNE, segment: thigh_r, weight: 1}
  - {name: RTIB, segment: shank_r, weight: 1}
  - {name: RANK, segment: shank_r, weight: 1}
  - {name: RHEE, segment: foot_r, weight: 1}
  - {name: RTOE, segment: foot_r, weight: 1}
  - {name: LTHI, segment: thigh_l, weight: 1}
  - {name: LKNE, segment: thigh_l, weight: 1}
  - {name: LTIB, segment: shank_l, weight: 1}
  - {name: LANK, segment: shank_l, weight: 1}
  - {name: LHEE, segment: foot_l, weight: 1}
  - {name: LTOE, segment: foot_l, weight: 1}
