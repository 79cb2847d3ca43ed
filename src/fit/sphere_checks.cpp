#include "pomona/fit/sphere_checks.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace pomona::fit {

bool VisibilityCheckOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  auto share = [](double v) { return v >= 0 && v <= 1; };
  if (!(inner_disc > 0 && inner_disc <= 1 && side_disc > 0 && side_disc <= 1))
    return fail("inner_disc and side_disc must be in (0, 1]");
  if (!(share(max_see_through) && share(max_outside_box) && share(side_min_hidden) && share(occluded_share) &&
        share(touch_occluded_share)))
    return fail(
        "max_see_through, max_outside_box, side_min_hidden, occluded_share and touch_occluded_share must be in 0..1");
  if (!(touch_span > 0 && touch_span <= 0.3)) return fail("touch_span must be in (0, 0.3] (the strip's half-length)");
  if (!(noise_sigmas > 0 && margin_m >= 0 && hidden_margin_m >= 0)) return fail("noise margins must be >= 0");
  if (!(box_grow >= 0 && side_allowance >= 0 && side_allowance_px >= 0)) return fail("box allowances must be >= 0");
  if (side_min_samples < 1 || max_samples < 100) return fail("side_min_samples >= 1 and max_samples >= 100");
  if (!(band_search_px >= 0 && band_search_px <= 100 && edge_strip_px >= 0 && edge_strip_px <= 100))
    return fail("band_search_px and edge_strip_px must be in 0..100 px");
  if (!(edge_sigma_fraction >= 0 && edge_sigma_px > 0)) return fail("edge_sigma_fraction >= 0 and edge_sigma_px > 0");
  if (!(edge_jump_m >= 0 && edge_jump_m < 1)) return fail("edge_jump_m must be in [0, 1) metres");
  return true;
}

bool SilhouetteConstraint::admits(const Sphere& s) const {
  const Box d = projectedBox(K, s);
  if (d.area() <= 0) return false;
  const double tx = tolerance_fraction * box_px.width() + tolerance_px;
  const double ty = tolerance_fraction * box_px.height() + tolerance_px;
  return box_px.x0 >= d.x0 - tx && box_px.x1 <= d.x1 + tx && box_px.y0 >= d.y0 - ty && box_px.y1 <= d.y1 + ty;
}

