# Shadow (ADROIT) hand, right, from the gymnasium-robotics MJCF, extracted from body 'palm' at load time.
name: shadow_right
kind: hand
side: right
description: 'Shadow hand (ADROIT model, gymnasium-robotics 1.4.2 (MIT), the ADROIT files Apache-2.0): 24 joints, of which the 22 finger joints
  below the palm are retargeted (the 2 wrist joints are left to the wrist retargeter).'
urdf:
  source: package
  package: gymnasium_robotics
  path: envs/assets/adroit_hand/adroit_relocate.xml
  format: mjcf
  root_link: palm
wrist_frame: palm
palm_frame: palm
fingertips:
  thumb: S_thtip
  index: S_fftip
  middle: S_mftip
  ring: S_rftip
  pinky: S_lftip
keypoints:
  S_thtip: 4
  S_fftip: 8
  S_mftip: 12
  S_rftip: 16
  S_lftip: 20
  thhub: 2
  ffmiddle: 6
  mfmiddle: 10
  rfmiddle: 14
  lfmiddle: 18
human_frame_rpy:
- 0.030182
- -0.0
- -1.570796
scaling: 1.1935
action_joints:
- FFJ3
- FFJ2
- FFJ1
- FFJ0
- MFJ3
- MFJ2
- MFJ1
- MFJ0
- RFJ3
- RFJ2
- RFJ1
- RFJ0
- LFJ4
- LFJ3
- LFJ2
- LFJ1
- LFJ0
- THJ4
- THJ3
- THJ2
- THJ1
- THJ0
