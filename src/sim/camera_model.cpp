#include "pomona/sim/camera_model.hpp"

#include <cmath>

#include "pomona/error.hpp"

namespace pomona::sim {
namespace {

Intrinsics pinhole(int w, int h, double fx, double fy, double cx, double cy) {
  Intrinsics K;
  K.width = w, K.height = h, K.fx = fx, K.fy = fy, K.cx = cx, K.cy = cy;
  return K;
}

}  // namespace

CameraModel cameraModel(const std::string& name) {
  CameraModel m;
  m.name = name;
  if (name == "realsense-d415") {
    // Colour stream 640x480 with depth aligned to it; Intel's depth RMS formula
    // sigma = z^2 * subpixel / (f * B) with B = 55 mm and subpixel ~0.08 px.
    m.sensor = DepthSensor::active_stereo;
    m.intrinsics = pinhole(640, 480, 615.4, 615.7, 321.2, 238.6);
    m.min_range_m = 0.3, m.max_range_m = 10.0;
    m.baseline_m = 0.055, m.subpixel_sigma_px = 0.08, m.disparity_step_px = 0;
    m.correlated_fraction = 0.5, m.occlusion_shadow = true, m.dropout_prob = 0.005;
  } else if (name == "azure-kinect") {
    // Colour 1280x720 with depth transformed to it (WFOV 2x2 binned mode: 0.25-2.88 m).
    // Random error ~1-2 mm at 1 m; mixed ("flying") pixels at depth discontinuities.
    m.sensor = DepthSensor::time_of_flight;
    m.intrinsics = pinhole(1280, 720, 607.6, 607.5, 638.9, 367.2);
    m.min_range_m = 0.25, m.max_range_m = 2.88;
    m.tof_sigma0_m = 0.0008, m.tof_sigma_per_m = 0.0012, m.flying_pixel_prob = 0.5;
    m.correlated_fraction = 0.2, m.occlusion_shadow = false, m.dropout_prob = 0.01;
  } else if (name == "zed2") {
    // HD720, passive stereo, B = 120 mm; disparity noise ~0.35 px, sub-pixel disparity
    // quantised to 1/8 px; no projector, so the background seen by one lens only is lost.
    m.sensor = DepthSensor::passive_stereo;
    m.intrinsics = pinhole(1280, 720, 528.4, 528.4, 639.8, 357.1);
    m.min_range_m = 0.3, m.max_range_m = 20.0;
    m.baseline_m = 0.12, m.subpixel_sigma_px = 0.35, m.disparity_step_px = 0.125;
    m.correlated_fraction = 0.6, m.occlusion_shadow = true, m.dropout_prob = 0.003;
  } else if (name == "zed2-vga") {
    // The same sensor in its VGA mode (672x376): a quarter of the pixels, for small samples.
    m = cameraModel("zed2");
    m.name = name;
    m.intrinsics = pinhole(672, 376, 264.2, 264.2, 335.9, 186.6);
  } else {
    std::string known;
    for (const auto& n : cameraModelNames()) known += (known.empty() ? "" : ", ") + n;
    throw Error("unknown camera model '" + name + "' (known: " + known + ")");
  }
  return m;
}

std::vector<std::string> cameraModelNames() { return {"realsense-d415", "azure-kinect", "zed2", "zed2-vga"}; }

double depthSigma(const CameraModel& m, double z) {
  switch (m.sensor) {
    case DepthSensor::active_stereo:
    case DepthSensor::passive_stereo: return z * z * m.subpixel_sigma_px / (m.intrinsics.fx * m.baseline_m);
    case DepthSensor::time_of_flight: return m.tof_sigma0_m + m.tof_sigma_per_m * z;
  }
  return 0;
}

}  // namespace pomona::sim
