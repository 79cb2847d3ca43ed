#include "pomona/sim/render.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "pomona/cloud/organized_cloud.hpp"
#include "util/rng.hpp"

namespace pomona::sim {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

struct PixelBox {
  int x0, y0, x1, y1;  // inclusive-exclusive
};

// Conservative pixel box of an axis-aligned 3D box; the whole image when it reaches behind the camera.
PixelBox project(const Intrinsics& K, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  double u0 = kInf, v0 = kInf, u1 = -kInf, v1 = -kInf;
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3d p((c & 1) ? hi.x() : lo.x(), (c & 2) ? hi.y() : lo.y(), (c & 4) ? hi.z() : lo.z());
    if (p.z() < 0.05) return {0, 0, K.width, K.height};
    const Eigen::Vector2d q = K.project(p);
    u0 = std::min(u0, q.x()), v0 = std::min(v0, q.y()), u1 = std::max(u1, q.x()), v1 = std::max(v1, q.y());
  }
  auto clampi = [](double v, int hi) { return static_cast<int>(std::clamp(v, 0.0, static_cast<double>(hi))); };
  return {clampi(std::floor(u0) - 2, K.width), clampi(std::floor(v0) - 2, K.height), clampi(std::ceil(u1) + 3, K.width),
          clampi(std::ceil(v1) + 3, K.height)};
}

// Ray points are z * d with d = (x/z, y/z, 1): every solver returns the hit's depth z directly.
bool hitSphere(const Eigen::Vector3d& d, const Eigen::Vector3d& c, double r, double* z) {
  const double a = d.squaredNorm(), b = d.dot(c), cc = c.squaredNorm() - r * r;
  const double disc = b * b - a * cc;
  if (disc < 0) return false;
  const double s = (b - std::sqrt(disc)) / a;
  if (s <= 0) return false;
  *z = s;
  return true;
}

// An apple: a sphere, or a spheroid flattened along its axis (polar_ratio < 1). In coordinates
// scaled by 1 / polar_ratio along the axis the spheroid is a sphere of the equatorial radius;
// the ray parameter z is the same in both.
bool hitApple(const Eigen::Vector3d& d, const SimApple& a, double* z, Eigen::Vector3d* normal) {
  if (a.polar_ratio == 1.0) {
    if (!hitSphere(d, a.center_m, a.radius_m, z)) return false;
    *normal = (*z * d - a.center_m) / a.radius_m;
    return true;
  }
  const double k = 1.0 / a.polar_ratio - 1.0;
  auto S = [&](const Eigen::Vector3d& v) { return Eigen::Vector3d(v + k * v.dot(a.axis) * a.axis); };
  if (!hitSphere(S(d), S(a.center_m), a.radius_m, z)) return false;
  const Eigen::Vector3d q = *z * d - a.center_m;
  *normal = S(S(q)).normalized();  // gradient of |S q|^2
  return true;
}

bool hitLeaf(const Eigen::Vector3d& d, const SimLeaf& l, const Eigen::Vector3d& n, double* z) {
  const double den = n.dot(d);
  if (std::abs(den) < 1e-9) return false;
  const double s = n.dot(l.center_m) / den;
  if (s <= 0) return false;
  const Eigen::Vector3d q = s * d - l.center_m;
  const double a = q.dot(l.axis_u) / l.semi_u_m, b = q.dot(l.axis_v) / l.semi_v_m;
  if (a * a + b * b > 1) return false;
  *z = s;
  return true;
}

bool hitCylinder(const Eigen::Vector3d& d, const SimCylinder& c, double* z, Eigen::Vector3d* normal) {
  const Eigen::Vector3d axis = c.p1_m - c.p0_m;
  const double len = axis.norm();
  const Eigen::Vector3d a = axis / len;
  const Eigen::Vector3d dp = d - d.dot(a) * a, q = -c.p0_m, qp = q - q.dot(a) * a;
  const double A = dp.squaredNorm(), B = dp.dot(qp), C = qp.squaredNorm() - c.radius_m * c.radius_m;
  const double disc = B * B - A * C;
  if (A < 1e-12 || disc < 0) return false;
  for (double s : {(-B - std::sqrt(disc)) / A, (-B + std::sqrt(disc)) / A}) {
    if (s <= 0) continue;
    const Eigen::Vector3d w = s * d - c.p0_m;
    const double t = w.dot(a);
    if (t < 0 || t > len) continue;
    *z = s;
    *normal = (w - t * a).normalized();
    if (normal->dot(d) > 0) *normal = -*normal;  // inside face seen through an open end
    return true;
  }
  return false;
}

