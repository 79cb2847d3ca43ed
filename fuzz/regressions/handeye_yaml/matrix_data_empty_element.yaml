%YAML:1.0
---
mode: eye_to_hand
T_base_camera: !!opencv-matrix
   rows: 4
   cols: 4
   dt: d
   : !!opencv-matrixdata: [ 1., 0., 0., 0.05, 0,, 1., 0., 0.01, 0., 0., 1., 0.1, 0., 0., 0., 1. ]
