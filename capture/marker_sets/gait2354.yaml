# Shipped marker set (legtrack_marker_set, see capture/marker_set.h).
format: legtrack_marker_set
version: 1
name: gait2354
description: "OpenSim gait2354 / Hamner pipeline markers (opensim-models Gait2354_Simbody subject01). Weights from subject01_Setup_IK.xml; knee and ankle epicondyle/malleolus markers only in the static trial."
landmarks:
  r_asis: R.ASIS
  l_asis: L.ASIS
  sacrum: V.Sacral
  r_knee_lateral: R.Knee.Lat
  r_knee_medial: R.Knee.Med
  r_ankle_lateral: R.Ankle.Lat
  r_ankle_medial: R.Ankle.Med
  r_heel: R.Heel
  r_toe: R.Toe.Tip
  l_knee_lateral: L.Knee.Lat
  l_knee_medial: L.Knee.Med
  l_ankle_lateral: L.Ankle.Lat
  l_ankle_medial: L.Ankle.Med
  l_heel: L.Heel
  l_toe: L.Toe.Tip
markers:
  - {name: R.ASIS, aliases: [RASI], segment: pelvis, weight: 10}
  - {name: L.ASIS, aliases: [LASI], segment: pelvis, weight: 10}
  - {name: V.Sacral, aliases: [SACR], segment: pelvis, weight: 10}
  - {name: R.Thigh.Upper, segment: thigh_r, weight: 1}
  - {name: R.Thigh.Front, segment: thigh_r, weight: 1}
  - {name: R.Thigh.Rear, segment: thigh_r, weight: 1}
  - {name: R.Knee.Lat, segment: thigh_r, weight: 1, static_only: true}
  - {name: R.Knee.Med, segment: thigh_r, weight: 1, static_only: true}
  - {name: R.Shank.Upper, segment: shank_r, weight: 1}
  - {name: R.Shank.Front, segment: shank_r, weight: 1}
  - {name: R.Shank.Rear, segment: shank_r, weight: 1}
  - {name: R.Ankle.Lat, segment: shank_r, weight: 1, static_only: true}
  - {name: R.Ankle.Med, segment: shank_r, weight: 1, static_only: true}
  - {name: R.Heel, segment: foot_r, weight: 10}
  - {name: R.Midfoot.Sup, segment: foot_r, weight: 1}
  - {name: R.Midfoot.Lat, segment: foot_r, weight: 1}
  - {name: R.Toe.Tip, segment: foot_r, weight: 10}
  - {name: R.Toe.Lat, segment: foot_r, weight: 1}
  - {name: R.Toe.Med, segment: foot_r, weight: 1}
  - {name: L.Thigh.Upper, segment: thigh_l, weight: 1}
  - {name: L.Thigh.Front, segment: thigh_l, weight: 1}
  - {name: L.Thigh.Rear, segment: thigh_l, weight: 1}
  - {name: L.Knee.Lat, segment: thigh_l, weight: 1, static_only: true}
  - {name: L.Knee.Med, segment: thigh_l, weight: 1, static_only: true}
  - {name: L.Shank.Upper, segment: shank_l, weight: 1}
  - {name: L.Shank.Front, segment: shank_l, weight: 1}
  - {name: L.Shank.Rear, segment: shank_l, weight: 1}
  - {name: L.Ankle.Lat, segment: shank_l, weight: 1, static_only: true}
  - {name: L.Ankle.Med, segment: shank_l, weight: 1, static_only: true}
  - {name: L.Heel, segment: foot_l, weight: 10}
  - {name: L.Midfoot.Sup, segment: foot_l, weight: 1}
  - {name: L.Midfoot.Lat, segment: foot_l, weight: 1}
  - {name: L.Toe.Tip, segment: foot_l, weight: 10}
  - {name: L.Toe.Lat, segment: foot_l, weight: 1}
  - {name: L.Toe.Med, segment: foot_l, weight: 1}