double smoothstep(double e0, double e1, double x) {
  const double t = std::clamp((x - e0) / (e1 - e0), 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

Eigen::Vector3d appleColour(const SimApple& a, const Eigen::Vector3d& n, const Eigen::Vector3d& p, std::uint64_t seed) {
  const Eigen::Vector3d red(38, 36, 168), green(70, 182, 150), yellow(62, 170, 185);
  Eigen::Vector3d base = red;
  switch (a.variety) {
    case Variety::red: break;
    case Variety::green: base = green; break;
    case Variety::bicolour: base = yellow + (red - yellow) * smoothstep(-0.3, 0.4, n.dot(a.blush_dir)); break;
  }
  // Streaks and lenticels: anisotropic value noise on the skin.
  const Eigen::Vector3d q = (p - a.center_m) / a.radius_m;
  const double streak = valueNoise(q.x() * 9, q.y() * 3, q.z() * 9, seed);
  const double speck = valueNoise(q.x() * 40, q.y() * 40, q.z() * 40, seed + 7);
  return base * (0.82 + 0.3 * streak) + Eigen::Vector3d::Constant(speck > 0.85 ? 25.0 : 0.0);
}

// What the rays hit: per pixel the nearest surface's depth (z), normal, kind and object.
struct Trace {
  int W = 0, H = 0;
  size_t N = 0;
  std::vector<Eigen::Vector3d> ray;  // (x/z, y/z, 1) through each pixel
  std::vector<double> zbuf;          // kInf = nothing
  std::vector<Eigen::Vector3d> normal;
  void put(Rendered* r, size_t i, double z, Surface s, int obj, const Eigen::Vector3d& n) {
    if (z >= zbuf[i]) return;
    zbuf[i] = z, r->surface[i] = s, r->object[i] = obj, normal[i] = n;
  }
};

// Apples first (each counts the pixels its sphere covers, hidden or not), then leaves,
// branches and the background, nearest surface winning.
Trace traceScene(const Scene& scene, const Intrinsics& K, Rendered* out) {
  Rendered& r = *out;
  Trace tr;
  const int W = tr.W = K.width, H = tr.H = K.height;
  const size_t N = tr.N = static_cast<size_t>(W) * H;
  tr.ray.resize(N);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) tr.ray[static_cast<size_t>(y) * W + x] = K.ray({x, y});
  tr.zbuf.assign(N, kInf);
  tr.normal.assign(N, Eigen::Vector3d::Zero());
  r.surface.assign(N, Surface::none);
  r.object.assign(N, -1);
  const std::vector<Eigen::Vector3d>& ray = tr.ray;
  auto put = [&](size_t i, double z, Surface s, int obj, const Eigen::Vector3d& n) { tr.put(&r, i, z, s, obj, n); };
  r.truth.resize(scene.apples.size());
  for (size_t k = 0; k < scene.apples.size(); ++k) {
    const SimApple& a = scene.apples[k];
    AppleTruth& t = r.truth[k];
    t.id = a.id, t.center_m = a.center_m, t.radius_m = a.radius_m, t.variety = a.variety;
    const Eigen::Vector3d e = Eigen::Vector3d::Constant(a.radius_m);
    const PixelBox b = project(K, a.center_m - e, a.center_m + e);
    for (int y = b.y0; y < b.y1; ++y)
      for (int x = b.x0; x < b.x1; ++x) {
        const size_t i = static_cast<size_t>(y) * W + x;
        double z;
        Eigen::Vector3d n;
        if (!hitApple(ray[i], a, &z, &n)) continue;
        ++t.silhouette_px;
        put(i, z, Surface::apple, static_cast<int>(k), n);
      }
  }
  for (size_t k = 0; k < scene.leaves.size(); ++k) {
    const SimLeaf& l = scene.leaves[k];
    const Eigen::Vector3d n = l.axis_u.cross(l.axis_v).normalized();
    const Eigen::Vector3d e = l.axis_u.cwiseAbs() * l.semi_u_m + l.axis_v.cwiseAbs() * l.semi_v_m;
    const PixelBox b = project(K, l.center_m - e, l.center_m + e);
    for (int y = b.y0; y < b.y1; ++y)
      for (int x = b.x0; x < b.x1; ++x) {
        const size_t i = static_cast<size_t>(y) * W + x;
        double z;
        if (hitLeaf(ray[i], l, n, &z))
          put(i, z, Surface::leaf, static_cast<int>(k), n.dot(ray[i]) < 0 ? n : Eigen::Vector3d(-n));
      }
  }
  for (size_t k = 0; k < scene.branches.size(); ++k) {
    const SimCylinder& c = scene.branches[k];
    const Eigen::Vector3d lo = c.p0_m.cwiseMin(c.p1_m).array() - c.radius_m,
                          hi = c.p0_m.cwiseMax(c.p1_m).array() + c.radius_m;
    const PixelBox b = project(K, lo, hi);
    for (int y = b.y0; y < b.y1; ++y)
      for (int x = b.x0; x < b.x1; ++x) {
        const size_t i = static_cast<size_t>(y) * W + x;
        double z;
        Eigen::Vector3d n;
        if (hitCylinder(ray[i], c, &z, &n)) put(i, z, Surface::branch, static_cast<int>(k), n);
      }
  }
  // Background: ground plane y = ground_y (y down) and, optionally, a hedge row.
  for (size_t i = 0; i < N; ++i) {
    if (r.surface[i] != Surface::none || scene.background == Background::none) continue;
    const Eigen::Vector3d& d = ray[i];
    const double z_ground = d.y() > 1e-6 ? scene.ground_y_m / d.y() : kInf;
    const double z_hedge = scene.background == Background::hedge ? scene.hedge_z_m : kInf;
    if (z_ground < std::min(z_hedge, 40.0))
      put(i, z_ground, Surface::ground, 0, Eigen::Vector3d(0, -1, 0));
    else if (z_hedge < kInf)
      put(i, z_hedge, Surface::hedge, 0, Eigen::Vector3d(0, 0, -1));
  }
  return tr;
}

// Lambert shading (light along L) with a specular highlight on apples, textured by value noise.
Eigen::Vector3d surfaceColour(const Scene& scene, const Rendered& r, const Trace& tr, const Eigen::Vector3d& L,
                              size_t i, int y) {
  const Eigen::Vector3d& d = tr.ray[i];
  const Eigen::Vector3d p = tr.zbuf[i] < kInf ? Eigen::Vector3d(tr.zbuf[i] * d) : Eigen::Vector3d::Zero();
  const Eigen::Vector3d& n = tr.normal[i];
  const double diffuse = std::max(0.0, n.dot(L));
  const int H = tr.H;
  Eigen::Vector3d c;
  switch (r.surface[i]) {
    case Surface::apple: {
      const SimApple& a = scene.apples[static_cast<size_t>(r.object[i])];
      const Eigen::Vector3d v = -d.normalized(), refl = 2 * n.dot(L) * n - L;
      const double spec = diffuse > 0 ? std::pow(std::max(0.0, refl.dot(v)), 40.0) : 0.0;
      c = appleColour(a, n, p, scene.seed + static_cast<std::uint64_t>(r.object[i])) * (0.32 + 0.68 * diffuse) +
          Eigen::Vector3d::Constant(190.0 * spec);
      break;
    }
    case Surface::leaf: {
      const SimLeaf& l = scene.leaves[static_cast<size_t>(r.object[i])];
      const double vein = valueNoise(p.x() * 120, p.y() * 120, p.z() * 120, scene.seed + 99);
      c = l.bgr * (0.85 + 0.25 * vein) * (0.35 + 0.65 * std::abs(n.dot(L)));
      break;
    }
    case Surface::branch: {
      const SimCylinder& w = scene.branches[static_cast<size_t>(r.object[i])];
      const double bark = valueNoise(p.x() * 60, p.y() * 15, p.z() * 60, scene.seed + 5);
      // Bark brown, steel grey; moss or green coating (BGR) as leaf-like as a leaf.
      const Eigen::Vector3d base = w.green                                  ? Eigen::Vector3d(55, 125, 70)
                                   : (w.kind == "wire" || w.kind == "post") ? Eigen::Vector3d(120, 122, 126)
                                                                            : Eigen::Vector3d(48, 68, 96);
      c = base * (0.7 + 0.5 * bark) * (0.35 + 0.65 * diffuse);
      break;
    }
    case Surface::ground: {
      const double g = valueNoise(p.x() * 8, 0, p.z() * 8, scene.seed + 3);
      c = Eigen::Vector3d(62, 105, 112) * (0.7 + 0.5 * g) * (0.4 + 0.6 * diffuse);
      break;
    }
    case Surface::hedge: {
      const double g = valueNoise(p.x() * 12, p.y() * 12, 0, scene.seed + 4);
      c = Eigen::Vector3d(35, 85, 45) * (0.6 + 0.6 * g);
      break;
    }
    case Surface::none:
      c = scene.background == Background::none
              ? Eigen::Vector3d(18, 18, 18)
              : Eigen::Vector3d(240, 205, 165) + (y / double(H)) * Eigen::Vector3d(10, 25, 45);
      break;
  }
  return c;
}

// The colour image: each pixel's surface colour plus Gaussian noise (2 grey levels) from `noise`.
void shadeColour(const Scene& scene, const Trace& tr, Rng& noise, Rendered* r) {
  const Eigen::Vector3d L = scene.light_dir.normalized();
  ColorImage& img = r->frame.color;
  img.width = tr.W, img.height = tr.H;
  img.bgr.resize(3 * tr.N);
  for (int y = 0; y < tr.H; ++y)
    for (int x = 0; x < tr.W; ++x) {
      const Eigen::Vector3d c = surfaceColour(scene, *r, tr, L, static_cast<size_t>(y) * tr.W + x, y);
      std::uint8_t* px = img.at(x, y);
      for (int k = 0; k < 3; ++k)
        px[k] = static_cast<std::uint8_t>(std::clamp(std::lround(c[k] + 2.0 * noise.normal()), 0L, 255L));
    }
}

// Colour registered to depth imperfectly: colour content shifted and magnified about the
// image centre (nearest-neighbour resampling; edges clamp). Returns whether it applied.
bool misregisterColour(const Artefacts& art, ColorImage* image) {
  ColorImage& img = *image;
  const int W = img.width, H = img.height;
  const Eigen::Vector2d mid(W / 2.0, H / 2.0);
  const bool misregistered = art.colour_shift_px.norm() > 0 || art.colour_scale != 1.0;
  if (!misregistered) return false;
  const std::vector<std::uint8_t> src = img.bgr;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const Eigen::Vector2d q =
          (Eigen::Vector2d(x + 0.5, y + 0.5) - mid - art.colour_shift_px) / art.colour_scale + mid;
      const int sx = std::clamp(static_cast<int>(std::floor(q.x())), 0, W - 1),
                sy = std::clamp(static_cast<int>(std::floor(q.y())), 0, H - 1);
      std::copy_n(&src[3 * (static_cast<size_t>(sy) * W + sx)], 3, img.at(x, y));
    }
  return true;
}

