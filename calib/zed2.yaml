%YAML:1.0
---
# Colour-camera intrinsics with depth aligned to colour (pixels; depth_scale in metres per unit).
# The same values drive the synthetic camera model 'zed2' (src/sim/camera_model.cpp).
model: "zed2"
width: 1280
height: 720
fx: 528.4
fy: 528.4
cx: 639.8
cy: 357.1
depth_scale: 0.001
