# OrcaHand v2, right, extracted below its wrist from the orcabot bimanual arm (orca-arm) at load time.
name: orca_right
kind: hand
side: right
description: 'OrcaHand v2, right (orca-arm 0.0.0; its metadata declares no licence): 16 joints (thumb 4, 4 fingers x 3);
  the wrist joint is left to the wrist retargeter.'
urdf:
  source: package
  package: orca_arm
  path: orcabot.urdf
  root_link: orcahand_right_R-Carpals_8d1f1041
wrist_frame: orcahand_right_R-Carpals_8d1f1041
palm_frame: orcahand_right_R-Carpals_8d1f1041
fingertips:
  thumb: orcahand_right_T-DP_b7429e50
  index: orcahand_right_I-FingerTipAssembly_ec49c16c
  middle: orcahand_right_M-FingerTipAssembly_34afb748
  ring: orcahand_right_M-FingerTipAssembly_424a8e75
  pinky: orcahand_right_P-FingerTipAssembly_cd219176
keypoints:
  orcahand_right_T-DP_b7429e50: 4
  orcahand_right_I-FingerTipAssembly_ec49c16c: 8
  orcahand_right_M-FingerTipAssembly_34afb748: 12
  orcahand_right_M-FingerTipAssembly_424a8e75: 16
  orcahand_right_P-FingerTipAssembly_cd219176: 20
  orcahand_right_T-PP_68395e98: 2
  orcahand_right_I-PP_bacbd481: 6
  orcahand_right_M-PP_08efa608: 10
  orcahand_right_M-PP_8660a1eb: 14
  orcahand_right_P-PP_1d411b9b: 18
human_frame_rpy:
- 0.079902
- 0.009828
- 1.617968
scaling: 0.7209
action_joints:
- orcahand_right_P-AP_f5e42b61_to_R-Carpals_8d1f1041
- orcahand_right_P-PP_1d411b9b_to_P-AP_f5e42b61
- orcahand_right_P-FingerTipAssembly_cd219176_to_P-PP_1d411b9b
- orcahand_right_M-AP_6ec59111_to_R-Carpals_8d1f1041
- orcahand_right_M-PP_8660a1eb_to_M-AP_6ec59111
- orcahand_right_M-FingerTipAssembly_424a8e75_to_M-PP_8660a1eb
- orcahand_right_M-AP_e04a96f2_to_R-Carpals_8d1f1041
- orcahand_right_M-PP_08efa608_to_M-AP_e04a96f2
- orcahand_right_M-FingerTipAssembly_34afb748_to_M-PP_08efa608
- orcahand_right_I-AP-R_d95d02d1_to_R-Carpals_8d1f1041
- orcahand_right_I-PP_bacbd481_to_I-AP-R_d95d02d1
- orcahand_right_I-FingerTipAssembly_ec49c16c_to_I-PP_bacbd481
- orcahand_right_T-TP-R_1c2b802d_to_R-Carpals_8d1f1041
- orcahand_right_R-T-AP_a9723101_to_T-TP-R_1c2b802d
- orcahand_right_T-PP_68395e98_to_R-T-AP_a9723101
- orcahand_right_T-DP_b7429e50_to_T-PP_68395e98