// The left imager is the reference; a surface whose match in the right imager is hidden
// behind something nearer gets no depth (the band left of foreground edges).
void stereoShadow(const Trace& tr, double fB, const std::vector<double>& z, std::vector<bool>* invalid_px) {
  std::vector<bool>& invalid = *invalid_px;
  const int W = tr.W, H = tr.H;
  for (int y = 0; y < H; ++y) {
    double min_right = kInf;  // min over x' > x of (x' - disparity(x'))
    for (int x = W - 1; x >= 0; --x) {
      const size_t i = static_cast<size_t>(y) * W + x;
      if (z[i] <= 0) continue;
      const double xr = x - fB / z[i];
      if (min_right < xr - 0.5) invalid[i] = true;
      min_right = std::min(min_right, xr);
    }
  }
}

// Mixed pixels: a pixel on a depth edge returns a blend of both surfaces.
void flyingPixels(const Trace& tr, const CameraModel& camera, Rng& noise, std::vector<double>* depth) {
  std::vector<double>& z = *depth;
  const int W = tr.W, H = tr.H;
  std::vector<double> mixed(z);
  for (int y = 1; y < H - 1; ++y)
    for (int x = 1; x < W - 1; ++x) {
      const size_t i = static_cast<size_t>(y) * W + x;
      if (z[i] <= 0) continue;
      double farthest = z[i];
      for (size_t j : {i - 1, i + 1, i - W, i + W}) farthest = std::max(farthest, z[j] > 0 ? z[j] : z[i]);
      if (farthest - z[i] > 0.05 && noise.chance(camera.flying_pixel_prob))
        mixed[i] = z[i] + noise.uniform(0.15, 0.85) * (farthest - z[i]);
    }
  z.swap(mixed);
}

