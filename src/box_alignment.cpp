#include "pomona/box_alignment.hpp"

#include <algorithm>
#include <cmath>

#include "pomona/geometry.hpp"
#include "util/robust_stats.hpp"

namespace pomona {

Box BoxAlignment::apply(const Box& b) const {
  const Eigen::Vector2d c = b.center() + offset_px;
  const double hw = b.width() / (2 * width_ratio), hh = b.height() / (2 * height_ratio);
  return {c.x() - hw, c.y() - hh, c.x() + hw, c.y() + hh};
}

BoxAlignment BoxAlignment::limitedTo(const BoxAlignmentOptions& o, const Intrinsics& K) const {
  // Frame after frame the estimates compose; they stay within what one estimate may say.
  BoxAlignment a = *this;
  const double max_offset = o.max_offset_fraction * K.width;
  if (a.offset_px.norm() > max_offset) a.offset_px *= max_offset / a.offset_px.norm();
  a.width_ratio = std::clamp(a.width_ratio, 1.0, o.max_size_ratio);
  a.height_ratio = std::clamp(a.height_ratio, 1.0, o.max_size_ratio);
  return a;
}

BoxAlignment BoxAlignment::followedBy(const BoxAlignment& then) const {
  BoxAlignment a;
  a.offset_px = offset_px + then.offset_px;
  a.width_ratio = width_ratio * then.width_ratio;
  a.height_ratio = height_ratio * then.height_ratio;
  a.n_fits = then.n_fits;
  return a;
}

bool BoxAlignmentOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (min_fits < 1) return fail("min_fits must be >= 1");
  if (!(min_size_ratio > 0 && max_size_ratio > min_size_ratio && max_size_ratio < 3))
    return fail("size ratios must satisfy 0 < min < max < 3");
  if (!(max_offset_fraction > 0 && max_offset_fraction < 0.5)) return fail("max_offset_fraction must be in (0, 0.5)");
  if (!(min_offset_px >= 0 && min_ratio_change >= 0)) return fail("realignment thresholds must be >= 0");
  if (!(significance >= 0)) return fail("significance must be >= 0");
  if (!(min_colour_cover > 0 && min_colour_cover <= 1)) return fail("min_colour_cover must be in (0, 1]");
  return true;
}

Box fruitImageBox(const Intrinsics& K, const Fruit& f) {
  if (!f.center_m) return {};
  const Box round = projectedBox(K, {*f.center_m, f.radius_m});
  if (f.polar_ratio == 1.0) return round;
  const Eigen::Vector2d half = spheroidHalfExtentsXY(f.radius_m, f.polar_ratio, f.polar_axis);
  const Box across_x = projectedBox(K, {*f.center_m, half.x()});
  const Box across_y = projectedBox(K, {*f.center_m, half.y()});
  return {across_x.x0, across_y.y0, across_x.x1, across_y.y1};
}

std::optional<Sphere> depthSphere(const Fruit& f) {
  if (!f.center_m || !(f.radius_m > 0)) return std::nullopt;
  const Sphere fused{*f.center_m, f.radius_m};
  return f.depth_radius_m > 0 ? withFrontKept(fused, f.depth_radius_m) : fused;
}

BoxAlignment estimateBoxAlignment(const std::vector<Fruit>& fruits, const Intrinsics& K, const BoxAlignment& applied,
                                  const BoxAlignmentOptions& o) {
  BoxAlignment est;
  if (!o.enabled) return est;
  std::vector<double> dx, dy, rw, rh;
  for (const Fruit& f : fruits) {
    if (f.status != FruitStatus::ok || !f.center_m) continue;
    // The depth's own sphere (LocalizeOptions::fuse_box_radius moved it towards the box, the size
    // prior towards the frame's other fruit; only ever a sphere): the box's reading must not
    // vouch for itself.
    const bool moved = (f.box_radius_sigma_m > 0 || f.size_prior_sigma_m > 0) && f.depth_radius_m > 0;
    const std::optional<Sphere> own = moved ? depthSphere(f) : std::nullopt;
    const Box img = own ? projectedBox(K, *own) : fruitImageBox(K, f);
    const Box box = applied.apply(f.detection.box_px);
    if (!(img.area() > 0 && box.area() > 0)) continue;
    // Boxes touching the image border are cut short by it.
    if (box.x0 <= 1 || box.y0 <= 1 || box.x1 >= K.width - 2 || box.y1 >= K.height - 2) continue;
    const double w = box.width() / img.width(), h = box.height() / img.height();
    if (w < o.min_size_ratio || w > o.max_size_ratio || h < o.min_size_ratio || h > o.max_size_ratio) continue;
    const Eigen::Vector2d d = img.center() - box.center();
    dx.push_back(d.x()), dy.push_back(d.y()), rw.push_back(w), rh.push_back(h);
  }
  if (static_cast<int>(dx.size()) < o.min_fits) return est;
  // Each component only where it stands out of its own scatter (occlusion and fit error move
  // single fits): |median| > significance * its standard error, 1.253 * 1.4826 MAD / sqrt(n).
  auto significant = [&](const std::vector<double>& v, double null_value) {
    const double m = util::median(v);
    return std::abs(m - null_value) > o.significance * util::medianStandardError(v, m) ? m : null_value;
  };
  est.offset_px = {significant(dx, 0.0), significant(dy, 0.0)};
  if (est.offset_px.norm() > o.max_offset_fraction * K.width) return BoxAlignment{};
  // Boxes are only ever shrunk to the fruit (the composed ratio stays >= 1): the lift already
  // reaches past a tight box, and a ratio under 1 is as likely the fits' as the boxes' (a
  // sphere grown into the canopy looks like a tight box, and growing the boxes would feed it
  // more canopy).
  est.width_ratio = std::max(1.0 / applied.width_ratio, significant(rw, 1.0));
  est.height_ratio = std::max(1.0 / applied.height_ratio, significant(rh, 1.0));
  est.n_fits = static_cast<int>(dx.size());
  return est;
}

bool worthRealigning(const BoxAlignment& r, const BoxAlignmentOptions& o) {
  return r.n_fits > 0 && (r.offset_px.norm() > o.min_offset_px || std::abs(r.width_ratio - 1) > o.min_ratio_change ||
                          std::abs(r.height_ratio - 1) > o.min_ratio_change);
}

}  // namespace pomona
