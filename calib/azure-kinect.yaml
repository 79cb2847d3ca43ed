%YAML:1.0
---
# Colour-camera intrinsics with depth aligned to colour (pixels; depth_scale in metres per unit).
# The same values drive the synthetic camera model 'azure-kinect' (src/sim/camera_model.cpp).
model: "azure-kinect"
width: 1280
height: 720
fx: 607.6
fy: 607.5
cx: 638.9
cy: 367.2
depth_scale: 0.001
