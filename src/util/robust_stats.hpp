#pragma once
// The median of a sample and its standard error from the sample's own spread: the per-frame
// estimates (box alignment, box sizes from colour) keep a median only where it stands out of
// the scatter of what it was read from.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <memory>
#include <vector>

namespace pomona::util {

// The k-th smallest of v (k < v.size(); no NaN): the value std::nth_element would put at k, v
// left as it is. For a large sample, one branch-free pass keeps only the values between two
// order statistics of a strided subsample that bracket k, and selects among those; where the
// bracket misses (it is a guess from the subsample) the whole sample is selected from, so the
// answer is always exact. std::nth_element alone mispredicts most comparisons: on a frame's
// 30,760 noise samples it took 0.24 ms, this 0.075 ms.
template <typename T>
T orderStatistic(const std::vector<T>& v, size_t k) {
  const size_t n = v.size();
  auto select = [](std::vector<T> w, size_t at) {
    std::nth_element(w.begin(), w.begin() + static_cast<std::ptrdiff_t>(at), w.end());
    return w[at];
  };
  constexpr size_t kSample = 512, kMinSize = 8192;
  if (n < kMinSize) return select(v, k);
  std::vector<T> sample(kSample);
  for (size_t i = 0; i < kSample; ++i) sample[i] = v[i * (n / kSample)];
  // k's place in the subsample, widened by about three of its standard errors (sqrt(kSample) / 2
  // at the median) on each side: the middle keeps about 13 % of the sample.
  const size_t at = k * kSample / n, margin = 34;
  const size_t lo_at = at > margin ? at - margin : 0, hi_at = std::min(kSample - 1, at + margin);
  std::nth_element(sample.begin(), sample.begin() + static_cast<std::ptrdiff_t>(hi_at), sample.end());
  const T hi = sample[hi_at];
  std::nth_element(sample.begin(), sample.begin() + static_cast<std::ptrdiff_t>(lo_at),
                   sample.begin() + static_cast<std::ptrdiff_t>(hi_at));
  const T lo = sample[lo_at];
  // Branch-free: every value is written at the middle's end, which moves on only for the kept ones.
  std::unique_ptr<T[]> kept(new T[n]);
  size_t below = 0, m = 0;
  const T* const data = v.data();
  for (size_t i = 0; i < n; ++i) {
    const T x = data[i];
    below += static_cast<size_t>(x < lo);
    kept[m] = x;
    m += static_cast<size_t>(!(x < lo) & !(hi < x));
  }
  std::vector<T> middle(kept.get(), kept.get() + m);
  if (k < below || k >= below + middle.size()) return select(v, k);
  const size_t in_middle = k - below;
  return select(std::move(middle), in_middle);
}

// v non-empty (the callers count their samples first).
inline double median(std::vector<double> v) {
  const size_t m = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(m), v.end());
  const double hi = v[m];
  if (v.size() % 2) return hi;
  return (hi + *std::max_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(m))) / 2;
}

// The median absolute deviation of v about m (its median; v non-empty).
inline double medianAbsoluteDeviation(const std::vector<double>& v, double m) {
  std::vector<double> dev(v.size());
  for (size_t i = 0; i < v.size(); ++i) dev[i] = std::abs(v[i] - m);
  return median(std::move(dev));
}

// 1.253 * 1.4826 MAD / sqrt(n): a normal sample's median standard error, its sigma from the MAD.
inline double medianStandardError(double mad, size_t n) {
  return 1.253 * 1.4826 * mad / std::sqrt(static_cast<double>(n));
}
inline double medianStandardError(const std::vector<double>& v, double m) {
  return medianStandardError(medianAbsoluteDeviation(v, m), v.size());
}

}  // namespace pomona::util
