#include "pomona/size_prior.hpp"

#include <algorithm>
#include <cmath>

#include "pomona/geometry.hpp"
#include "util/robust_stats.hpp"

namespace pomona {

namespace {

bool fitted(const Fruit& f) {
  return f.status == FruitStatus::ok && f.center_m && std::isfinite(f.radius_m) && f.radius_m > 0;
}

bool sized(const Fruit& f) { return fitted(f) && f.box_radius_sigma_m > 0 && f.depth_radius_m > 0; }

// The variance of the fruit's own readings of its radius (Fruit::radius_reading_sigma_m); 0 =
// unknown.
double ownVariance(const Fruit& f) {
  const double v = f.radius_reading_sigma_m * f.radius_reading_sigma_m;
  return v > 0 && std::isfinite(v) ? v : 0;
}

// The depth's variance of a sized fruit, from its combined one: 1 / own = 1 / depth + 1 / box.
double depthVariance(const Fruit& f) {
  const double own = ownVariance(f), box = f.box_radius_sigma_m * f.box_radius_sigma_m;
  if (!(own > 0) || !(own < box)) return 0;
  return 1 / (1 / own - 1 / box);
}

}  // namespace

bool SizePriorOptions::IsValid(std::string* why) const {
  if (min_sized < 2) {
    if (why) *why = "size_prior.min_sized must be >= 2 (a spread needs two fruit), got " + std::to_string(min_sized);
    return false;
  }
  if (!(std::isfinite(min_spread_fraction) && min_spread_fraction > 0 && min_spread_fraction < 1)) {
    if (why) *why = "size_prior.min_spread_fraction must be in (0, 1), got " + std::to_string(min_spread_fraction);
    return false;
  }
  if (!(std::isfinite(max_move_sigmas) && max_move_sigmas >= 0)) {
    if (why) *why = "size_prior.max_move_sigmas must be >= 0 (0 = no limit), got " + std::to_string(max_move_sigmas);
    return false;
  }
  if (!(std::isfinite(min_reading_scale) && min_reading_scale > 0 && min_reading_scale <= 1)) {
    if (why) *why = "size_prior.min_reading_scale must be in (0, 1], got " + std::to_string(min_reading_scale);
    return false;
  }
  return true;
}

double readingScale(const std::vector<Fruit>& fruits, const SizePriorOptions& o) {
  // Where the depth and the box both read a fruit's radius, their difference over its claimed
  // sigma is a standard normal when the sigmas are right; the median of its square, 0.4549 then,
  // says how far off they are in this frame.
  std::vector<double> z2;
  for (const Fruit& f : fruits) {
    if (!sized(f)) continue;
    const double v = depthVariance(f) + f.box_radius_sigma_m * f.box_radius_sigma_m;
    if (!(v > 0) || !std::isfinite(v)) continue;
    const double d = f.depth_radius_m - f.box_radius_m;
    z2.push_back(d * d / v);
  }
  if (static_cast<int>(z2.size()) < o.min_sized) return 1;
  const double s2 = util::median(z2) / 0.4549;
  return std::sqrt(
      std::clamp(s2, o.min_reading_scale * o.min_reading_scale, 1.0 / (o.min_reading_scale * o.min_reading_scale)));
}

std::vector<SizePrior> frameSizePriors(const std::vector<Fruit>& fruits, const SizePriorOptions& o) {
  std::vector<SizePrior> out(fruits.size());
  // Sums over the sized fruit, about the first one's radius (no cancellation in the variance).
  double ref = 0, s1 = 0, s2 = 0;
  int n = 0;
  for (const Fruit& f : fruits) {
    if (!sized(f)) continue;
    if (n == 0) ref = f.radius_m;
    const double d = f.radius_m - ref;
    s1 += d, s2 += d * d, ++n;
  }
  for (size_t i = 0; i < fruits.size(); ++i) {
    const Fruit& f = fruits[i];
    if (!fitted(f)) continue;
    double t1 = s1, t2 = s2;
    int m = n;
    if (sized(f)) {  // leave the fruit itself out: it must not vouch for its own size
      const double d = f.radius_m - ref;
      t1 -= d, t2 -= d * d, --m;
    }
    if (m < o.min_sized) continue;
    const double mean = t1 / m;
    const double var = std::max(0.0, t2 / m - mean * mean);
    SizePrior& p = out[i];
    p.radius_m = ref + mean;
    p.sigma_m = std::max(std::sqrt(var), o.min_spread_fraction * p.radius_m);
    p.n_sized = m;
  }
  return out;
}

void applyFrameSizePrior(std::vector<Fruit>* fruits, const SizePriorOptions& o) {
  if (!o.enabled || !fruits) return;
  const std::vector<SizePrior> priors = frameSizePriors(*fruits, o);
  const double scale = readingScale(*fruits, o);  // one for the frame, read before any fruit moves
  for (size_t i = 0; i < fruits->size(); ++i) {
    Fruit& f = (*fruits)[i];
    const SizePrior& p = priors[i];
    const double own_var = ownVariance(f) * scale * scale;
    if (!(p.sigma_m > 0) || !(own_var > 0)) continue;
    const double wf = 1 / own_var, wp = 1 / (p.sigma_m * p.sigma_m);
    double r = (wf * f.radius_m + wp * p.radius_m) / (wf + wp);
    if (o.max_move_sigmas > 0) {
      const double most = o.max_move_sigmas * std::sqrt(own_var);
      r = std::clamp(r, f.radius_m - most, f.radius_m + most);
    }
    // The front stays where the depth read it: the centre moves along its ray by the change.
    // Its sigmas stay the fit's (with the move added to them, 3-sigma coverage was the same
    // within a point at 0.4-1.6 m with every artefact of the simulator: docs/benchmarks.md).
    f.center_m = withFrontKept({*f.center_m, f.radius_m}, r).center;
    f.measured_radius_m = f.radius_m;
    f.measured_radius_sigma_m = f.radius_sigma_m;
    f.radius_m = r;
    // The fruit's sigma with its own readings' part (unscaled) combined with the prior; the
    // rest (the flattening's) stays.
    const double own = ownVariance(f), rest = std::max(0.0, f.radius_sigma_m * f.radius_sigma_m - own);
    f.radius_sigma_m = std::sqrt(1 / (1 / own + wp) + rest);
    f.size_prior_m = p.radius_m;
    f.size_prior_sigma_m = p.sigma_m;
  }
}

}  // namespace pomona