VisibilityCheck::VisibilityCheck(const OrganizedCloud& cloud, const Intrinsics& K, const Box& box, double nearest_z,
                                 double max_radius, const VisibilityCheckOptions& o)
    : cloud_(&cloud), o_(o) {
  box_.K = K;
  box_.box_px = box;
  // A plausible sphere centred in the box reaches at most its image radius (stretched off-axis) beyond it.
  const double grow = nearest_z > 0 ? 1.3 * std::max(K.fx, K.fy) * max_radius / nearest_z : 0.0;
  const int x0 = std::max(0, static_cast<int>(box.x0 - grow)),
            x1 = std::min(cloud.width, static_cast<int>(box.x1 + grow) + 1);
  const int y0 = std::max(0, static_cast<int>(box.y0 - grow)),
            y1 = std::min(cloud.height, static_cast<int>(box.y1 + grow) + 1);
  if (x1 <= x0 || y1 <= y0) return;
  const double area = double(x1 - x0) * (y1 - y0);
  const int step = std::max(1, static_cast<int>(std::ceil(std::sqrt(area / std::max(1, o.max_samples)))));
  step_px_ = step;
  grid_x0_ = x0, grid_y0_ = y0;
  cols_ = (x1 - x0 + step - 1) / step, rows_ = (y1 - y0 + step - 1) / step;
  z_.assign(static_cast<size_t>(cols_) * rows_, 0.0f);
  const bool distorted = K.hasDistortion();
  if (distorted) rays_.resize(z_.size());
  for (int c = 0; c < cols_; ++c) ray_x_.push_back((double(x0 + c * step) - K.cx) / K.fx);  // as K.ray computes it
  for (int r = 0; r < rows_; ++r) ray_y_.push_back((double(y0 + r * step) - K.cy) / K.fy);
  for (int r = 0; r < rows_; ++r)
    for (int c = 0; c < cols_; ++c) {
      const int x = x0 + c * step, y = y0 + r * step;
      const size_t i = cloud.index(x, y), cell = static_cast<size_t>(r) * cols_ + c;
      if (!cloud.valid(i)) continue;
      z_[cell] = cloud.xyz[i].z();
      if (distorted) rays_[cell] = K.ray({double(x), double(y)});
    }
  // The strips outside the box's sides, in grid cells: rows (or columns) along the middle 60 %
  // of the side, from the cell just outside it to edge_strip_px out.
  image_edge_sides_ = (box.x0 <= 1 ? 1u : 0u) | (box.y0 <= 1 ? 2u : 0u) | (box.x1 >= cloud.width - 1 ? 4u : 0u) |
                      (box.y1 >= cloud.height - 1 ? 8u : 0u);
  if (!(o.edge_strip_px > 0)) return;
  const int depth_cells = std::max(1, static_cast<int>(std::ceil(o.edge_strip_px / step)));
  auto col_of = [&](double px) { return static_cast<int>(std::floor((px - x0) / step)); };
  auto row_of = [&](double py) { return static_cast<int>(std::floor((py - y0) / step)); };
  const Eigen::Vector2d bc = box.center();
  const int r_lo = row_of(bc.y() - 0.3 * box.height()), r_hi = row_of(bc.y() + 0.3 * box.height());
  const int c_lo = col_of(bc.x() - 0.3 * box.width()), c_hi = col_of(bc.x() + 0.3 * box.width());
  const int left = col_of(box.x0) - 1, right = col_of(box.x1) + 1, top = row_of(box.y0) - 1,
            bottom = row_of(box.y1) + 1;
  auto take = [&](int side, int r, int c, int dr, int dc) {
    // Where along the side the sample lies, in shares of the side's length from its middle.
    const double along =
        side % 2 == 0 ? (y0 + r * step - bc.y()) / box.height() : (x0 + c * step - bc.x()) / box.width();
    for (int k = 0; k < depth_cells; ++k, r += dr, c += dc) {
      if (r < 0 || c < 0 || r >= rows_ || c >= cols_) return;
      const float z = z_[static_cast<size_t>(r) * cols_ + c];
      if (z > 0) {
        strip_z_[side].push_back(z);
        strip_along_[side].push_back(static_cast<float>(along));
        return;  // the first depth outwards: what borders the box there
      }
    }
  };
  for (int r = std::max(0, r_lo); r <= std::min(rows_ - 1, r_hi); ++r) take(0, r, left, 0, -1), take(2, r, right, 0, 1);
  for (int c = std::max(0, c_lo); c <= std::min(cols_ - 1, c_hi); ++c) take(1, top, c, -1, 0), take(3, bottom, c, 1, 0);
}

// In front of the fruit: nearer than its centre less half its radius, by noise_sigmas sigma(z)
// + hidden_margin_m. No depth at all beside a side: nothing near enough to hide the fruit there.
unsigned VisibilityCheck::unhiddenSides(const Sphere& at, double half_span, double occluded_share) const {
  if (!(o_.edge_strip_px > 0) || cols_ == 0 || rows_ == 0) return 0u;  // no term, or no grid to judge by
  unsigned sides = 0;
  const double front = at.center.z() - 0.5 * at.radius;
  for (int k = 0; k < 4; ++k) {
    int nearer = 0, n = 0;
    for (size_t i = 0; i < strip_z_[k].size(); ++i) {
      if (std::abs(strip_along_[k][i]) > half_span) continue;
      const float z = strip_z_[k][i];
      ++n;
      nearer += z < front - (o_.noise_sigmas * o_.depth_noise.sigma(z) + o_.hidden_margin_m);
    }
    if (n == 0 || nearer < occluded_share * n) sides |= 1u << k;
  }
  return sides & ~image_edge_sides_;
}

unsigned VisibilityCheck::outlineSides(const Sphere& at) const {
  return unhiddenSides(at, std::numeric_limits<double>::infinity(), o_.occluded_share);  // the whole strip
}

unsigned VisibilityCheck::touchSides(const Sphere& at) const {
  return unhiddenSides(at, o_.touch_span, o_.touch_occluded_share);
}

void VisibilityCheck::outlineResiduals(const Sphere& s, unsigned sides, double out[4]) const {
  out[0] = out[1] = out[2] = out[3] = 0;
  if (!sides) return;
  const Box d = projectedBox(box_.K, s);
  const Box& b = box_.box_px;
  if (!(d.area() > 0)) return;
  const double sx = o_.edge_sigma_fraction * b.width() + o_.edge_sigma_px;
  const double sy = o_.edge_sigma_fraction * b.height() + o_.edge_sigma_px;
  const double over[4] = {(b.x0 - d.x0) / sx, (b.y0 - d.y0) / sy, (d.x1 - b.x1) / sx, (d.y1 - b.y1) / sy};
  for (int k = 0; k < 4; ++k)
    if (sides & (1u << k)) out[k] = std::max(0.0, over[k]);
}

