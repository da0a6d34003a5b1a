# Unitree Dex3-1 hand, left, extracted from the G1 humanoid of example-robot-data at load time.
name: dex3_left
kind: hand
side: left
description: 'Unitree Dex3-1 hand, left (the G1 of example-robot-data, BSD-3): 7 joints (thumb 3, index 2, middle 2).'
urdf:
  source: example-robot-data
  path: robots/g1_description/urdf/g1_29dof_with_hand_rev_1_0.urdf
  root_link: left_hand_palm_link
wrist_frame: left_hand_palm_link
palm_frame: left_hand_palm_link
fingertips:
  thumb: left_hand_thumb_tip
  index: left_hand_index_tip
  middle: left_hand_middle_tip
keypoints:
  left_hand_thumb_tip: 4
  left_hand_index_tip: 8
  left_hand_middle_tip: 12
  left_hand_thumb_2_link: 3
  left_hand_index_1_link: 6
  left_hand_middle_1_link: 10
human_frame_rpy:
- -1.570796
- 0.0
- -1.570796
scaling: 1.0
action_joints:
- left_hand_thumb_0_joint
- left_hand_thumb_1_joint
- left_hand_thumb_2_joint
- left_hand_middle_0_joint
- left_hand_middle_1_joint
- left_hand_index_0_joint
- left_hand_index_1_joint
frames:
  left_hand_thumb_tip:
    parent: left_hand_thumb_2_link
    xyz:
    - 0.0
    - -0.045
    - 0.0
  left_hand_index_tip:
    parent: left_hand_index_1_link
    xyz:
    - 0.045
    - 0.0
    - 0.0
  left_hand_middle_tip:
    parent: left_hand_middle_1_link
    xyz:
    - 0.045
    - 0.0
    - 0.0
