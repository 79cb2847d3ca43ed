%YAML:1.0
---
# Pomona pipeline configuration (PipelineConfig, include/pomona/pipeline_config.hpp).
# Units: metres, seconds, radians. Keys left out keep their defaults.
# depth sensor preset: realsense-d415, realsense-d435, azure-kinect, realsense-l515, zed2, or custom (depth_noise as given) (default "realsense-d415")
sensor: "realsense-d415"
depth_noise:
   # depth noise sigma(z) = sigma0_m + per_m z + per_m2 z^2 (1 sigma, metres) (default 0.001)
   sigma0_m: 0.001
   # linear term (time of flight) (default 0.0)
   per_m: 0.0
   # quadratic term (stereo) (default 0.0025)
   per_m2: 0.0025
# tighten the model per frame by the noise measured in it (never widened) (default true)
estimate_noise: true
# estimate the colour-depth offset and box looseness from each frame's fits, and refit with aligned boxes (default true)
align_boxes: true
# refit fits without their points of another colour than the fruit (leaves against its rim), and spheres grown past the box's outline: look past no-depth bands beside a box, fit the box outline, seed from the box's angular size (issue 12; off: the plain fit) (default true)
real_frame_defences: true
# combine each fit's radius with the box's angular size at the fit's range where the fruit's outline touches both box sides of an axis (with real_frame_defences; off: the depth's radius alone) (default true)
box_radius: true
# fit each apple as a spheroid about the up axis (the camera's -y; the base's +z with a hand-eye result) where its points show one: equatorial diameter and polar_ratio (opt-in; docs/benchmarks.md) (default false)
fruit_spheroid: false
# rms flattening of the fruit (1 - polar / equatorial radius) the fits' sigmas allow for (0.087: apples 0.85-1; 0 = spheres) (default 0.087)
fruit_flattening_rms: 0.087
radius:
   # smallest plausible apple radius, metres (lift window, fit bounds) (default 0.025)
   min_m: 0.025
   # largest plausible apple radius, metres (default 0.065)
   max_m: 0.065
detector:
   # builtin (the shipped model), colour (no weights) or onnx (detector.model) (default "builtin")
   kind: "builtin"
   # YOLO ONNX file for kind onnx (YOLOv5/v8/11/YOLOX exports) (default "")
   model: ""
   # onnx output layout: auto, yolov5, yolov8, yolo11, yolox (default "auto")
   layout: "auto"
   # hard, soft-linear or soft-gaussian; empty = the detector's own (default "")
   nms: ""
   # network input side in pixels, a multiple of 32; 0 = the detector's own (default 0)
   input_size: 0
   # images larger than the network's field: off, auto (one pass with the input grown to the tile scale when the model takes any size, else tiles) or on (overlapping tiles, one NMS) (default "auto")
   tiling: "auto"
   # tile side in image pixels; 0 = the detector's own (builtin 640, onnx its input side) (default 0)
   tile_size: 0
   # score threshold in [0, 1]; negative = the detector's own (default -1.0)
   score: -1.0
   # NMS IoU threshold (onnx) (default 0.45)
   iou: 0.45
   # class ids kept (e.g. [ 47 ] for COCO apple); empty = all (default [])
   classes: []
   # most detections per frame (default 300)
   max_detections: 300
# obstacle octree voxel edge, metres (default 0.01)
map_resolution_m: 0.01
# points farther from the camera are not mapped, metres (default 2.0)
map_max_range_m: 2.0
# leaf voxels are soft (a gripper may push through a few); false = all rigid (default true)
classify_leaves: true
# approach corridor radius, metres (default 0.03)
gripper_radius_m: 0.03
# pre-grasp distance before the fruit surface, metres (default 0.15)
standoff_m: 0.15
# leaf voxels a corridor may pass through (0 = leaves block) (default 40)
leaf_budget_voxels: 40
# arm speed for reported path times, m/s (default 0.1)
arm_speed_m_s: 0.1
fusion:
   # fuse each apple's fits over frames into one fruit with a stable id (default true)
   enabled: true
   # Mahalanobis distance^2 (3 dof) beyond which a view is down-weighted; 16.27 = 99.9 % (default 16.27)
   gate_chi2: 16.27
   # centres at least this many (smaller) radii apart are different apples (default 1.5)
   distinct_radii: 1.5
   # a fruit missed this often, and more often than seen, is dropped (0 = never) (default 2)
   drop_after_misses: 2
   # per-view error the fit sigmas do not hold (arm + hand-eye), metres (default 0.002)
   pose_sigma_m: 0.002
# hand-eye result YAML; empty = uncalibrated (targets in the camera frame) (default "")
hand_eye_file: ""
# fruits fitted in parallel per frame (default 1)
threads: 1