bool VisibilityCheck::onDepthEdge(int x, int y) const {
  // The pixel's own 4-neighbours at full resolution (the mixed ring is a pixel wide); one
  // without depth says nothing (sparse depth leaves most pixels next to one).
  const OrganizedCloud& cloud = *cloud_;
  if (x <= 0 || y <= 0 || x + 1 >= cloud.width || y + 1 >= cloud.height) return false;
  const size_t i = cloud.index(x, y), w = static_cast<size_t>(cloud.width);
  const float z = cloud.xyz[i].z();
  const double jump = o_.edge_jump_m + o_.noise_sigmas * o_.depth_noise.sigma(z);
  for (const size_t j : {i - 1, i + 1, i - w, i + w})
    if (cloud.valid(j) && std::abs(cloud.xyz[j].z() - z) > jump) return true;
  return false;
}

float VisibilityCheck::depthOutwards(int row, int col, int side, double band_px) const {
  static constexpr int kStep[4][2] = {{-1, 0}, {0, -1}, {1, 0}, {0, 1}};  // (col, row) away from the box per side
  const int cells = static_cast<int>(std::ceil(band_px / step_px_));
  for (int k = 1; k <= cells; ++k) {
    const int c = col + k * kStep[side][0], r = row + k * kStep[side][1];
    if (c < 0 || r < 0 || c >= cols_ || r >= rows_) break;
    const float z = z_[static_cast<size_t>(r) * cols_ + c];
    if (z > 0) return z;
  }
  return 0;
}

