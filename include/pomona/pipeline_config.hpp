#pragma once
// The one configuration of a Pipeline (pipeline.hpp). Settings that several stages share are
// defined here once and passed down: the depth noise model (lift, fit, free-space check and
// obstacle map), the plausible apple radius (lift window, fit bounds, visibility check) and
// the gripper (corridor check, pre-grasp stand-off). The per-stage option structs are filled
// from it by localizeOptions() and harvestOptions().
// Stored as YAML (io/pipeline_config_yaml.hpp); `pomona config --dump` prints every default.
#include <string>

#include "pomona/depth_noise.hpp"
#include "pomona/detect/detector_config.hpp"
#include "pomona/fusion/fruit_tracker.hpp"
#include "pomona/harvest.hpp"
#include "pomona/localize.hpp"

namespace pomona {

// Apple radius bounds, metres: 0 < min_m < max_m < 1.
struct RadiusRange {
  double min_m = 0.025;
  double max_m = 0.065;  // 130 mm: real fruit up to 120 mm is never at the bound
  bool IsValid(std::string* why) const;
};

struct PipelineConfig {
  // Depth sensor preset (depth_noise.hpp) that sets depth_noise; setSensor() keeps both in step.
  // "custom": depth_noise as given.
  std::string sensor = "realsense-d415";
  DepthNoise depth_noise = sensorPreset("realsense-d415").noise;
  bool estimate_noise = true;  // tighten depth_noise per frame by the noise measured in it (never widen)
  // Estimate how the detector's boxes sit on the depth image (colour-depth offset, boxes drawn
  // loose) from each frame's fits and refit with the boxes aligned (box_alignment.hpp); the
  // estimate carries over to the next frame.
  bool align_boxes = true;
  // Issue 12's defences against real-frame artefacts (localize.hpp, withRealFrameDefences): a
  // refit without the points whose colour is not the fruit's, and a second pass on fits grown
  // into the canopy past the box's outline; off gives the plain fit.
  bool real_frame_defences = true;
  // The box's angular size joins each fit's radius where the fruit's outline touches both box
  // sides of an axis (localize.hpp, fuse_box_radius; part of the defences: off with them). Off:
  // the radius is the depth fit's alone (boxes from a detector whose sizes are not the fruit's).
  bool box_radius = true;
  // Each fit's radius joins the frame's other sized fruit as a prior (size_prior.hpp; needs
  // box_radius): a partly hidden, far fruit takes most of its size from the tree's others.
  // Off: each fruit's size is its own readings' alone (a frame of mixed cultivars, or size
  // grading where the spread of sizes matters more than each fruit's error).
  bool size_prior = true;
  // Opt-in: each apple fitted as a spheroid about the up axis where its points show one
  // (fit/spheroid_fit.hpp): the equatorial diameter and Fruit::polar_ratio. Up is the camera's -y,
  // or with a hand-eye result the base frame's +z (REP 103). Off by default (docs/benchmarks.md).
  bool fruit_spheroid = false;
  // How far the fruit may be from a sphere: the rms of its flattening (1 - polar / equatorial
  // radius), which the fits' sigmas carry (fit/sphere_fit.hpp, SphereFitOptions::flattening_rms;
  // 0.087: Fuji-like apples, 0.85-1; 0 = the fruit is a sphere).
  double fruit_flattening_rms = 0.087;
  RadiusRange radius;
  detect::DetectorConfig detector;
  double map_resolution_m = 0.01;  // obstacle octree voxel edge
  double map_max_range_m = 2.0;    // farther points are not mapped
  bool classify_leaves = true;     // leaf voxels (soft) vs branches, posts, wires (rigid)
  double gripper_radius_m = 0.03;  // approach corridor radius
  double standoff_m = 0.15;        // pre-grasp distance before the fruit surface
  int leaf_budget_voxels = 40;     // leaf voxels a corridor may push through
  double arm_speed_m_s = 0.1;      // for reported path times
  fusion::FusionOptions fusion;
  // Hand-eye result YAML (`pomona calibrate handeye`); "" = uncalibrated: targets in the camera
  // frame, and frames are fused as if the camera did not move.
  std::string hand_eye_file;
  // 1: everything on the calling thread. 2 or more: the cloud and noise estimate are made
  // while the detector runs, the fruits are fitted in parallel and the map's two passes run as
  // two tasks, on OpenCV's thread pool (the detector's, so that its idle workers do not compete
  // with ours; cv::setNumThreads sizes it). Results are the same for any value.
  int threads = 1;

  // Sets sensor and depth_noise from a preset; throws pomona::Error naming the known ones.
  void setSensor(const std::string& name);
  // The stage options, with the frame's depth noise (the config's, or as estimated).
  LocalizeOptions localizeOptions(const DepthNoise& noise) const;
  LocalizeOptions localizeOptions() const { return localizeOptions(depth_noise); }
  HarvestOptions harvestOptions(const DepthNoise& noise) const;
  HarvestOptions harvestOptions() const { return harvestOptions(depth_noise); }
  // Every field in range; why names the YAML key (e.g. "depth_noise.sigma0_m: ...").
  bool IsValid(std::string* why) const;
};

}  // namespace pomona
