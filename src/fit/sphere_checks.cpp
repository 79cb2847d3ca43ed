#include "pomona/fit/sphere_checks.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace pomona::fit {

namespace {
constexpr double kNoFront = std::numeric_limits<double>::infinity();  // the ray misses the sphere
}  // namespace

bool SilhouetteConstraint::admits(const Sphere& s) const {
  const Box d = projectedBox(K, s);
  if (d.area() <= 0) return false;
  const double tx = tolerance_fraction * box_px.width() + tolerance_px;
  const double ty = tolerance_fraction * box_px.height() + tolerance_px;
  return box_px.x0 >= d.x0 - tx && box_px.x1 <= d.x1 + tx && box_px.y0 >= d.y0 - ty && box_px.y1 <= d.y1 + ty;
}

VisibilityCheck::VisibilityCheck(const OrganizedCloud& cloud, const Intrinsics& K, const Box& box, double nearest_z,
                                 double max_radius, const VisibilityCheckOptions& o)
    : image_w_(K.width), image_h_(K.height), o_(o) {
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
  // Size test: how far the image overhangs each box side, and the strips where an occluder
  // would have to be (left, top, right, bottom; rows / columns the box and the image share).
  ev.wider = img.width() > b.width() * (1 + o_.size_allowance) + o_.size_allowance_px;
  ev.taller = img.height() > b.height() * (1 + o_.height_allowance) + o_.size_allowance_px;
  ev.at_border[0] = b.x0 <= 1, ev.at_border[1] = b.y0 <= 1;
  ev.at_border[2] = b.x1 >= image_w_ - 2, ev.at_border[3] = b.y1 >= image_h_ - 2;
  const double reach = o_.occluder_reach_px;
  const double sx0 = img.x0 - reach, sx1 = img.x1 + reach, sy0 = img.y0 - reach, sy1 = img.y1 + reach;
  const double rx0 = std::max(img.x0, b.x0), rx1 = std::min(img.x1, b.x1);  // shared columns
  const double ry0 = std::max(img.y0, b.y0), ry1 = std::min(img.y1, b.y1);  // shared rows
  const double occluder_z = s.center.z() - 0.5 * s.radius;
  // Samples are in row order: only the rows the two discs (and the strips) cover are visited.
  const double reach_y = std::max(std::max(ay, sy), img.height() / 2 + reach);
  const auto first = std::lower_bound(samples_.begin(), samples_.end(), c.y() - reach_y,
                                      [](const Sample& p, double y) { return p.px.y() < y; });
  for (auto it = first; it != samples_.end() && it->px.y() <= c.y() + reach_y; ++it) {
    const Sample& p = *it;
    const double vx = (p.px.x() - c.x()) / sx, vy = (p.px.y() - c.y()) / sy;
    const bool in_side_disc = vx * vx + vy * vy <= 1;
    const double ux = (p.px.x() - c.x()) / ax, uy = (p.px.y() - c.y()) / ay;
    const bool in_inner = ux * ux + uy * uy <= 1;
    // Depth where this pixel's ray meets the sphere's front (points are z * ray), if it does.
    const double a = p.ray2, bb = p.ray.dot(s.center), disc = bb * bb - a * d2;
    const double z_front = disc >= 0 ? (bb - std::sqrt(disc)) / a : kNoFront;
    const double noise = p.noise;  // every test below uses it
    {
      const double x = p.px.x(), y = p.px.y();
      const bool rows = y >= ry0 && y <= ry1, cols = x >= rx0 && x <= rx1;
      int k = -1;
      if (rows && x < b.x0 && x >= sx0) k = 0;
      if (rows && x > b.x1 && x <= sx1) k = 2;
      if (cols && y < b.y0 && y >= sy0) k = 1;
      if (cols && y > b.y1 && y <= sy1) k = 3;
      if (k >= 0) {
        ++ev.strip_tested[k];
        ev.strip_hidden[k] += p.z < std::min(z_front, occluder_z) - (noise + o_.hidden_margin_m);
      }
    }
    if ((!in_side_disc && !in_inner) || disc < 0) continue;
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

SilhouetteWidth VisibilityCheck::silhouetteWidth(const Sphere& s) const {
  SilhouetteWidth w;
  const Evidence ev = evidence(s);
  w.valid = box_.box_px.width() > 0;
  w.K = box_.K;
  w.box_w_px = box_.box_px.width();
  w.open = ev.occluded(0, o_.side_min_samples, o_.side_min_hidden) || ev.occluded(2, o_.side_min_samples, o_.side_min_hidden);
  return w;
}

bool VisibilityCheck::admits(const Sphere& s) const {
  if (!box_.admits(s)) return false;
  const Evidence ev = evidence(s);
  return ev.seeThrough() <= o_.max_see_through && ev.outsideBox() <= o_.max_outside_box &&
         ev.refutedSides(o_.side_min_samples, o_.side_min_hidden) == 0 &&
         ev.unexplainedSize(o_.side_min_samples, o_.side_min_hidden) == 0;
}

}  // namespace pomona::fit
