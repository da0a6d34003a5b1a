# PSYONIC Ability hand, left, extracted from the Alex humanoid of example-robot-data at load time.
name: ability_left
kind: hand
side: left
description: 'PSYONIC Ability hand, left (the Alex robot of example-robot-data, BSD-3): 6 actuated joints, 4 coupled finger
  joints.'
urdf:
  source: example-robot-data
  path: robots/alex_description/urdf/alex_psyonic_hands.urdf
  root_link: LeftPsyonicAbilityBaseLink
wrist_frame: LeftPsyonicAbilityBaseLink
palm_frame: LeftPsyonicAbilityBaseLink
fingertips:
  thumb: Left_thumb_anchor
  index: Left_index_anchor
  middle: Left_middle_anchor
  ring: Left_ring_anchor
  pinky: Left_pinky_anchor
keypoints:
  Left_thumb_anchor: 4
  Left_index_anchor: 8
  Left_middle_anchor: 12
  Left_ring_anchor: 16
  Left_pinky_anchor: 20
  Left_thumb_L2: 2
  Left_index_L2: 6
  Left_middle_L2: 10
  Left_ring_L2: 14
  Left_pinky_L2: 18
human_frame_rpy:
- -0.023434
- 0.021345
- 1.533096
scaling: 0.8752
action_joints:
- Left_index_q1
- Left_middle_q1
- Left_ring_q1
- Left_pinky_q1
- Left_thumb_q1
- Left_thumb_q2
mimic:
  Left_index_q2:
    joint: Left_index_q1
    multiplier: 1.05851325
    offset: 0.72349796
  Left_middle_q2:
    joint: Left_middle_q1
    multiplier: 1.05851325
    offset: 0.72349796
  Left_ring_q2:
    joint: Left_ring_q1
    multiplier: 1.05851325
    offset: 0.72349796
  Left_pinky_q2:
    joint: Left_pinky_q1
    multiplier: 1.05851325
    offset: 0.72349796
