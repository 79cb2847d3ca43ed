#include <cmath>

#include "pomona/fit/baselines.hpp"

namespace pomona::fit {
namespace {

bool centrePixel(const OrganizedCloud& cloud, const Box& box, int* u, int* v, std::string* why) {
  if (!(box.x1 > box.x0 && box.y1 > box.y0) || !std::isfinite(box.area())) {
    *why = "invalid box";
    return false;
  }
  const Eigen::Vector2d c = box.center();
  *u = static_cast<int>(std::floor(c.x())), *v = static_cast<int>(std::floor(c.y()));
  if (*u < 0 || *v < 0 || *u >= cloud.width || *v >= cloud.height) {
    *why = "box centre outside the image";
    return false;
  }
  return true;
}

double boxRadius(const Intrinsics& K, const Box& box, double z) {
  return 0.5 * std::max(box.width() / K.fx, box.height() / K.fy) * z;
}

}  // namespace

BaselineResult baselineHu2023(const OrganizedCloud& cloud, const Intrinsics& K, const Box& box, double max_depth_m) {
  BaselineResult r;
  int u, v;
  if (!centrePixel(cloud, box, &u, &v, &r.reason)) return r;
  double sum = 0;
  int n = 0;
  for (const auto& [du, dv] : {std::pair{0, 0}, {-1, 0}, {1, 0}, {0, -1}, {0, 1}}) {
    const int x = u + du, y = v + dv;
    if (x < 0 || y < 0 || x >= cloud.width || y >= cloud.height) continue;
    const size_t i = cloud.index(x, y);
    if (!cloud.valid(i)) continue;
    sum += cloud.xyz[i].z();
    ++n;
  }
  if (n == 0) {
    r.reason = "no depth at the box centre or its 4 neighbours";
    return r;
  }
  const double z0 = sum / n;
  if (z0 > max_depth_m) {
    r.reason = "depth beyond " + std::to_string(max_depth_m) + " m";
    return r;
  }
  const Eigen::Vector2d c = box.center();
  r.radius_m = boxRadius(K, box, z0);
  r.center_m = {z0 * (c.x() - K.cx) / K.fx, z0 * (c.y() - K.cy) / K.fy, z0 + r.radius_m};
  r.ok = true;
  return r;
}

BaselineResult baselineAndriyanov2023(const OrganizedCloud& cloud, const Intrinsics& K, const Box& box) {
  BaselineResult r;
  int u, v;
  if (!centrePixel(cloud, box, &u, &v, &r.reason)) return r;
  const size_t i = cloud.index(u, v);
  if (!cloud.valid(i)) {
    r.reason = "no depth at the box centre";
    return r;
  }
  const Eigen::Vector3d p = cloud.xyz[i].cast<double>();
  const double d = p.norm(), z = p.z();
  const double X = (u - K.cx) * z / K.fx, Y = (v - K.cy) * z / K.fy;
  r.center_m = {X, Y, std::sqrt(std::max(0.0, d * d - X * X - Y * Y))};
  r.radius_m = boxRadius(K, box, z);
  r.ok = true;
  return r;
}

}  // namespace pomona::fit
