#pragma once
// Files of the Cartesian arm adapter (plan/cartesian_arm.hpp):
//   pairs CSV, measured at install time: header axis,position_mm,steps; one row per
//     measurement (axis x, y or z; the position in millimetres along the base axis, as a ruler
//     or the arm's own encoder reads it; the steps commanded);
//   the fitted model YAML (calib/arm_axes.yaml): per axis steps_per_m, offset_steps, the
//     workspace min_m max_m, and the fit's residuals.
#include <array>
#include <string>
#include <vector>

#include "pomona/plan/cartesian_arm.hpp"

namespace pomona::io {

// Samples per axis (x, y, z), positions converted to metres. Throws pomona::Error naming the
// file and line: wrong header, an unknown axis, a field that is not a number.
std::array<std::vector<plan::AxisSample>, 3> readAxisPairsCsv(const std::string& path);

plan::CartesianArm readCartesianArmYaml(const std::string& path);
void writeCartesianArmYaml(const std::string& path, const plan::CartesianArm& arm);  // atomically

}  // namespace pomona::io