// Depth edges (a jump of more than 4 cm, or surface next to none): no depth within the
// invalid band of the edge, then a ring of foreground pixels mixed with the background.
void silhouetteBands(const Trace& tr, const Artefacts& art, const Rendered& r, Rng& art_noise,
                     std::vector<double>* depth, std::vector<bool>* invalid_px) {
  std::vector<double>& z = *depth;
  std::vector<bool>& invalid = *invalid_px;
  const int W = tr.W, H = tr.H;
  const size_t N = tr.N;
  const int band = art.silhouette_invalid_px, reach = band + art.silhouette_mixed_px;
  std::vector<int> dist(N, -1);
  std::vector<double> far(N, 0.0);
  std::vector<size_t> frontier;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const size_t i = static_cast<size_t>(y) * W + x;
      const double zi = r.true_depth_m[i];
      if (zi <= 0) continue;
      double farthest = zi;
      bool edge = false;
      for (int k = 0; k < 4; ++k) {
        const int nx = x + (k == 0) - (k == 1), ny = y + (k == 2) - (k == 3);
        if (nx < 0 || ny < 0 || nx >= W || ny >= H) continue;
        const double zj = r.true_depth_m[static_cast<size_t>(ny) * W + nx];
        if (zj <= 0 || std::abs(zj - zi) > 0.04) edge = true, farthest = std::max(farthest, zj > 0 ? zj : zi + 0.5);
      }
      if (edge) dist[i] = 0, far[i] = farthest, frontier.push_back(i);
    }
  for (int d = 1; d < reach && !frontier.empty(); ++d) {
    std::vector<size_t> next;
    for (size_t i : frontier) {
      const int x = static_cast<int>(i % W), y = static_cast<int>(i / W);
      for (int k = 0; k < 4; ++k) {
        const int nx = x + (k == 0) - (k == 1), ny = y + (k == 2) - (k == 3);
        if (nx < 0 || ny < 0 || nx >= W || ny >= H) continue;
        const size_t j = static_cast<size_t>(ny) * W + nx;
        if (dist[j] >= 0 || r.true_depth_m[j] <= 0) continue;
        dist[j] = d, far[j] = far[i], next.push_back(j);
      }
    }
    frontier.swap(next);
  }
  for (size_t i = 0; i < N; ++i) {
    if (dist[i] < 0) continue;
    if (dist[i] < band)
      invalid[i] = true;
    else if (z[i] > 0 && far[i] - z[i] > 0.04)
      z[i] += art_noise.uniform(0.05, 0.35) * std::min(far[i] - z[i], 0.3);
  }
}

