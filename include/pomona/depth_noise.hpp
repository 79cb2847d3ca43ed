#pragma once
// Depth noise of an RGB-D sensor: the one model that lift, fit, the free-space check and the
// obstacle map share. sigma(z) = sigma0_m + per_m * z + per_m2 * z^2 (1 sigma, metres, z in
// metres along the optical axis):
//   - stereo (active or passive) grows with z^2: sigma = z^2 * subpixel / (f * B);
//   - time of flight grows about linearly with z (phase noise, falling return signal).
// Presets per sensor are listed in sensorPresets(); their sources are in docs/simulation.md.
#include <optional>
#include <string>
#include <vector>

namespace pomona {

enum class DepthSensorKind { active_stereo, time_of_flight, passive_stereo };
std::string toString(DepthSensorKind k);

struct DepthNoise {
  double sigma0_m = 0.001;  // RealSense D415 defaults (active stereo)
  double per_m = 0.0;
  double per_m2 = 0.0025;
  double sigma(double z_m) const { return sigma0_m + per_m * z_m + per_m2 * z_m * z_m; }
  DepthNoise scaled(double s) const { return {sigma0_m * s, per_m * s, per_m2 * s}; }
  // sigma0 > 0, the others >= 0, all finite and below 1 m; why names the term
  // ("depth_noise.sigma0_m: must be in (0, 1) metres, got ...").
  bool IsValid(std::string* why = nullptr) const;
};

struct SensorPreset {
  std::string name;  // e.g. "azure-kinect"
  DepthSensorKind kind = DepthSensorKind::active_stereo;
  DepthNoise noise;
  std::string source;  // where the numbers come from (datasheet, paper, measurement)
};

// realsense-d415 (the default), realsense-d435, azure-kinect, realsense-l515, zed2.
const std::vector<SensorPreset>& sensorPresets();
std::optional<SensorPreset> findSensorPreset(const std::string& name);
// Throws pomona::Error naming the known presets when name is not one of them.
SensorPreset sensorPreset(const std::string& name);
std::string sensorPresetNames();  // "a, b, c" for messages and --help

}  // namespace pomona
