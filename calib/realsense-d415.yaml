%YAML:1.0
---
# Colour-camera intrinsics with depth aligned to colour (pixels; depth_scale in metres per unit).
# The same values drive the synthetic camera model 'realsense-d415' (src/sim/camera_model.cpp).
model: "realsense-d415"
width: 640
height: 480
fx: 615.4
fy: 615.7
cx: 321.2
cy: 238.6
depth_scale: 0.001