// Depth with noise (white plus a spatially smooth component on a grid: block matching and ToF
// filtering correlate errors), dropouts, disparity quantisation and the sensor's range.
void noisyDepth(const Trace& tr, const CameraModel& camera, const Artefacts& art, const std::vector<double>& z,
                const std::vector<bool>& invalid, double fB, Rng& noise, DepthImage* out) {
  const int W = tr.W, H = tr.H;
  const size_t N = tr.N;
  const bool stereo = camera.sensor != DepthSensor::time_of_flight;
  const int cell = art.correlation_px, gw = W / cell + 2, gh = H / cell + 2;
  std::vector<double> grid(static_cast<size_t>(gw) * gh);
  for (auto& g : grid) g = noise.normal();
  const double cfrac = art.correlated_fraction >= 0 ? art.correlated_fraction : camera.correlated_fraction;
  const double cf = std::sqrt(std::clamp(cfrac, 0.0, 1.0)), wf = std::sqrt(1 - cf * cf);
  const double dropout = art.dropout_prob >= 0 ? art.dropout_prob : camera.dropout_prob;
  DepthImage& depth = *out;
  depth.width = W, depth.height = H, depth.scale_m = camera.depth_scale_m;
  depth.raw.assign(N, 0);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const size_t i = static_cast<size_t>(y) * W + x;
      const double white = noise.normal();
      const bool drop = noise.chance(dropout);
      if (z[i] <= 0 || invalid[i] || drop) continue;
      const double gx = x / double(cell), gy = y / double(cell);
      const int ix = static_cast<int>(gx), iy = static_cast<int>(gy);
      const double tx = gx - ix, ty = gy - iy;
      auto g = [&](int a, int b) { return grid[static_cast<size_t>(iy + b) * gw + ix + a]; };
      const double smooth =
          1.5 * ((1 - tx) * (1 - ty) * g(0, 0) + tx * (1 - ty) * g(1, 0) + (1 - tx) * ty * g(0, 1) + tx * ty * g(1, 1));
      double zn = z[i] + depthSigma(camera, z[i]) * (wf * white + cf * smooth);
      if (stereo && camera.disparity_step_px > 0 && zn > 0) {
        const double disp = std::round(fB / zn / camera.disparity_step_px) * camera.disparity_step_px;
        zn = disp > 0 ? fB / disp : 0;
      }
      if (zn < camera.min_range_m || zn > camera.max_range_m) continue;
      const double raw = std::round(zn / camera.depth_scale_m);
      if (raw >= 1 && raw <= 65535) depth.raw[i] = static_cast<std::uint16_t>(raw);
    }
}

