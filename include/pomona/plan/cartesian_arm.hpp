#pragma once
// Arm output for a Cartesian (gantry) arm driven by stepper motors, as paper s001's
// (Andriyanov 2023: "the number of steps ... calculated using regression models along the
// axes"): each base-frame axis maps metres to motor steps by its own linear model
//   steps = steps_per_m * position_m + offset_steps,
// fitted by least squares to measured (position, steps) pairs (io/arm_io.hpp reads them), with
// the residuals reported. Targets outside the configured workspace are refused, naming the axis.
#include <array>
#include <string>
#include <vector>

#include "pomona/types.hpp"

namespace pomona::plan {

struct AxisSample {
  double position_m = 0;  // measured position along the axis (base frame)
  double steps = 0;       // motor steps commanded to reach it
  int line = 0;           // in the pairs file, for messages (0 = none)
};

struct AxisModel {
  std::string name;  // "x", "y" or "z"
  double steps_per_m = 0;
  double offset_steps = 0;
  double min_m = 0, max_m = 0;  // workspace along this axis
  // The fit, as measured on its samples.
  int n_samples = 0;
  double rms_residual_steps = 0;
  double max_residual_steps = 0;
  double steps(double position_m) const { return steps_per_m * position_m + offset_steps; }
  double rmsResidualM() const { return steps_per_m != 0 ? rms_residual_steps / std::abs(steps_per_m) : 0; }
  bool IsValid(std::string* why) const;
};

// Least squares over the samples: at least 2 distinct positions (3 for a residual to mean
// anything). The workspace is the measured range unless min_m < max_m are given (a model is
// only trusted where it was measured). Throws pomona::Error naming the axis.
AxisModel fitAxisModel(const std::string& name, const std::vector<AxisSample>& samples, double min_m = 0,
                       double max_m = 0);

struct CartesianArm {
  std::array<AxisModel, 3> axes;  // base x, y, z
  // Motor steps (rounded) for a base-frame target. Throws pomona::Error when the target is not
  // finite or is outside an axis's [min_m, max_m], naming the axis, the value and the range.
  std::array<long long, 3> toSteps(const Eigen::Vector3d& p_base_m) const;
  bool reachable(const Eigen::Vector3d& p_base_m, std::string* why = nullptr) const;
  bool IsValid(std::string* why) const;
};

}  // namespace pomona::plan
