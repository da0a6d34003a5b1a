# OrcaHand v2, left, extracted below its wrist from the orcabot bimanual arm (orca-arm) at load time.
name: orca_left
kind: hand
side: left
description: 'OrcaHand v2, left (orca-arm 0.0.0; its metadata declares no licence): 16 joints (thumb 4, 4 fingers x 3);
  the wrist joint is left to the wrist retargeter.'
urdf:
  source: package
  package: orca_arm
  path: orcabot.urdf
  root_link: orcahand_left_L-Carpals_719fff8c
wrist_frame: orcahand_left_L-Carpals_719fff8c
palm_frame: orcahand_left_L-Carpals_719fff8c
fingertips:
  thumb: orcahand_left_T-DP_307db3cc
  index: orcahand_left_I-FingerTipAssembly_ed91b18a
  middle: orcahand_left_M-FingerTipAssembly_34afb748
  ring: orcahand_left_M-FingerTipAssembly_424a8e75
  pinky: orcahand_left_P-FingerTipAssembly_cd219176
keypoints:
  orcahand_left_T-DP_307db3cc: 4
  orcahand_left_I-FingerTipAssembly_ed91b18a: 8
  orcahand_left_M-FingerTipAssembly_34afb748: 12
  orcahand_left_M-FingerTipAssembly_424a8e75: 16
  orcahand_left_P-FingerTipAssembly_cd219176: 20
  orcahand_left_T-PP_ef067304: 2
  orcahand_left_I-PP_3df4f91d: 6
  orcahand_left_M-PP_08efa608: 10
  orcahand_left_M-PP_8660a1eb: 14
  orcahand_left_P-PP_1d411b9b: 18
human_frame_rpy:
- -0.079901
- 0.009821
- 1.523626
scaling: 0.7209
action_joints:
- orcahand_left_P-AP_f5e42b61_to_L-Carpals_719fff8c
- orcahand_left_P-PP_1d411b9b_to_P-AP_f5e42b61
- orcahand_left_P-FingerTipAssembly_cd219176_to_P-PP_1d411b9b
- orcahand_left_M-AP_6ec59111_to_L-Carpals_719fff8c
- orcahand_left_M-PP_8660a1eb_to_M-AP_6ec59111
- orcahand_left_M-FingerTipAssembly_424a8e75_to_M-PP_8660a1eb
- orcahand_left_M-AP_e04a96f2_to_L-Carpals_719fff8c
- orcahand_left_M-PP_08efa608_to_M-AP_e04a96f2
- orcahand_left_M-FingerTipAssembly_34afb748_to_M-PP_08efa608
- orcahand_left_I-AP-L_57ce92f7_to_L-Carpals_719fff8c
- orcahand_left_I-PP_3df4f91d_to_I-AP-L_57ce92f7
- orcahand_left_I-FingerTipAssembly_ed91b18a_to_I-PP_3df4f91d
- orcahand_left_T-TP-L_92b8100b_to_L-Carpals_719fff8c
- orcahand_left_L-T-AP_58680c44_to_T-TP-L_92b8100b
- orcahand_left_T-PP_ef067304_to_L-T-AP_58680c44
- orcahand_left_T-DP_307db3cc_to_T-PP_ef067304
