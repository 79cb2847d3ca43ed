#include "pomona/fit/sphere_checks.hpp"

#include <algorithm>
#include <cmath>

namespace pomona::fit {

bool SilhouetteConstraint::admits(const Sphere& s) const {
  const Box d = projectedBox(K, s);
  if (d.area() <= 0) return false;
  const double tx = tolerance_fraction * box_px.width() + tolerance_px;
  const double ty = tolerance_fraction * box_px.height() + tolerance_px;
  return box_px.x0 >= d.x0 - tx && box_px.x1 <= d.x1 + tx && box_px.y0 >= d.y0 - ty && box_px.y1 <= d.y1 + ty;
}

VisibilityCheck::VisibilityCheck(const OrganizedCloud& cloud, const Intrinsics& K, const Box& box, double nearest_z,
                                 double max_radius, const VisibilityCheckOptions& o)
    : o_(o) {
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
}

VisibilityCheck::Evidence VisibilityCheck::evidence(const Sphere& s) const {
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
      if (z_[cell] <= 0) continue;  // no depth here
      const double px = grid_x0_ + col * step_px_;
      const double vx = (px - c.x()) / sx;
      const bool in_side_disc = vx * vx + vy * vy <= 1;
      const double ux = (px - c.x()) / ax;
      const bool in_inner = ux * ux + uy * uy <= 1;
      if (!in_side_disc && !in_inner) continue;
      const Eigen::Vector3d ray = distorted ? rays_[cell] : Eigen::Vector3d(ray_x_[col], ray_y_[r], 1.0);
      // Depth where this pixel's ray meets the sphere's front (points are z * ray).
      const double a = ray.squaredNorm(), bb = ray.dot(s.center), disc = bb * bb - a * d2;
      if (disc < 0) continue;
      const double z_front = (bb - std::sqrt(disc)) / a;
      const double pz = z_[cell];
      const double noise = o_.noise_sigmas * o_.depth_noise.sigma(pz);  // both tests below use it
      if (in_side_disc) {
        // Which side of the allowed box the sample lies beyond (the farthest, relative to the allowance).
        const double ex[4] = {(b.x0 - ax_px - px) / ax_px, (b.y0 - ay_px - py) / ay_px, (px - b.x1 - ax_px) / ax_px,
                              (py - b.y1 - ay_px) / ay_px};
        const int side = static_cast<int>(std::max_element(ex, ex + 4) - ex);
        if (ex[side] > 0) {
          ++ev.side_tested[side];
          ev.side_hidden[side] += pz < z_front - (noise + o_.hidden_margin_m);
        }
      }
      if (!in_inner) continue;
      ++ev.tested;
      const double tol = o_.margin_m + noise;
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

bool VisibilityCheck::admits(const Sphere& s) const {
  if (!box_.admits(s)) return false;
  const Evidence ev = evidence(s);
  return ev.seeThrough() <= o_.max_see_through && ev.outsideBox() <= o_.max_outside_box &&
         ev.refutedSides(o_.side_min_samples, o_.side_min_hidden) == 0;
}

}  // namespace pomona::fit
