#include "pomona/cloud/box_looseness.hpp"

#include <algorithm>
#include <cmath>
#include <optional>

#include "util/robust_stats.hpp"

namespace pomona::cloud {

namespace {

constexpr int kMinBoxPx = 12;        // smaller boxes: a pixel is more than a tenth of the fruit
constexpr int kLines = 15;           // lines read across each axis of a box
constexpr double kLineSpan = 0.4;    // ... spread over this share of the box's middle
constexpr double kScanMargin = 0.1;  // each line starts this share of the box outside it
constexpr int kCoverSamples = 120;   // at most, over the inscribed ellipse (a share of a half)
constexpr int kRingSamples = 200;    // at most, for the surround's model (a frame-wide median)

// The gaps from a box's two sides on one axis to the fruit's colour, read along kLines lines
// across its middle: the median over lines of each side's gap, or nothing when fewer than half
// the lines find the colour. unlike(a, s): the pixel at a across the axis and s along it.
template <class Unlike>
std::optional<double> sideGap(double lo, double hi, double across_mid, double across_size, const Unlike& unlike) {
  std::vector<double> g0, g1;
  const double size = hi - lo, mid = 0.5 * (lo + hi);
  const int s_start = static_cast<int>(std::floor(lo - kScanMargin * size));
  const int s_end = static_cast<int>(std::ceil(hi + kScanMargin * size)) - 1;
  for (int t = 0; t < kLines; ++t) {
    const int a = static_cast<int>(std::floor(across_mid + kLineSpan * across_size * ((t + 0.5) / kLines - 0.5)));
    int first = -1, last = -1;
    for (int s = s_start; s < mid; ++s)  // inwards from each side, to the middle at most
      if (unlike(a, s)) {
        first = s;
        break;
      }
    for (int s = s_end; s >= mid; --s)
      if (unlike(a, s)) {
        last = s;
        break;
      }
    if (first < 0 || last < 0) continue;
    // A line off the middle crosses the fruit's outline on a shorter chord: half a chord at u
    // (the line's place across, in half-sizes) is sqrt(1 - u^2) of the half-size along.
    const double u = (a + 0.5 - across_mid) / (0.5 * across_size), chord = std::sqrt(std::max(0.1, 1 - u * u));
    g0.push_back(0.5 * size - (mid - first) / chord);
    g1.push_back(0.5 * size - (last + 1 - mid) / chord);
  }
  if (static_cast<int>(g0.size()) * 2 < kLines) return std::nullopt;
  return std::min(util::median(g0), util::median(g1));
}

}  // namespace

BoxLooseness estimateBoxLooseness(const OrganizedCloud& cloud, const std::vector<Box>& boxes,
                                  const FruitColourOptions& colour, const BoxAlignmentOptions& align) {
  BoxLooseness out;
  if (cloud.empty() || cloud.bgr.size() != cloud.xyz.size()) return out;
  std::vector<double> rw, rh;
  FruitColourOptions ring = colour;
  ring.max_ring_samples = std::min(colour.max_ring_samples, kRingSamples);
  for (const Box& b : boxes) {
    if (!(b.width() >= kMinBoxPx && b.height() >= kMinBoxPx)) continue;
    // Boxes cut by the image border are not the fruit's size.
    if (b.x0 <= 1 || b.y0 <= 1 || b.x1 >= cloud.width - 2 || b.y1 >= cloud.height - 2) continue;
    const SurroundContrast contrast(cloud, b, Eigen::Vector2d::Zero(), ring);
    if (!contrast.valid()) continue;
    // Mostly in view: the fruit's colour over enough of the box's inscribed ellipse.
    const Eigen::Vector2d c = b.center();
    const double hx = 0.5 * b.width(), hy = 0.5 * b.height();
    const int step = std::max(1, static_cast<int>(std::sqrt(3.14159 * hx * hy / kCoverSamples)));
    int inside = 0, fruit = 0;
    for (int y = static_cast<int>(b.y0); y < b.y1; y += step)
      for (int x = static_cast<int>(b.x0); x < b.x1; x += step) {
        const double u = (x + 0.5 - c.x()) / hx, v = (y + 0.5 - c.y()) / hy;
        if (u * u + v * v > 1) continue;
        ++inside;
        fruit += contrast.unlike(x, y);
      }
    if (inside == 0 || fruit < align.min_colour_cover * inside) continue;
    const auto gy = sideGap(b.y0, b.y1, c.x(), b.width(), [&](int x, int y) { return contrast.unlike(x, y); });
    const auto gx = sideGap(b.x0, b.x1, c.y(), b.height(), [&](int y, int x) { return contrast.unlike(x, y); });
    if (!gx || !gy) continue;
    const double fw = b.width() - 2 * *gx, fh = b.height() - 2 * *gy;
    if (!(fw > 0.5 * b.width() && fh > 0.5 * b.height())) continue;
    rw.push_back(b.width() / fw);
    rh.push_back(b.height() / fh);
  }
  if (static_cast<int>(rw.size()) < align.min_fits) return out;
  out.n_boxes = static_cast<int>(rw.size());
  // Per axis, read once: the median of the per-box ratios and their MAD about it.
  //  - The ratio, as BoxAlignment's estimates: the median where it stands out of the boxes'
  //    scatter (its standard error 1.253 * 1.4826 MAD / sqrt(n)), boxes only ever shrunk.
  //  - One box's reading after that ratio: its own scatter about the median and what the ratio
  //    left (the median's standard error; the part of the median it did not apply). Read from a
  //    handful of boxes, a MAD-based scale is itself uncertain (relative sd 1.167 / sqrt(n) for
  //    normal data): both scatter terms are taken at their upper 90 % bound, 1 + 1.28 of that.
  auto axis = [&](const std::vector<double>& v, double* ratio, double* reading_sigma) {
    const double m = util::median(v), mad = util::medianAbsoluteDeviation(v, m);
    const double se = util::medianStandardError(mad, v.size());
    const double applied = m - 1 > align.significance * se ? std::min(m, align.max_size_ratio) : 1.0;
    const double upper = 1 + 1.28 * 1.167 / std::sqrt(static_cast<double>(v.size()));
    // Relative to the fruit's size: box i reads r_i / applied of it.
    const double spread = upper * 1.4826 * mad / applied, common = upper * se / applied, left = m / applied - 1;
    *ratio = applied;
    *reading_sigma = std::sqrt(spread * spread + common * common + left * left);
  };
  axis(rw, &out.width_ratio, &out.width_reading_sigma);
  axis(rh, &out.height_ratio, &out.height_reading_sigma);
  return out;
}

}  // namespace pomona::cloud
