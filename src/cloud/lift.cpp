#include "pomona/cloud/lift.hpp"

#include <algorithm>
#include <cmath>

#include "pomona/error.hpp"

namespace pomona::cloud {

bool LiftOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (!(box_inflate >= 0.5 && box_inflate <= 2.0)) return fail("box_inflate must be in 0.5..2");
  if (!(max_depth_m > 0)) return fail("max_depth_m must be positive");
  if (!(max_radius_m > 0 && max_radius_m < 0.5)) return fail("max_radius_m must be in (0, 0.5) m");
  if (!(window_margin_m >= 0)) return fail("window_margin_m must be >= 0");
  if (max_surfaces < 1 || max_surfaces > 8) return fail("max_surfaces must be in 1..8");
  if (!(continuity_step_m > 0 && continuity_step_per_m2 >= 0)) return fail("continuity steps must be positive");
  if (min_neighbours < 0 || min_neighbours > 8) return fail("min_neighbours must be in 0..8");
  if (min_points < 4) return fail("min_points must be at least 4");
  if (max_candidates != 0 && max_candidates < 4 * min_points)
    return fail("max_candidates must be 0 or >= 4 * min_points");
  return true;
}

std::string toString(LiftStatus s) {
  switch (s) {
    case LiftStatus::ok: return "ok";
    case LiftStatus::invalid_box: return "invalid_box";
    case LiftStatus::out_of_image: return "out_of_image";
    case LiftStatus::no_valid_depth: return "no_valid_depth";
    case LiftStatus::too_few_points: return "too_few_points";
  }
  return "?";
}

FruitStatus toFruitStatus(LiftStatus s) {
  switch (s) {
    case LiftStatus::ok: return FruitStatus::ok;
    case LiftStatus::invalid_box: return FruitStatus::invalid_box;
    case LiftStatus::out_of_image: return FruitStatus::out_of_image;
    case LiftStatus::no_valid_depth: return FruitStatus::no_valid_depth;
    case LiftStatus::too_few_points: return FruitStatus::too_few_points;
  }
  return FruitStatus::not_fitted;
}

