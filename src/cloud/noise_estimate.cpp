#include "pomona/cloud/noise_estimate.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

#include "pomona/error.hpp"

namespace pomona::cloud {

bool NoiseEstimateOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (!(correlation_allowance >= 1)) return fail("correlation_allowance must be >= 1");
  if (!(min_scale > 0 && min_scale <= 1)) return fail("min_scale must be in (0, 1]");
  if (min_samples < 10 || max_samples < min_samples) return fail("need 10 <= min_samples <= max_samples");
  if (!(max_step_m > 0)) return fail("max_step_m must be positive");
  return true;
}

std::string NoiseEstimate::summary() const {
  char buf[200];
  if (!estimated) {
    std::snprintf(buf, sizeof buf, "depth noise not estimated (%d smooth samples); model kept", samples);
  } else {
    std::snprintf(buf, sizeof buf,
                  "depth noise from the frame: high-pass %.2f x model over %d samples (depth step %.2f mm); model "
                  "scaled by %.2f (sigma at 1 m %.2f mm)",
                  ratio_hp, samples, 1e3 * quantum_m, scale, 1e3 * noise.sigma(1.0));
  }
  return buf;
}

NoiseEstimate estimateDepthNoise(const OrganizedCloud& cloud, const DepthNoise& model, const NoiseEstimateOptions& o) {
  std::string why;
  if (!o.IsValid(&why)) throw Error("noise estimate options: " + why);
  if (!model.IsValid(&why)) throw Error(why);
  NoiseEstimate est;
  est.noise = model;
  if (cloud.width < 3 || cloud.height < 3) return est;
  const double cells = double(cloud.width - 2) * (cloud.height - 2);
  // At most max_samples pixels: the grid step rounds up (a 640x480 frame: every third pixel).
  const int step = std::max(1, static_cast<int>(std::ceil(std::sqrt(cells / o.max_samples))));
  std::vector<double> ratio;  // |second difference| / (sqrt(6) sigma_model(z))
  ratio.reserve(2 * static_cast<size_t>((cloud.width - 3) / step + 1) *
                static_cast<size_t>((cloud.height - 3) / step + 1));
  auto z = [&](int x, int y) {
    return cloud.valid(cloud.index(x, y)) ? double(cloud.xyz[cloud.index(x, y)].z()) : 0.0;
  };
  // The depth's own step (1 mm in a 16-bit depth image; a float cloud's is far finer): the
  // smallest non-zero difference between neighbours seen. depths: the samples' centre depths.
  double quantum = std::numeric_limits<double>::infinity();
  std::vector<double> depths;
  depths.reserve(ratio.capacity());
  auto take = [&](double a, double b, double c) {
    if (a <= 0 || b <= 0 || c <= 0) return;
    if (std::abs(a - b) > o.max_step_m || std::abs(c - b) > o.max_step_m) return;
    for (const double step : {std::abs(a - b), std::abs(c - b)})
      if (step > 0) quantum = std::min(quantum, step);
    ratio.push_back(std::abs(a - 2 * b + c) / (std::sqrt(6.0) * model.sigma(b)));
    depths.push_back(b);
  };
  for (int y = 1; y + 1 < cloud.height; y += step)
    for (int x = 1; x + 1 < cloud.width; x += step) {
      const double c = z(x, y);
      if (c <= 0) continue;
      take(z(x - 1, y), c, z(x + 1, y));
      take(z(x, y - 1), c, z(x, y + 1));
    }
  est.samples = static_cast<int>(ratio.size());
  if (est.samples < o.min_samples) return est;
  // Median |d| of a normal variable is 0.6745 sigma: robust to edges and mixed pixels.
  std::nth_element(ratio.begin(), ratio.begin() + ratio.size() / 2, ratio.end());
  est.ratio_hp = ratio[ratio.size() / 2] / 0.6745;
  // Smooth depth rounded to its step leaves most second differences exactly 0, and the median
  // then reads no noise at all; but a depth rounded to a step q is off by q / sqrt(12) rms
  // however smooth the surface, so the estimate stays above that (at the samples' median depth).
  if (std::isfinite(quantum)) {
    std::nth_element(depths.begin(), depths.begin() + depths.size() / 2, depths.end());
    est.quantum_m = quantum;
    est.ratio_hp = std::max(est.ratio_hp, quantum / std::sqrt(12.0) / model.sigma(depths[depths.size() / 2]));
  }
  est.estimated = true;
  est.scale = std::clamp(o.correlation_allowance * est.ratio_hp, o.min_scale, 1.0);
  est.noise = model.scaled(est.scale);
  return est;
}

}  // namespace pomona::cloud