VisibilityCheck::Evidence VisibilityCheck::evidence(const Sphere& s, double band_search_px,
                                                    bool no_depth_is_open) const {
  Evidence ev;
  const double d2 = s.center.squaredNorm() - s.radius * s.radius;
  if (!(d2 > 0)) {
    ev.tested = ev.behind = 1;
    return ev;
  }
  // The sphere's image (an ellipse off-axis) approximated by the ellipse inscribed in its
  // exact bounding box, shrunk to inner_disc.
  const Box img = projectedBox(box_.K, s);
  if (img.area() <= 0) {
    ev.tested = ev.behind = 1;
    return ev;
  }
  const Eigen::Vector2d c = img.center();
  const double ax = o_.inner_disc * img.width() / 2, ay = o_.inner_disc * img.height() / 2;
  const double sx = o_.side_disc * img.width() / 2, sy = o_.side_disc * img.height() / 2;
  const Box& b = box_.box_px;
  const double gx = o_.box_grow * b.width(), gy = o_.box_grow * b.height();
  // The allowance never drops below the sample grid step, so a coarse grid cannot fake a side.
  const double ax_px = std::max(o_.side_allowance * b.width() + o_.side_allowance_px, step_px_);
  const double ay_px = std::max(o_.side_allowance * b.height() + o_.side_allowance_px, step_px_);
  // Only the grid rows the two discs cover are visited, and in each row only the columns
  // within the wider disc's chord, one cell beyond it on each side (the exact tests below
  // decide); bounds clamped in double before the casts, since a sphere near the camera plane
  // projects far outside the image.
  const double reach_y = std::max(ay, sy);
  const double r0d = std::max(0.0, std::floor((c.y() - reach_y - grid_y0_) / step_px_) - 1),
               r1d = std::min(rows_ - 1.0, std::ceil((c.y() + reach_y - grid_y0_) / step_px_) + 1);
  if (!(r0d <= r1d)) return ev;
  // Half the chord of an ellipse with semi-axis semi_x at a row t = dy / semi_y from its centre
  // (negative: the row misses it).
  auto chord = [](double semi_x, double t) { return t * t <= 1 ? semi_x * std::sqrt(1 - t * t) : -1.0; };
  const bool distorted = !rays_.empty();
  const bool look_past_no_depth = band_search_px > 0 || no_depth_is_open;
  for (int r = static_cast<int>(r0d); r <= static_cast<int>(r1d); ++r) {
    const double py = grid_y0_ + r * step_px_;
    const double vy = (py - c.y()) / sy, uy = (py - c.y()) / ay;  // the row's terms of both disc tests
    const double half = std::max(chord(sx, vy), chord(ax, uy));
    if (!(half >= 0)) continue;
    const double c0d = std::max(0.0, std::floor((c.x() - half - grid_x0_) / step_px_) - 1),
                 c1d = std::min(cols_ - 1.0, std::ceil((c.x() + half - grid_x0_) / step_px_) + 1);
    if (!(c0d <= c1d)) continue;
    for (int col = static_cast<int>(c0d); col <= static_cast<int>(c1d); ++col) {
      const size_t cell = static_cast<size_t>(r) * cols_ + col;
      if (z_[cell] <= 0 && !look_past_no_depth) continue;  // no depth here, and nothing to look for
      const double px = grid_x0_ + col * step_px_;
      const double vx = (px - c.x()) / sx;
      const bool in_side_disc = vx * vx + vy * vy <= 1;
      const double ux = (px - c.x()) / ax;
      const bool in_inner = ux * ux + uy * uy <= 1;
      if (!in_side_disc && !in_inner) continue;
      // Which side of the allowed box the sample lies beyond (the farthest, relative to the allowance).
      // A sample inside the allowed box (every excess numerator <= 0, most of them) has none,
      // and needs no divisions.
      int side = -1;
      if (in_side_disc) {
        const double num[4] = {b.x0 - ax_px - px, b.y0 - ay_px - py, px - b.x1 - ax_px, py - b.y1 - ay_px};
        if (num[0] > 0 || num[1] > 0 || num[2] > 0 || num[3] > 0) {
          const double ex[4] = {num[0] / ax_px, num[1] / ay_px, num[2] / ax_px, num[3] / ay_px};
          side = static_cast<int>(std::max_element(ex, ex + 4) - ex);
          if (!(ex[side] > 0)) side = -1;
        }
      }
      double pz = z_[cell];
      if (pz <= 0) {
        // No depth here. Beyond a side, the sensor's no-depth band along the depth edge at the
        // fruit's outline may cover the whole of a too-large disc's overshoot: the first depth
        // outwards, past the band, says what lies there (something nearer: hidden; else not).
        // None at all: nothing within range there (sky, a far background), so nothing hides
        // the sphere, as an occluder near enough to hide it would have shown depth.
        if (side < 0) continue;
        pz = band_search_px > 0 ? depthOutwards(r, col, side, band_search_px) : 0.0f;
        if (pz <= 0) {
          if (no_depth_is_open) ++ev.side_tested[side];
          continue;
        }
      }
      const Eigen::Vector3d ray = distorted ? rays_[cell] : Eigen::Vector3d(ray_x_[col], ray_y_[r], 1.0);
      // Depth where this pixel's ray meets the sphere's front (points are z * ray).
      const double a = ray.squaredNorm(), bb = ray.dot(s.center), disc = bb * bb - a * d2;
      if (disc < 0) continue;
      const double z_front = (bb - std::sqrt(disc)) / a;
      const double noise = o_.noise_sigmas * o_.depth_noise.sigma(pz);  // both tests below use it
      if (side >= 0) {
        ++ev.side_tested[side];
        ev.side_hidden[side] += pz < z_front - (noise + o_.hidden_margin_m);
      }
      if (!in_inner || z_[cell] <= 0) continue;
      const double tol = o_.margin_m + noise;
      // A depth-edge pixel within a diameter behind the surface: the sphere's own outline mixed
      // with what lies behind it, not seen through (a surface farther back still is).
      if (o_.skip_edge_pixels && pz > z_front + tol && pz < z_front + 2 * s.radius &&
          onDepthEdge(grid_x0_ + col * static_cast<int>(step_px_), grid_y0_ + r * static_cast<int>(step_px_)))
        continue;
      ++ev.tested;
      if (pz > z_front + tol) {
        ++ev.behind;
      } else if (pz > z_front - tol) {
        ++ev.on_surface;
        ev.outside_box += px < b.x0 - gx || px > b.x1 + gx || py < b.y0 - gy || py > b.y1 + gy;
      }
    }
  }
  return ev;
}

bool VisibilityCheck::admits(const Sphere& s) const { return admits(s, o_.band_search_px, o_.no_depth_is_open); }

bool VisibilityCheck::admitsIgnoringNoDepthSides(const Sphere& s) const { return admits(s, 0.0, false); }

bool VisibilityCheck::admitsOnSeenDepth(const Sphere& s) const { return admits(s, 2 * o_.band_search_px, false); }

bool VisibilityCheck::admits(const Sphere& s, double band_search_px, bool no_depth_is_open) const {
  if (!box_.admits(s)) return false;
  const Evidence ev = evidence(s, band_search_px, no_depth_is_open);
  return ev.seeThrough() <= o_.max_see_through && ev.outsideBox() <= o_.max_outside_box &&
         ev.refutedSides(o_.side_min_samples, o_.side_min_hidden) == 0;
}

}  // namespace pomona::fit
