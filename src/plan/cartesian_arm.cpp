#include "pomona/plan/cartesian_arm.hpp"

#include <cmath>
#include <cstdio>

#include "pomona/error.hpp"

namespace pomona::plan {

namespace {

std::string mm(double m) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f mm", m * 1000);
  return b;
}

}  // namespace

bool AxisModel::IsValid(std::string* why) const {
  auto fail = [&](const std::string& w) {
    if (why) *why = "axis " + name + ": " + w;
    return false;
  };
  if (!(std::isfinite(steps_per_m) && steps_per_m != 0)) return fail("steps_per_m must be finite and non-zero");
  if (!std::isfinite(offset_steps)) return fail("offset_steps must be finite");
  if (!(std::isfinite(min_m) && std::isfinite(max_m) && min_m < max_m)) return fail("need min_m < max_m (metres)");
  if (std::abs(steps(min_m)) > 1e15 || std::abs(steps(max_m)) > 1e15)
    return fail("steps over the workspace exceed 1e15");
  return true;
}

AxisModel fitAxisModel(const std::string& name, const std::vector<AxisSample>& s, double min_m, double max_m) {
  AxisModel m;
  m.name = name;
  const std::string where = "axis " + name + ": ";
  if (s.size() < 2) throw Error(where + std::to_string(s.size()) + " (position, steps) pairs; at least 2 are needed");
  double mean_p = 0, mean_s = 0;
  for (const AxisSample& a : s) {
    if (!std::isfinite(a.position_m) || !std::isfinite(a.steps))
      throw Error(where + "pair" + (a.line ? " on line " + std::to_string(a.line) : std::string()) + " is not finite");
    mean_p += a.position_m / static_cast<double>(s.size());
    mean_s += a.steps / static_cast<double>(s.size());
  }
  double spp = 0, sps = 0;
  double lo = s[0].position_m, hi = s[0].position_m;
  for (const AxisSample& a : s) {
    spp += (a.position_m - mean_p) * (a.position_m - mean_p);
    sps += (a.position_m - mean_p) * (a.steps - mean_s);
    lo = std::min(lo, a.position_m), hi = std::max(hi, a.position_m);
  }
  if (hi - lo < 1e-4)
    throw Error(where + "every pair is at the same position (" + mm(lo) + "): measure at least two positions");
  m.steps_per_m = sps / spp;
  m.offset_steps = mean_s - m.steps_per_m * mean_p;
  if (!(std::abs(m.steps_per_m) > 0)) throw Error(where + "the steps do not change with position (steps_per_m = 0)");
  double ss = 0;
  for (const AxisSample& a : s) {
    const double r = a.steps - m.steps(a.position_m);
    ss += r * r;
    m.max_residual_steps = std::max(m.max_residual_steps, std::abs(r));
  }
  m.n_samples = static_cast<int>(s.size());
  // Two parameters fitted: n - 2 degrees of freedom (0 for two pairs: an exact fit says nothing).
  m.rms_residual_steps = s.size() > 2 ? std::sqrt(ss / static_cast<double>(s.size() - 2)) : 0;
  if (min_m < max_m) {
    m.min_m = min_m, m.max_m = max_m;
  } else {
    m.min_m = lo, m.max_m = hi;
  }
  return m;
}

bool CartesianArm::reachable(const Eigen::Vector3d& p, std::string* why) const {
  for (int k = 0; k < 3; ++k) {
    const AxisModel& a = axes[static_cast<size_t>(k)];
    if (!std::isfinite(p[k])) {
      if (why) *why = "target " + a.name + " is not finite";
      return false;
    }
    if (p[k] < a.min_m || p[k] > a.max_m) {
      if (why)
        *why = "target " + a.name + " = " + mm(p[k]) + " is outside the arm's " + a.name + " range [" + mm(a.min_m) +
               ", " + mm(a.max_m) + "]";
      return false;
    }
  }
  return true;
}

std::array<long long, 3> CartesianArm::toSteps(const Eigen::Vector3d& p) const {
  std::string why;
  if (!IsValid(&why)) throw Error("arm model: " + why);
  if (!reachable(p, &why)) throw Error(why);
  std::array<long long, 3> out{};
  for (size_t k = 0; k < 3; ++k) out[k] = std::llround(axes[k].steps(p[static_cast<Eigen::Index>(k)]));
  return out;
}

bool CartesianArm::IsValid(std::string* why) const {
  for (const AxisModel& a : axes)
    if (!a.IsValid(why)) return false;
  return true;
}

}  // namespace pomona::plan
