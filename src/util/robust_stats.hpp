#pragma once
// The median of a sample and its standard error from the sample's own spread: the per-frame
// estimates (box alignment, box sizes from colour) keep a median only where it stands out of
// the scatter of what it was read from.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

namespace pomona::util {

// v non-empty (the callers count their samples first).
inline double median(std::vector<double> v) {
  const size_t m = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(m), v.end());
  const double hi = v[m];
  if (v.size() % 2) return hi;
  return (hi + *std::max_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(m))) / 2;
}

// 1.253 * 1.4826 MAD / sqrt(n): a normal sample's median standard error, its sigma from the MAD.
inline double medianStandardError(const std::vector<double>& v, double m) {
  std::vector<double> dev(v.size());
  for (size_t i = 0; i < v.size(); ++i) dev[i] = std::abs(v[i] - m);
  return 1.253 * 1.4826 * median(dev) / std::sqrt(static_cast<double>(v.size()));
}

}  // namespace pomona::util
