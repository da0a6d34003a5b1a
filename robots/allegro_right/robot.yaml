# Wonik Allegro hand, right, from example-robot-data (allegro_hand_description).
name: allegro_right
kind: hand
side: right
description: Allegro hand v4, right; 16 joints (4 fingers x 4), no pinky.
urdf:
  source: example-robot-data
  path: robots/allegro_hand_description/urdf/allegro_right_hand.urdf
wrist_frame: palm_link
palm_frame: palm_link
fingertips: {thumb: link_15.0_tip, index: link_3.0_tip, middle: link_7.0_tip, ring: link_11.0_tip}
# robot frame -> MediaPipe keypoint: fingertips, then the middle of each finger (PIP; thumb MCP).
keypoints:
  link_15.0_tip: 4
  link_3.0_tip: 8
  link_7.0_tip: 12
  link_11.0_tip: 16
  link_14.0: 2
  link_2.0: 6
  link_6.0: 10
  link_10.0: 14
# palm_link: +z along the fingers, +y towards the index, +x palmar: the human canonical wrist frame.
human_frame_rpy: [0.0, 0.0, 0.0]
scaling: 1.6
action_joints: [joint_0.0, joint_1.0, joint_2.0, joint_3.0, joint_4.0, joint_5.0, joint_6.0, joint_7.0,
                joint_8.0, joint_9.0, joint_10.0, joint_11.0, joint_12.0, joint_13.0, joint_14.0, joint_15.0]
