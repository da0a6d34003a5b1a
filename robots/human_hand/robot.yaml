# A kinematic human right hand whose link frames are the 21 MediaPipe keypoints (written by this project;
# regenerate with `python robots/human_hand/make_urdf.py`). The reference model for synthetic operator
# keypoints and for testing retargeting.
name: human_hand
kind: hand
side: right
description: Human right hand, 20 joints; bone lengths measured on the recorded hand of shared/data.
urdf:
  source: file
  path: human_hand.urdf
wrist_frame: wrist
palm_frame: wrist
fingertips: {thumb: thumb_tip, index: index_finger_tip, middle: middle_finger_tip, ring: ring_finger_tip,
             pinky: pinky_tip}
keypoints:
  wrist: 0
  thumb_cmc: 1
  thumb_mcp: 2
  thumb_ip: 3
  thumb_tip: 4
  index_finger_mcp: 5
  index_finger_pip: 6
  index_finger_dip: 7
  index_finger_tip: 8
  middle_finger_mcp: 9
  middle_finger_pip: 10
  middle_finger_dip: 11
  middle_finger_tip: 12
  ring_finger_mcp: 13
  ring_finger_pip: 14
  ring_finger_dip: 15
  ring_finger_tip: 16
  pinky_mcp: 17
  pinky_pip: 18
  pinky_dip: 19
  pinky_tip: 20
# The URDF is written in the canonical wrist frame itself.
human_frame_rpy: [0.0, 0.0, 0.0]
scaling: 1.0
