# Franka Emika Panda arm with its hand, from example-robot-data (panda_description), for wrist/arm retargeting.
name: panda_arm
kind: arm
side: none
description: Panda 7-DoF arm with the Panda hand; q = 7 arm joints [rad] + one finger joint [m].
urdf:
  source: example-robot-data
  path: robots/panda_description/urdf/panda.urdf
wrist_frame: panda_hand
palm_frame: panda_hand_tcp
fingertips: {thumb: panda_leftfinger, index: panda_rightfinger}
keypoints: {panda_leftfinger: 4, panda_rightfinger: 8}
human_frame_rpy: [0.0, 0.0, 0.0]
scaling: 1.0
action_joints: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5, panda_joint6, panda_joint7,
                panda_finger_joint1]
