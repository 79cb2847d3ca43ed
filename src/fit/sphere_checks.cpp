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
  for (int y = y0; y < y1; y += step)
    for (int x = x0; x < x1; x += step) {
      const size_t i = cloud.index(x, y);
      if (!cloud.valid(i)) continue;
      const Eigen::Vector3d ray = K.ray({double(x), double(y)});
      const double z = cloud.xyz[i].z();
      samples_.push_back({{double(x), double(y)}, ray, z, ray.squaredNorm(), o.noise_sigmas * o.depth_noise.sigma(z)});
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
  // Samples are in row order: only the rows the two discs cover are visited.
  const double reach_y = std::max(ay, sy);
  const auto first = std::lower_bound(samples_.begin(), samples_.end(), c.y() - reach_y,
                                      [](const Sample& p, double y) { return p.px.y() < y; });
  for (auto it = first; it != samples_.end() && it->px.y() <= c.y() + reach_y; ++it) {
    const Sample& p = *it;
    const double vx = (p.px.x() - c.x()) / sx, vy = (p.px.y() - c.y()) / sy;
    const bool in_side_disc = vx * vx + vy * vy <= 1;
    const double ux = (p.px.x() - c.x()) / ax, uy = (p.px.y() - c.y()) / ay;
    const bool in_inner = ux * ux + uy * uy <= 1;
    if (!in_side_disc && !in_inner) continue;
    // Depth where this pixel's ray meets the sphere's front (points are z * ray).
    const double a = p.ray2, bb = p.ray.dot(s.center), disc = bb * bb - a * d2;
    if (disc < 0) continue;
    const double z_front = (bb - std::sqrt(disc)) / a;
    const double noise = p.noise;  // both tests below use it
    if (in_side_disc) {
      // Which side of the allowed box the sample lies beyond (the farthest, relative to the allowance).
      const double ex[4] = {(b.x0 - ax_px - p.px.x()) / ax_px, (b.y0 - ay_px - p.px.y()) / ay_px,
                            (p.px.x() - b.x1 - ax_px) / ax_px, (p.px.y() - b.y1 - ay_px) / ay_px};
      const int side = static_cast<int>(std::max_element(ex, ex + 4) - ex);
      if (ex[side] > 0) {
        ++ev.side_tested[side];
        ev.side_hidden[side] += p.z < z_front - (noise + o_.hidden_margin_m);
      }
    }
    if (!in_inner) continue;
    ++ev.tested;
    const double tol = o_.margin_m + noise;
    if (p.z > z_front + tol) {
      ++ev.behind;
    } else if (p.z > z_front - tol) {
      ++ev.on_surface;
      ev.outside_box += p.px.x() < b.x0 - gx || p.px.x() > b.x1 + gx || p.px.y() < b.y0 - gy || p.px.y() > b.y1 + gy;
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