// Each apple's visible pixel count and box, as drawn on the colour image (misregistered and
// loose when those artefacts are on).
void truthFromLabels(const Scene& scene, const Trace& tr, bool misregistered, Rng& art_noise, Rendered* out) {
  Rendered& r = *out;
  const Artefacts& art = scene.artefacts;
  const int W = tr.W, H = tr.H;
  const Eigen::Vector2d mid(W / 2.0, H / 2.0);
  std::vector<int> x0(scene.apples.size(), W), y0(scene.apples.size(), H), x1(scene.apples.size(), -1),
      y1(scene.apples.size(), -1);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const size_t i = static_cast<size_t>(y) * W + x;
      if (r.surface[i] != Surface::apple) continue;
      const auto k = static_cast<size_t>(r.object[i]);
      ++r.truth[k].visible_px;
      x0[k] = std::min(x0[k], x), y0[k] = std::min(y0[k], y), x1[k] = std::max(x1[k], x), y1[k] = std::max(y1[k], y);
    }
  for (size_t k = 0; k < r.truth.size(); ++k) {
    AppleTruth& t = r.truth[k];
    t.visible_fraction = t.silhouette_px > 0 ? double(t.visible_px) / t.silhouette_px : 0.0;
    if (t.visible_px == 0) continue;
    Box b{double(x0[k]), double(y0[k]), double(x1[k] + 1), double(y1[k] + 1)};
    if (misregistered) {  // the box is drawn on the colour image
      auto map = [&](double x, double y) {
        return Eigen::Vector2d((Eigen::Vector2d(x, y) - mid) * art.colour_scale + mid + art.colour_shift_px);
      };
      const Eigen::Vector2d p0 = map(b.x0, b.y0), p1 = map(b.x1, b.y1);
      b = {p0.x(), p0.y(), p1.x(), p1.y()};
    }
    if (art.box_grow_x != 0 || art.box_grow_y != 0 || art.box_jitter_px > 0) {  // drawn loosely
      const double gx = 0.5 * art.box_grow_x * b.width(), gy = 0.5 * art.box_grow_y * b.height();
      const double j = art.box_jitter_px;
      b = {b.x0 - gx + j * art_noise.normal(), b.y0 - gy + j * art_noise.normal(), b.x1 + gx + j * art_noise.normal(),
           b.y1 + gy + j * art_noise.normal()};
      if (b.x1 <= b.x0 + 1) b.x1 = b.x0 + 1;
      if (b.y1 <= b.y0 + 1) b.y1 = b.y0 + 1;
    }
    t.box_px = b;
  }
}

}  // namespace

