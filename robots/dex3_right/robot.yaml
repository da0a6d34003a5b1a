# Unitree Dex3-1 hand, right, extracted from the G1 humanoid of example-robot-data at load time.
name: dex3_right
kind: hand
side: right
description: 'Unitree Dex3-1 hand, right (the G1 of example-robot-data, BSD-3): 7 joints (thumb 3, index 2, middle 2).'
urdf:
  source: example-robot-data
  path: robots/g1_description/urdf/g1_29dof_with_hand_rev_1_0.urdf
  root_link: right_hand_palm_link
wrist_frame: right_hand_palm_link
palm_frame: right_hand_palm_link
fingertips:
  thumb: right_hand_thumb_tip
  index: right_hand_index_tip
  middle: right_hand_middle_tip
keypoints:
  right_hand_thumb_tip: 4
  right_hand_index_tip: 8
  right_hand_middle_tip: 12
  right_hand_thumb_2_link: 3
  right_hand_index_1_link: 6
  right_hand_middle_1_link: 10
human_frame_rpy:
- 1.570796
- -0.0
- 1.570796
scaling: 1.0
action_joints:
- right_hand_thumb_0_joint
- right_hand_thumb_1_joint
- right_hand_thumb_2_joint
- right_hand_middle_0_joint
- right_hand_middle_1_joint
- right_hand_index_0_joint
- right_hand_index_1_joint
frames:
  right_hand_thumb_tip:
    parent: right_hand_thumb_2_link
    xyz:
    - 0.0
    - 0.045
    - 0.0
  right_hand_index_tip:
    parent: right_hand_index_1_link
    xyz:
    - 0.045
    - 0.0
    - 0.0
  right_hand_middle_tip:
    parent: right_hand_middle_1_link
    xyz:
    - 0.045
    - 0.0
    - 0.0
