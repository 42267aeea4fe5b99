%YAML 1.2
---
image_width: 1536
image_height: 1024
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1379.74, 0., 760.09500000000003, 0., 1382.0799999999999,
       503.15499999999997, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