Rendered render(const Scene& scene, const CameraModel& camera, std::uint64_t noise_seed) {
  const Intrinsics& K = camera.intrinsics;
  Rendered r;
  const Trace tr = traceScene(scene, K, &r);
  const size_t N = tr.N;
  Rng noise(noise_seed * 0x2545F4914F6CDD1Dull + 17);
  shadeColour(scene, tr, noise, &r);
  const Artefacts& art = scene.artefacts;
  Rng art_noise(noise_seed * 0x9E3779B97F4A7C15ull + 0x51);
  const bool misregistered = misregisterColour(art, &r.frame.color);

  // Depth: the true depth, then the sensor's artefacts in a fixed order (the random streams
  // depend on it), then noise.
  r.true_depth_m.assign(N, 0.0f);
  for (size_t i = 0; i < N; ++i)
    if (tr.zbuf[i] < kInf) r.true_depth_m[i] = static_cast<float>(tr.zbuf[i]);
  std::vector<double> z(tr.zbuf);
  for (auto& v : z)
    if (v == kInf) v = 0;
  const double fB = K.fx * camera.baseline_m;
  std::vector<bool> invalid(N, false);
  const bool stereo = camera.sensor != DepthSensor::time_of_flight;
  if (stereo && camera.occlusion_shadow) stereoShadow(tr, fB, z, &invalid);
  if (camera.sensor == DepthSensor::time_of_flight && camera.flying_pixel_prob > 0) flyingPixels(tr, camera, noise, &z);
  if (art.silhouette_invalid_px > 0 || art.silhouette_mixed_px > 0)
    silhouetteBands(tr, art, r, art_noise, &z, &invalid);
  if (art.sunlit_dropout > 0) {
    // Skin facing the sun saturates a ToF sensor (and washes out a projector's pattern).
    const Eigen::Vector3d L = scene.light_dir.normalized();
    for (size_t i = 0; i < N; ++i)
      if (r.surface[i] == Surface::apple && tr.normal[i].dot(L) > 0.75 && art_noise.chance(art.sunlit_dropout))
        invalid[i] = true;
  }
  noisyDepth(tr, camera, art, z, invalid, fB, noise, &r.frame.depth);

  r.frame.intrinsics = K;
  r.frame.source = "synthetic:" + camera.name;
  r.frame.cloud = cloud::cloudFromDepth(r.frame.depth, r.frame.color, K);
  truthFromLabels(scene, tr, misregistered, art_noise, &r);
  return r;
}

std::vector<Detection2D> truthDetections(const std::vector<AppleTruth>& truth, int min_visible_px) {
  std::vector<Detection2D> dets;
  for (const AppleTruth& t : truth)
    if (t.visible_px >= min_visible_px) {
      Detection2D d;
      d.box_px = t.box_px;
      d.id = t.id;
      dets.push_back(d);
    }
  return dets;
}

}  // namespace pomona::sim
