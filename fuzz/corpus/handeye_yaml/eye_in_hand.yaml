%YAML:1.0
---
mode: eye_in_hand
T_gripper_camera: !!opencv-matrix
   rows: 4
   cols: 4
   dt: d
   data: [ 1., 0., 0., 0.05, 0., 1., 0., 0.01, 0., 0., 1., 0.1, 0., 0., 0., 1. ]
T_base_board: !!opencv-matrix
   rows: 4
   cols: 4
   dt: d
   data: [ 1., 0., 0., 0.05, 0., 1., 0., 0.01, 0., 0., 1., 0.1, 0., 0., 0., 1. ]
translation_m: [ 0.05, 0.01, 0.1 ]
quaternion_xyzw: [ 0., 0., 0., 1. ]
