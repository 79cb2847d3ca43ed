#pragma once
// RGB-D camera models for the synthetic orchard: resolution, intrinsics and a depth-noise
// model per sensor kind. Sources and parameters are documented in docs/simulation.md.
#include <cstdint>
#include <string>
#include <vector>

#include "pomona/types.hpp"

namespace pomona::sim {

enum class DepthSensor {
  active_stereo,   // RealSense D4xx: sigma_z = z^2 * subpixel / (f * B), occlusion shadows, holes
  time_of_flight,  // Azure Kinect: small noise, flying pixels at depth edges, invalid pixels
  passive_stereo,  // ZED 2: larger disparity noise, disparity quantisation, occlusion shadows
};

struct CameraModel {
  std::string name;
  DepthSensor sensor = DepthSensor::active_stereo;
  Intrinsics intrinsics;
  double depth_scale_m = 0.001;  // metres per depth unit in depth.png
  double min_range_m = 0.3;      // closer: no depth
  double max_range_m = 10.0;     // farther: no depth
  // Stereo
  double baseline_m = 0.055;
  double subpixel_sigma_px = 0.08;   // disparity noise, 1 sigma
  double disparity_step_px = 0;      // quantisation step of disparity (0 = none)
  double correlated_fraction = 0.5;  // share of the noise variance that is spatially smooth
  bool occlusion_shadow = true;      // background seen by one imager only: no depth
  // Time of flight
  double tof_sigma0_m = 0.0;
  double tof_sigma_per_m = 0.0;
  double flying_pixel_prob = 0.0;  // at a depth edge, chance the pixel mixes both depths
  // All
  double dropout_prob = 0.005;  // random invalid pixels
};

// Known names: "realsense-d415", "azure-kinect", "zed2". Throws pomona::Error otherwise.
CameraModel cameraModel(const std::string& name);
std::vector<std::string> cameraModelNames();

// 1-sigma depth noise of the model at depth z (metres), before quantisation.
double depthSigma(const CameraModel& model, double z_m);

}  // namespace pomona::sim