namespace {

// Refuses boxes that are not boxes or not of this image; sets out->box_clipped otherwise.
bool checkBox(const OrganizedCloud& cloud, const Box& b, FruitPoints* out) {
  if (!(std::isfinite(b.x0) && std::isfinite(b.y0) && std::isfinite(b.x1) && std::isfinite(b.y1)) || b.x1 <= b.x0 ||
      b.y1 <= b.y0) {
    out->status = LiftStatus::invalid_box;
    out->reason = "box must be finite with x1 > x0 and y1 > y0";
    return false;
  }
  // Far larger than the image is no detection of this image (and its pixel counts would
  // overflow): an apple filling the whole view still has a box near the image size.
  if (b.width() > 4.0 * cloud.width || b.height() > 4.0 * cloud.height) {
    out->status = LiftStatus::invalid_box;
    out->reason =
        "box is more than 4x the " + std::to_string(cloud.width) + "x" + std::to_string(cloud.height) + " image";
    return false;
  }
  out->box_clipped = {std::max(b.x0, 0.0), std::max(b.y0, 0.0), std::min(b.x1, double(cloud.width)),
                      std::min(b.y1, double(cloud.height))};
  const Box& c = out->box_clipped;
  if (c.x1 - c.x0 < 1 || c.y1 - c.y0 < 1) {
    out->status = LiftStatus::out_of_image;
    out->reason = "box lies outside the " + std::to_string(cloud.width) + "x" + std::to_string(cloud.height) + " image";
    return false;
  }
  return true;
}

// The candidate pixels on a grid of stride k: cell (gx, gy) is pixel (x0 + k gx, y0 + k gy);
// z holds each cell's depth (0 = not a candidate), zs the candidates' depths.
struct CandidateGrid {
  int x0 = 0, y0 = 0, k = 1, bw = 0, bh = 0;
  std::vector<float> z, zs;
};

// Candidates: pixels inside the inflated inscribed ellipse of the (unclipped) box b, on a grid
// coarse enough to hold about max_candidates valid pixels.
CandidateGrid sampleCandidates(const OrganizedCloud& cloud, const Box& b, const LiftOptions& o, FruitPoints* out) {
  const Box& c = out->box_clipped;
  const double ex = 0.5 * b.width() * o.box_inflate, ey = 0.5 * b.height() * o.box_inflate;
  const Eigen::Vector2d ctr = b.center();
  CandidateGrid g;
  g.x0 = static_cast<int>(std::floor(c.x0));
  g.y0 = static_cast<int>(std::floor(c.y0));
  const int x1 = static_cast<int>(std::ceil(c.x1)), y1 = static_cast<int>(std::ceil(c.y1));
  const double ellipse_px = 3.14159 * ex * ey;
  int k = o.max_candidates > 0 ? std::max(1, static_cast<int>(std::ceil(std::sqrt(ellipse_px / o.max_candidates)))) : 1;
  if (k > 1) {
    // Sparse depth (ToF in sunlight, stereo on foliage) leaves few valid pixels: size the grid
    // by the valid ones, measured on the coarse grid, so that sparse frames keep their points.
    long seen = 0, valid = 0;
    for (int y = g.y0; y < y1; y += k)
      for (int x = g.x0; x < x1; x += k) {
        const double dx = (x + 0.5 - ctr.x()) / ex, dy = (y + 0.5 - ctr.y()) / ey;
        if (dx * dx + dy * dy > 1) continue;
        ++seen;
        valid += cloud.valid(cloud.index(x, y));
      }
    if (seen > 0)
      k = std::max(1,
                   static_cast<int>(std::ceil(std::sqrt(ellipse_px * std::max(valid, 1L) / seen / o.max_candidates))));
  }
  g.k = out->stride = k;
  g.bw = (x1 - g.x0 + k - 1) / k, g.bh = (y1 - g.y0 + k - 1) / k;
  g.z.assign(static_cast<size_t>(g.bw) * g.bh, 0.0f);
  std::vector<double> dx2(static_cast<size_t>(g.bw));  // the ellipse test's x term per grid column
  for (int gx = 0; gx < g.bw; ++gx) {
    const double dx = (g.x0 + k * gx + 0.5 - ctr.x()) / ex;
    dx2[static_cast<size_t>(gx)] = dx * dx;
  }
  for (int gy = 0; gy < g.bh; ++gy) {
    const int y = g.y0 + k * gy;
    const double dy = (y + 0.5 - ctr.y()) / ey, dy2 = dy * dy;
    for (int gx = 0; gx < g.bw; ++gx) {
      const int x = g.x0 + k * gx;
      if (dx2[static_cast<size_t>(gx)] + dy2 > 1) continue;
      ++out->n_box_pixels;
      const size_t i = cloud.index(x, y);
      if (!cloud.valid(i) || cloud.xyz[i].z() > o.max_depth_m) continue;
      ++out->n_valid;
      g.z[static_cast<size_t>(gy) * g.bw + gx] = cloud.xyz[i].z();
      g.zs.push_back(cloud.xyz[i].z());
    }
  }
  return g;
}

// Depth windows: each spans the depth an apple can (max radius plus noise). Greedy: the window
// holding the most not-yet-covered points, then the next, up to max_surfaces. zs is sorted.
std::vector<std::pair<double, double>> depthWindows(const std::vector<float>& zs, const LiftOptions& o) {
  const size_t n = zs.size();
  auto windowLength = [&](double z0) {
    return o.max_radius_m + o.window_margin_m + o.continuity_step_per_m2 * z0 * z0;
  };
  std::vector<char> covered(n, 0);  // bytes, not bits: read once per point and window
  std::vector<std::pair<double, double>> windows;
  for (int w = 0; w < o.max_surfaces; ++w) {
    std::vector<size_t> uncovered_before(n + 1, 0);  // prefix counts of uncovered points
    for (size_t k = 0; k < n; ++k) uncovered_before[k + 1] = uncovered_before[k] + (covered[k] ? 0 : 1);
    size_t best = 0, best_start = n;
    for (size_t i = 0, j = 0; i < n; ++i) {  // window ends grow with i, so j only moves forward
      const double end = zs[i] + windowLength(zs[i]);
      while (j < n && zs[j] <= end) ++j;
      const size_t c = uncovered_before[j] - uncovered_before[i];
      if (!covered[i] && c > best) best = c, best_start = i;
    }
    if (best_start == n || static_cast<int>(best) < o.min_points) break;
    const double lo = zs[best_start], hi = lo + windowLength(lo);
    windows.emplace_back(lo, hi);
    for (size_t k = best_start; k < n && zs[k] <= hi; ++k) covered[k] = 1;
  }
  return windows;
}

// Continuity: a candidate with >= min_neighbours of its 8 grid neighbours at a similar depth
// joins the surface of its depth window (or the loose points outside every window).
void assignSurfaces(const OrganizedCloud& cloud, const CandidateGrid& g,
                    const std::vector<std::pair<double, double>>& windows, const LiftOptions& o, FruitPoints* out) {
  auto windowOf = [&](float v) {
    for (size_t w = 0; w < windows.size(); ++w)
      if (v >= windows[w].first && v <= windows[w].second) return static_cast<int>(w);
    return -1;
  };
  out->surfaces.resize(windows.size());
  for (size_t w = 0; w < windows.size(); ++w)
    out->surfaces[w].near_m = windows[w].first, out->surfaces[w].far_m = windows[w].second;
  const int k = g.k, bw = g.bw, bh = g.bh;
  for (int y = 0; y < bh; ++y)
    for (int x = 0; x < bw; ++x) {
      const float v = g.z[static_cast<size_t>(y) * bw + x];
      if (v <= 0) continue;
      const double step = k * (o.continuity_step_m + o.continuity_step_per_m2 * v * v);  // neighbours are k px away
      auto similar = [&](float u) { return u > 0 && std::abs(u - v) < step; };
      int near = 0;
      if (x > 0 && y > 0 && x + 1 < bw && y + 1 < bh) {  // all 8 neighbours inside the grid
        const float* above = &g.z[static_cast<size_t>(y - 1) * bw + x - 1];
        const float* here = above + bw;
        const float* below = here + bw;
        near = similar(above[0]) + similar(above[1]) + similar(above[2]) + similar(here[0]) + similar(here[2]) +
               similar(below[0]) + similar(below[1]) + similar(below[2]);
      } else {
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            if ((dx == 0 && dy == 0) || x + dx < 0 || y + dy < 0 || x + dx >= bw || y + dy >= bh) continue;
            near += similar(g.z[static_cast<size_t>(y + dy) * bw + x + dx]);
          }
      }
      if (near < o.min_neighbours) continue;
      const int w = windowOf(v);
      const size_t i = cloud.index(g.x0 + k * x, g.y0 + k * y);
      SurfacePoints& dst = w >= 0 ? out->surfaces[static_cast<size_t>(w)] : out->loose;
      dst.points.push_back(cloud.xyz[i].cast<double>());
      dst.pixels.emplace_back(g.x0 + k * x, g.y0 + k * y);
    }
}

