# Franka Emika Panda hand (parallel gripper), from example-robot-data (panda_description), without the arm.
name: panda_gripper
kind: gripper
side: none
description: Panda hand; one actuated finger joint [m] per finger, the second finger mimics the first.
urdf:
  source: example-robot-data
  path: robots/panda_description/urdf/panda.urdf
  root_link: panda_hand
wrist_frame: panda_hand
palm_frame: panda_hand_tcp
# The thumb-index aperture of the human hand drives the opening between the two fingers.
fingertips: {thumb: panda_leftfinger, index: panda_rightfinger}
keypoints: {panda_leftfinger: 4, panda_rightfinger: 8}
# panda_hand: +z the approach direction (human: along the fingers), +y the finger opening (human: radial).
human_frame_rpy: [0.0, 0.0, 0.0]
scaling: 1.0
action_joints: [panda_finger_joint1]
