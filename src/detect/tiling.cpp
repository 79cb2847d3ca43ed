#include "pomona/detect/tiling.hpp"

#include <algorithm>
#include <cmath>

#include "pomona/error.hpp"

namespace pomona::detect {

TilingMode parseTilingMode(const std::string& n) {
  if (n == "off") return TilingMode::off;
  if (n == "auto") return TilingMode::automatic;
  if (n == "on") return TilingMode::always;
  throw Error("unknown tiling mode '" + n + "' (known: off, auto, on)");
}

std::string toString(TilingMode m) {
  switch (m) {
    case TilingMode::off: return "off";
    case TilingMode::automatic: return "auto";
    case TilingMode::always: return "on";
  }
  return "?";
}

bool TilingOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (tile_px < 0 || tile_px > 1 << 16) return fail("tile_px must be 0 (the network input side) or 1..65536");
  if (!(overlap >= 0 && overlap <= 0.75)) return fail("overlap must be in [0, 0.75]");
  if (!(min_scale_ratio > 0 && min_scale_ratio <= 1)) return fail("min_scale_ratio must be in (0, 1]");
  if (max_tiles < 1 || max_tiles > 4096) return fail("max_tiles must be in 1..4096");
  if (max_grown_side < 32 || max_grown_side > 4096 || max_grown_side % 32)
    return fail("max_grown_side must be a multiple of 32 in 32..4096");
  return true;
}

namespace {

// Starts of n tiles of side t over [0, length), evenly spread, the first at 0 and the last
// ending at length.
std::vector<int> tileStarts(int length, int t, double overlap) {
  if (length <= t) return {0};
  const double step = t * (1 - overlap);
  const int n = static_cast<int>(std::ceil((length - t) / step - 1e-9)) + 1;
  std::vector<int> starts(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i)
    starts[static_cast<size_t>(i)] = static_cast<int>(std::lround(double(i) * (length - t) / (n - 1)));
  return starts;
}

// A network side holding `px` image pixels' worth: rounded up to the stride 32, at least one
// stride. In doubles: px up to 2^31 times a scale must not overflow.
double roundUpToStride(double px) { return std::max(32.0, 32 * std::ceil(px / 32 - 1e-9)); }

// The passes before trimming (every input the configured one, but a grown pass's).
std::vector<DetectionPass> untrimmedPasses(int iw, int ih, int nw, int nh, const TilingOptions& o,
                                           bool model_takes_any_size) {
  const DetectionPass whole{0, 0, iw, ih, false};
  if (o.mode == TilingMode::off) return {whole};
  const int t = o.tile_px > 0 ? o.tile_px : std::min(nw, nh);
  if (iw <= t && ih <= t) return {whole};
  const double tile_scale = std::min(double(nw), double(nh)) / t;
  const double whole_scale = std::min(double(nw) / iw, double(nh) / ih);
  if (o.mode == TilingMode::automatic && whole_scale >= o.min_scale_ratio * tile_scale) return {whole};
  if (o.mode == TilingMode::automatic && o.grow_input && model_takes_any_size) {
    // The input that holds the whole image at the tile scale (the letterbox then pads under 32 px).
    const double gw = roundUpToStride(iw * tile_scale), gh = roundUpToStride(ih * tile_scale);
    if (gw <= o.max_grown_side && gh <= o.max_grown_side)
      return {{0, 0, iw, ih, false, static_cast<int>(gw), static_cast<int>(gh)}};
  }
  // Grow the tile (coarser, fewer tiles) until the count fits max_tiles.
  int side = t;
  std::vector<int> xs, ys;
  for (;;) {
    xs = tileStarts(iw, std::min(side, iw), o.overlap);
    ys = tileStarts(ih, std::min(side, ih), o.overlap);
    if (xs.size() * ys.size() <= static_cast<size_t>(o.max_tiles)) break;
    side = side + side / 4 + 1;
  }
  std::vector<DetectionPass> passes;
  for (int y : ys)
    for (int x : xs) passes.push_back({x, y, std::min(side, iw), std::min(side, ih), true});
  if (o.whole_image) passes.push_back(whole);
  return passes;
}

}  // namespace

std::vector<DetectionPass> planDetectionPasses(int iw, int ih, int nw, int nh, const TilingOptions& o,
                                               bool model_takes_any_size) {
  std::string why;
  if (!o.IsValid(&why)) throw Error("tiling options: " + why);
  if (iw < 1 || ih < 1 || nw < 1 || nh < 1) throw Error("tiling: image and network sizes must be positive");
  std::vector<DetectionPass> passes = untrimmedPasses(iw, ih, nw, nh, o, model_takes_any_size);
  if (!model_takes_any_size || !o.trim_padding) return passes;
  // The letterbox's scale, and an input cut to the pass's aspect at that scale: a 640 x 480
  // frame into 384 x 384 is 384 x 288, no padding rows to compute.
  for (DetectionPass& p : passes) {
    if (p.input_w > 0) continue;
    const double s = std::min(double(nw) / p.width, double(nh) / p.height);
    // At most the configured side (min after the stride's max: n may be under 32).
    auto cut = [&](int side, int n) { return static_cast<int>(std::min(double(n), roundUpToStride(side * s))); };
    const int w = cut(p.width, nw), h = cut(p.height, nh);
    if (w != nw || h != nh) p.input_w = w, p.input_h = h;
  }
  return passes;
}

bool cutByTileEdge(const Box& b, const DetectionPass& p, int iw, int ih, double m) {
  if (!p.is_tile) return false;
  return (p.x > 0 && b.x0 <= p.x + m) || (p.y > 0 && b.y0 <= p.y + m) ||
         (p.x + p.width < iw && b.x1 >= p.x + p.width - m) || (p.y + p.height < ih && b.y1 >= p.y + p.height - m);
}

}  // namespace pomona::detect
