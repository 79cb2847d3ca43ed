#pragma once
// Analytic organized clouds for lift/fit tests: spheres and planes ray-cast exactly, with
// optional seeded depth noise along each ray.
#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <limits>
#include <random>
#include <vector>

#include "pomona/types.hpp"

namespace pomona::test {

inline Intrinsics testIntrinsics(int w = 320, int h = 240, double f = 300) {
  Intrinsics K;
  K.width = w, K.height = h, K.fx = K.fy = f, K.cx = w / 2.0, K.cy = h / 2.0;
  return K;
}

// Depth (z) where pixel ray v = (x/z, y/z, 1) meets the sphere's front; NaN on a miss.
inline double sphereDepth(const Eigen::Vector3d& v, const Eigen::Vector3d& c, double r) {
  const double a = v.squaredNorm(), b = v.dot(c), d = b * b - a * (c.squaredNorm() - r * r);
  return d < 0 ? std::numeric_limits<double>::quiet_NaN() : (b - std::sqrt(d)) / a;
}

struct AnalyticScene {
  struct Ball {
    Eigen::Vector3d c;
    double r;
  };
  std::vector<Ball> balls;
  double background_z = 0;  // fronto-parallel plane; 0 = none
  // Rectangular fronto-parallel "leaf" patches: pixel rect and depth.
  struct Patch {
    int x0, y0, x1, y1;
    double z;
  };
  std::vector<Patch> patches;

  OrganizedCloud render(const Intrinsics& K, double sigma = 0, unsigned seed = 1) const {
    OrganizedCloud c;
    c.width = K.width, c.height = K.height;
    c.xyz.assign(static_cast<size_t>(K.width) * K.height, Eigen::Vector3f::Constant(std::nanf("")));
    c.bgr.assign(c.xyz.size(), {0, 0, 200});
    std::mt19937 g(seed);
    std::normal_distribution<double> n(0, 1);
    for (int y = 0; y < K.height; ++y)
      for (int x = 0; x < K.width; ++x) {
        const Eigen::Vector3d v = K.ray({double(x), double(y)});
        double z = background_z > 0 ? background_z : std::numeric_limits<double>::infinity();
        for (const Ball& b : balls) {
          const double d = sphereDepth(v, b.c, b.r);
          if (d > 0 && d < z) z = d;
        }
        for (const Patch& p : patches)
          if (x >= p.x0 && x < p.x1 && y >= p.y0 && y < p.y1 && p.z < z) z = p.z;
        if (!std::isfinite(z)) continue;
        z += sigma * n(g);
        c.xyz[c.index(x, y)] = (v * z).cast<float>();
      }
    return c;
  }
};

// Box of a sphere's projected disc (exact for the axis-aligned extent bound used here).
inline Box sphereBox(const Intrinsics& K, const Eigen::Vector3d& c, double r) {
  const Eigen::Vector2d p = K.project(c);
  const double d = std::sqrt(c.squaredNorm() - r * r);
  const double rx = K.fx * r / d, ry = K.fy * r / d;
  return {p.x() - rx, p.y() - ry, p.x() + rx, p.y() + ry};
}

// A width x height cloud 1 m away everywhere, its colour painted by paint(x, y) (B, G, R, in grey
// levels) with 2 grey levels of seeded noise per channel: the colour tests' images.
inline OrganizedCloud paintedCloud(int width, int height, const std::function<std::array<double, 3>(int, int)>& paint,
                                   unsigned seed) {
  OrganizedCloud c;
  c.width = width, c.height = height;
  c.xyz.assign(static_cast<size_t>(c.width) * c.height, Eigen::Vector3f(0, 0, 1));
  c.bgr.resize(c.xyz.size());
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0, 2);
  for (int y = 0; y < c.height; ++y)
    for (int x = 0; x < c.width; ++x) {
      const std::array<double, 3> v = paint(x, y);
      auto& out = c.bgr[c.index(x, y)];
      for (int k = 0; k < 3; ++k)
        out[k] = static_cast<std::uint8_t>(std::clamp(std::lround(v[k] + noise(rng)), 0L, 255L));
    }
  return c;
}

}  // namespace pomona::test
