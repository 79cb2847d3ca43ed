%YAML:1.0
---
# Colour-camera intrinsics with depth aligned to colour (pixels; depth_scale in metres per unit).
# The same values drive the synthetic camera model 'zed2-vga' (src/sim/camera_model.cpp).
model: "zed2-vga"
width: 672
height: 376
fx: 264.2
fy: 264.2
cx: 335.9
cy: 186.6
depth_scale: 0.001
