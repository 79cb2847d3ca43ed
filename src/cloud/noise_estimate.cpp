#include "pomona/cloud/noise_estimate.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

#include "pomona/error.hpp"
#include "util/robust_stats.hpp"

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
  const size_t capacity =
      2 * static_cast<size_t>((cloud.width - 3) / step + 1) * static_cast<size_t>((cloud.height - 3) / step + 1);
  // 0 where the pixel has no depth (OrganizedCloud::valid: finite and positive; NaN fails both
  // comparisons), written as a select rather than a branch.
  const float kInfF = std::numeric_limits<float>::infinity();
  auto z = [&](int x, int y) {
    const float v = cloud.xyz[cloud.index(x, y)].z();
    return ((v > 0) & (v < kInfF)) ? double(v) : 0.0;
  };
  // The depth's own step (1 mm in a 16-bit depth image; a float cloud's is far finer): the
  // smallest non-zero difference between neighbours seen. second: each sample's |second
  // difference|; depths: its centre depth. Written into place, not pushed: the pass runs over
  // every third pixel of the frame.
  const double inf = std::numeric_limits<double>::infinity();
  double quantum = inf;
  std::vector<double> second(capacity), depths(capacity);
  double* const second_out = second.data();
  double* const depth_out = depths.data();
  size_t n = 0;
  const double max_step = o.max_step_m;
  // Without branches: every triple is computed and written, and the output moves on only for
  // the usable ones (valid, no edge). Whether a pixel has depth is close to a coin toss in
  // foliage, and the branches' mispredictions were most of the pass's cost.
  for (int y = 1; y + 1 < cloud.height; y += step) {
    double q = inf;
    for (int x = 1; x + 1 < cloud.width; x += step) {
      const double c = z(x, y);
      const double ends[2][2] = {{z(x - 1, y), z(x + 1, y)}, {z(x, y - 1), z(x, y + 1)}};
      for (const auto& e : ends) {
        const double a = e[0], b = e[1];
        const double ac = std::abs(a - c), bc = std::abs(b - c);
        const bool usable = (a > 0) & (b > 0) & (c > 0) & (ac <= max_step) & (bc <= max_step);
        const double smallest = std::min(ac > 0 ? ac : inf, bc > 0 ? bc : inf);
        q = std::min(q, usable ? smallest : inf);
        second_out[n] = std::abs(a - 2 * c + b);
        depth_out[n] = c;
        n += usable;
      }
    }
    quantum = std::min(quantum, q);
  }
  depths.resize(n);
  // |second difference| / (sqrt(6) sigma_model(z)), in a loop of its own (vectorised divisions).
  std::vector<double> ratio(n);
  for (size_t k = 0; k < n; ++k) ratio[k] = second[k] / (std::sqrt(6.0) * model.sigma(depths[k]));
  est.samples = static_cast<int>(ratio.size());
  if (est.samples < o.min_samples) return est;
  // Median |d| of a normal variable is 0.6745 sigma: robust to edges and mixed pixels.
  est.ratio_hp = util::orderStatistic(ratio, ratio.size() / 2) / 0.6745;
  // Smooth depth rounded to its step leaves most second differences exactly 0, and the median
  // then reads no noise at all; but a depth rounded to a step q is off by q / sqrt(12) rms
  // however smooth the surface, so the estimate stays above that (at the samples' median depth).
  if (std::isfinite(quantum)) {
    est.quantum_m = quantum;
    const double median_depth = util::orderStatistic(depths, depths.size() / 2);
    est.ratio_hp = std::max(est.ratio_hp, quantum / std::sqrt(12.0) / model.sigma(median_depth));
  }
  est.estimated = true;
  est.scale = std::clamp(o.correlation_allowance * est.ratio_hp, o.min_scale, 1.0);
  est.noise = model.scaled(est.scale);
  return est;
}

}  // namespace pomona::cloud
