# PSYONIC Ability hand, right, extracted from the Alex humanoid of example-robot-data at load time.
name: ability_right
kind: hand
side: right
description: 'PSYONIC Ability hand, right (the Alex robot of example-robot-data, BSD-3): 6 actuated joints, 4 coupled finger
  joints.'
urdf:
  source: example-robot-data
  path: robots/alex_description/urdf/alex_psyonic_hands.urdf
  root_link: RightPsyonicAbilityBaseLink
wrist_frame: RightPsyonicAbilityBaseLink
palm_frame: RightPsyonicAbilityBaseLink
fingertips:
  thumb: Right_thumb_anchor
  index: Right_index_anchor
  middle: Right_middle_anchor
  ring: Right_ring_anchor
  pinky: Right_pinky_anchor
keypoints:
  Right_thumb_anchor: 4
  Right_index_anchor: 8
  Right_middle_anchor: 12
  Right_ring_anchor: 16
  Right_pinky_anchor: 20
  Right_thumb_L2: 2
  Right_index_L2: 6
  Right_middle_L2: 10
  Right_ring_L2: 14
  Right_pinky_L2: 18
human_frame_rpy:
- 0.019475
- 0.021517
- 1.608511
scaling: 0.8752
action_joints:
- Right_index_q1
- Right_middle_q1
- Right_ring_q1
- Right_pinky_q1
- Right_thumb_q1
- Right_thumb_q2
mimic:
  Right_index_q2:
    joint: Right_index_q1
    multiplier: 1.05851325
    offset: 0.72349796
  Right_middle_q2:
    joint: Right_middle_q1
    multiplier: 1.05851325
    offset: 0.72349796
  Right_ring_q2:
    joint: Right_ring_q1
    multiplier: 1.05851325
    offset: 0.72349796
  Right_pinky_q2:
    joint: Right_pinky_q1
    multiplier: 1.05851325
    offset: 0.72349796
