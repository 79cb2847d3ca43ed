#include "pomona/depth_noise.hpp"

#include <cmath>
#include <utility>

#include "pomona/error.hpp"

namespace pomona {

std::string toString(DepthSensorKind k) {
  switch (k) {
    case DepthSensorKind::active_stereo: return "active_stereo";
    case DepthSensorKind::time_of_flight: return "time_of_flight";
    case DepthSensorKind::passive_stereo: return "passive_stereo";
  }
  return "?";
}

bool DepthNoise::IsValid(std::string* why) const {
  const std::pair<const char*, double> terms[] = {{"sigma0_m", sigma0_m}, {"per_m", per_m}, {"per_m2", per_m2}};
  for (const auto& [name, v] : terms) {
    const bool first = std::string(name) == "sigma0_m";  // the constant term must be positive
    if (std::isfinite(v) && v >= 0 && v < 1 && !(first && v == 0)) continue;
    if (why)
      *why = std::string("depth_noise.") + name + ": must be in " + (first ? "(0, 1)" : "[0, 1)") + " metres, got " +
             std::to_string(v);
    return false;
  }
  return true;
}

const std::vector<SensorPreset>& sensorPresets() {
  // Stereo: Intel's RMS formula sigma = z^2 * subpixel / (f * B) at the depth stream's focal
  // length, plus a floor for the aligned-to-colour resampling. ToF: a floor plus a term linear
  // in z, from published characterisations (see docs/simulation.md).
  static const std::vector<SensorPreset> presets = {
      {"realsense-d415",
       DepthSensorKind::active_stereo,
       {0.001, 0.0, 0.0025},
       "Intel D400 datasheet RMS formula, B = 55 mm, subpixel 0.08 px, f ~ 615 px (640x480)"},
      {"realsense-d435",
       DepthSensorKind::active_stereo,
       {0.001, 0.0, 0.0035},
       "Intel D400 datasheet RMS formula, B = 50 mm, subpixel 0.08 px, f ~ 430 px (wider field)"},
      {"azure-kinect",
       DepthSensorKind::time_of_flight,
       {0.0008, 0.0012, 0.0},
       "Toelgyessy et al. 2021 (Sensors 21:413): random error 1-2 mm at 1 m; plus spatially correlated error"},
      {"realsense-l515",
       DepthSensorKind::time_of_flight,
       {0.0007, 0.0008, 0.0},
       "Intel L515 datasheet: < 1 mm random error at 1 m (indoor)"},
      {"zed2",
       DepthSensorKind::passive_stereo,
       {0.001, 0.0, 0.0055},
       "stereo RMS formula, B = 120 mm, disparity noise 0.35 px, f ~ 528 px (HD720)"},
  };
  return presets;
}

std::optional<SensorPreset> findSensorPreset(const std::string& name) {
  for (const auto& p : sensorPresets())
    if (p.name == name) return p;
  if (name == "zed2-vga") {  // the ZED 2's VGA mode: half the focal length, twice the z^2 term
    SensorPreset p = *findSensorPreset("zed2");
    p.name = name;
    p.noise.per_m2 *= 2;
    return p;
  }
  return std::nullopt;
}

std::string sensorPresetNames() {
  std::string s;
  for (const auto& p : sensorPresets()) s += (s.empty() ? "" : ", ") + p.name;
  return s;
}

SensorPreset sensorPreset(const std::string& name) {
  if (auto p = findSensorPreset(name)) return *p;
  throw Error("unknown sensor '" + name + "' (known: " + sensorPresetNames() + ")");
}

}  // namespace pomona