// Surfaces under min_points join the loose points; the rest, largest first.
void dropThinSurfaces(const LiftOptions& o, FruitPoints* out) {
  for (auto it = out->surfaces.begin(); it != out->surfaces.end();) {
    if (static_cast<int>(it->points.size()) >= o.min_points) {
      ++it;
      continue;
    }
    out->loose.points.insert(out->loose.points.end(), it->points.begin(), it->points.end());
    out->loose.pixels.insert(out->loose.pixels.end(), it->pixels.begin(), it->pixels.end());
    it = out->surfaces.erase(it);
  }
  std::stable_sort(out->surfaces.begin(), out->surfaces.end(),
                   [](const SurfacePoints& a, const SurfacePoints& b) { return a.points.size() > b.points.size(); });
}

}  // namespace

FruitPoints liftDetection(const OrganizedCloud& cloud, const Detection2D& det, const LiftOptions& o) {
  std::string why;
  if (!o.IsValid(&why)) throw Error("lift options: " + why);
  FruitPoints out;
  if (!checkBox(cloud, det.box_px, &out)) return out;
  CandidateGrid grid = sampleCandidates(cloud, det.box_px, o, &out);
  if (out.n_valid == 0) {
    out.status = LiftStatus::no_valid_depth;
    out.reason = "no valid depth inside the box";
    return out;
  }
  std::sort(grid.zs.begin(), grid.zs.end());
  assignSurfaces(cloud, grid, depthWindows(grid.zs, o), o, &out);
  const size_t total = out.n_points();
  dropThinSurfaces(o, &out);
  if (out.surfaces.empty()) {
    out.status = LiftStatus::too_few_points;
    out.reason = std::to_string(total) + " surface points after filtering, no depth window with " +
                 std::to_string(o.min_points) + " or more";
  }
  return out;
}

}  // namespace pomona::cloud
