# LEAP hand V1, right, from the ghand package (pip install 'dexshare[hands]').
name: leap_right
kind: hand
side: right
description: LEAP hand V1, right (ghand 0.1.0, Apache-2.0); 16 joints (4 fingers x 4), no pinky.
urdf:
  source: package
  package: ghand
  path: assets/models/urdf/ghand_right.urdf
wrist_frame: root
palm_frame: root
fingertips:
  thumb: tip_soft__thumb
  index: tip_soft_2
  middle: tip_soft
  ring: tip_soft_1
keypoints:
  tip_soft__thumb: 4
  tip_soft_2: 8
  tip_soft: 12
  tip_soft_1: 16
  xc330_t288_t_7: 2
  hnx330_n102_11: 6
  hnx330_n102_9: 10
  hnx330_n102_14: 14
human_frame_rpy:
- 0.107725
- 1.523794
- 7.8e-05
scaling: 1.3133
action_joints:
- id0
- id1
- id10
- id11
- id12
- id13
- id14
- id15
- id2
- id3
- id4
- id5
- id6
- id7
- id8
- id9
