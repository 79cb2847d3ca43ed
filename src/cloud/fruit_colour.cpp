#include "pomona/cloud/fruit_colour.hpp"

#include <algorithm>
#include <cmath>
#include <optional>

#include <Eigen/LU>

namespace pomona::cloud {

bool FruitColourOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (!(centre_share > 0 && centre_share <= 1)) return fail("colour.centre_share must be in (0, 1]");
  if (!(ring_inner >= 1 && ring_outer > ring_inner && ring_outer <= 4))
    return fail("colour.ring_inner and ring_outer must satisfy 1 <= inner < outer <= 4 (box half-sizes)");
  if (max_ring_samples < 10 || max_ring_samples > 100000) return fail("colour.max_ring_samples must be in 10..100000");
  if (!(outlier_chi2 > 0 && outlier_chi2 < 1000)) return fail("colour.outlier_chi2 must be in (0, 1000)");
  if (min_brightness < 0 || min_brightness > 765) return fail("colour.min_brightness must be in 0..765");
  if (min_samples < 3) return fail("colour.min_samples must be >= 3");
  if (saturated_level < 1 || saturated_level > 256) return fail("colour.saturated_level must be in 1..256");
  if (!(colour_noise_levels > 0 && colour_noise_levels < 50))
    return fail("colour.colour_noise_levels must be in (0, 50) grey levels");
  if (!(max_removed_share > 0 && max_removed_share <= 1)) return fail("colour.max_removed_share must be in (0, 1]");
  if (!(min_refit_share >= 0 && min_refit_share <= 1)) return fail("colour.min_refit_share must be in [0, 1]");
  if (!(inner_refit_share >= 0 && inner_refit_share <= 1))
    return fail("colour.inner_refit_share must be in [0, 1] (0: off)");
  return true;
}

namespace {

// A pixel's chromaticity: (r, g) of depth pixel (x, y), its colour read at (x, y) - offset
// (whole pixels), and its channel sum; none where the colour lies off the image, is too dark or
// is clipped.
struct Chroma {
  Eigen::Vector2d c;
  int sum = 0;
};

// Clamped first: an offset past any image reads no colour at all, and rounds safely.
Eigen::Vector2i wholePixels(const Eigen::Vector2d& offset) {
  auto whole = [](double v) { return static_cast<int>(std::lround(std::clamp(v, -1e6, 1e6))); };
  return {whole(offset.x()), whole(offset.y())};
}

std::optional<Chroma> chromaAt(const OrganizedCloud& cloud, int x, int y, const Eigen::Vector2i& offset,
                               const FruitColourOptions& o) {
  const int cx = x - offset.x(), cy = y - offset.y();
  if (cx < 0 || cy < 0 || cx >= cloud.width || cy >= cloud.height) return std::nullopt;
  const auto& bgr = cloud.bgr[cloud.index(cx, cy)];
  const int sum = bgr[0] + bgr[1] + bgr[2];
  if (sum < std::max(o.min_brightness, 1)) return std::nullopt;
  // A clipped channel (a highlight, a sunlit patch) no longer holds the surface's colour.
  if (std::max({bgr[0], bgr[1], bgr[2]}) >= o.saturated_level) return std::nullopt;
  return Chroma{Eigen::Vector2d(bgr[2], bgr[1]) / sum, sum};
}

// Its noise: with independent noise of sigma grey levels on each channel, r = R / S has
// variance sigma^2 ((1 - r)^2 + 2 r^2) / S^2 (likewise g) and r, g covary by
// sigma^2 (3 r g - r - g) / S^2, so dark pixels scatter far more than bright ones.
Eigen::Matrix2d chromaNoise(const Chroma& ch, double sigma_levels) {
  const double r = ch.c.x(), g = ch.c.y(), k = sigma_levels * sigma_levels / (double(ch.sum) * ch.sum);
  Eigen::Matrix2d n;
  n << k * ((1 - r) * (1 - r) + 2 * r * r), k * (3 * r * g - r - g), k * (3 * r * g - r - g),
      k * ((1 - g) * (1 - g) + 2 * g * g);
  return n;
}

bool hasColour(const OrganizedCloud& c) { return !c.empty() && c.bgr.size() == c.xyz.size(); }

// Mean and covariance of the samples (their spread holds their own noise; a floor far below
// any camera's keeps a flat-coloured, noiseless image's model invertible).
ChromaModel modelOf(const std::vector<Eigen::Vector2d>& s) {
  ChromaModel m;
  m.n = static_cast<int>(s.size());
  if (s.empty()) return m;
  for (const auto& c : s) m.mean += c;
  m.mean /= static_cast<double>(s.size());
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (const auto& c : s) cov += (c - m.mean) * (c - m.mean).transpose();
  m.cov = cov / std::max<double>(1, static_cast<double>(s.size()) - 1) + 1e-8 * Eigen::Matrix2d::Identity();
  return m;
}

// Dichromatic reflection: a glossy fruit's pixel mixes its body colour with the light's (a
// highlight), so its chromaticity lies on the segment from the body colour towards the light's,
// taken as white (a white-balanced camera: (1/3, 1/3)). nearest(c): the point of that segment
// nearest c in the metric W, which stands for the fruit's colour at c.
struct BodyAndHighlight {
  BodyAndHighlight(const Eigen::Vector2d& body_colour, const Eigen::Matrix2d& W)
      : body(body_colour), d(Eigen::Vector2d::Constant(1.0 / 3) - body_colour), Wd(W * d), dd(d.dot(Wd)) {}
  Eigen::Vector2d nearest(const Eigen::Vector2d& c) const {
    return dd > 0 ? Eigen::Vector2d(body + std::clamp((c - body).dot(Wd) / dd, 0.0, 1.0) * d) : body;
  }
  Eigen::Vector2d body, d, Wd;
  double dd;
};

}  // namespace

ChromaModel surroundColour(const OrganizedCloud& cloud, const Box& box, const Eigen::Vector2d& colour_offset_px,
                           const FruitColourOptions& o) {
  if (!hasColour(cloud) || !(box.area() > 0)) return {};
  const Eigen::Vector2i offset = wholePixels(colour_offset_px);
  const Eigen::Vector2d c = box.center();
  const double hx = 0.5 * box.width(), hy = 0.5 * box.height();
  const double ox = o.ring_outer * hx, oy = o.ring_outer * hy;
  const int x0 = std::max(0, static_cast<int>(std::floor(c.x() - ox))),
            x1 = std::min(cloud.width - 1, static_cast<int>(std::ceil(c.x() + ox)));
  const int y0 = std::max(0, static_cast<int>(std::floor(c.y() - oy))),
            y1 = std::min(cloud.height - 1, static_cast<int>(std::ceil(c.y() + oy)));
  if (x1 < x0 || y1 < y0) return {};
  const double ring_area = 3.14159 * hx * hy * (o.ring_outer * o.ring_outer - o.ring_inner * o.ring_inner);
  const int step = std::max(1, static_cast<int>(std::ceil(std::sqrt(ring_area / o.max_ring_samples))));
  std::vector<Eigen::Vector2d> samples;
  for (int y = y0; y <= y1; y += step)
    for (int x = x0; x <= x1; x += step) {
      const double u = (x - c.x()) / hx, v = (y - c.y()) / hy, rho2 = u * u + v * v;
      if (rho2 < o.ring_inner * o.ring_inner || rho2 > o.ring_outer * o.ring_outer) continue;
      if (const auto ch = chromaAt(cloud, x, y, offset, o)) samples.push_back(ch->c);
    }
  if (static_cast<int>(samples.size()) < o.min_samples) return {};
  return modelOf(samples);
}

SurroundContrast::SurroundContrast(const OrganizedCloud& cloud, const Box& box, const Eigen::Vector2d& colour_offset_px,
                                   const FruitColourOptions& o)
    : cloud_(cloud), o_(o), surround_(surroundColour(cloud, box, colour_offset_px, o)),
      offset_(wholePixels(colour_offset_px)) {}

bool SurroundContrast::unlike(int x, int y) const {
  if (!valid()) return false;
  const auto ch = chromaAt(cloud_, x, y, offset_, o_);
  if (!ch) return false;
  const Eigen::Matrix2d S = surround_.cov + chromaNoise(*ch, o_.colour_noise_levels);
  const Eigen::Vector2d d = ch->c - surround_.mean;
  return d.dot(S.inverse() * d) > o_.outlier_chi2;
}

std::vector<int> unlikeSurround(const OrganizedCloud& cloud, const Box& box, const Eigen::Vector2d& colour_offset_px,
                                const std::vector<Eigen::Vector2i>& pixels, const FruitColourOptions& o) {
  std::vector<int> out;
  const SurroundContrast contrast(cloud, box, colour_offset_px, o);
  if (!contrast.valid()) return out;
  for (size_t k = 0; k < pixels.size(); ++k)
    if (contrast.unlike(pixels[k].x(), pixels[k].y())) out.push_back(static_cast<int>(k));
  return out;
}

FruitColour::FruitColour(const OrganizedCloud& cloud, const Box& box, const Eigen::Vector2d& colour_offset_px,
                         const std::vector<Eigen::Vector2i>& pixels, const std::vector<int>& fruit_points,
                         const FruitColourOptions& o)
    : cloud_(cloud), o_(o), offset_(wholePixels(colour_offset_px)) {
  reason_ = !o.enabled          ? "off"
            : !hasColour(cloud) ? "the cloud has no colour"
            : !(box.area() > 0) ? "the box is empty"
                                : "";
  if (!reason_.empty()) return;
  surround_ = surroundColour(cloud, box, colour_offset_px, o);
  if (surround_.n < o.min_samples) {
    reason_ = "too few bright pixels around the box";
    return;
  }
  const Eigen::Vector2d c = box.center();
  const double hx = o.centre_share * 0.5 * box.width(), hy = o.centre_share * 0.5 * box.height();
  std::vector<Eigen::Vector2d> centre;
  centre.reserve(fruit_points.size());
  for (int i : fruit_points) {
    if (i < 0 || static_cast<size_t>(i) >= pixels.size()) continue;
    const Eigen::Vector2i& p = pixels[static_cast<size_t>(i)];
    const double u = (p.x() - c.x()) / hx, v = (p.y() - c.y()) / hy;
    if (u * u + v * v > 1) continue;
    if (const auto ch = chromaAt(cloud, p.x(), p.y(), offset_, o)) centre.push_back(ch->c);
  }
  if (static_cast<int>(centre.size()) < o.min_samples) {
    reason_ = "too few points near the box centre";
    return;
  }
  fruit_ = modelOf(centre);
  // Once trimmed to its own 99 % ellipse: a leaf in front of the fruit within the same depth
  // window (a minority of the disc) does not widen the fruit's colour.
  std::vector<Eigen::Vector2d> trimmed;
  const Eigen::Matrix2d W = fruit_.cov.inverse();
  for (const auto& ch : centre)
    if ((ch - fruit_.mean).dot(W * (ch - fruit_.mean)) <= o.outlier_chi2) trimmed.push_back(ch);
  if (static_cast<int>(trimmed.size()) >= o.min_samples) fruit_ = modelOf(trimmed);
  W0_ = fruit_.cov.inverse();
}

bool FruitColour::otherColour(const Eigen::Vector2i& pixel) const {
  if (!valid()) return false;
  const auto ch = chromaAt(cloud_, pixel.x(), pixel.y(), offset_, o_);
  if (!ch) return false;
  // A pixel's noise only widens a model, which only shrinks the distance to it: a colour inside
  // the fruit's 99 % ellipse before the widening is inside after it (most points, decided here).
  const Eigen::Vector2d d0 = ch->c - BodyAndHighlight(fruit_.mean, W0_).nearest(ch->c);
  if (d0.dot(W0_ * d0) <= o_.outlier_chi2) return false;
  const Eigen::Matrix2d noise = chromaNoise(*ch, o_.colour_noise_levels);
  const Eigen::Matrix2d Sf = fruit_.cov + noise, Wf = Sf.inverse();
  const Eigen::Vector2d df = ch->c - BodyAndHighlight(fruit_.mean, Wf).nearest(ch->c);
  const double d2f = df.dot(Wf * df);
  if (d2f <= o_.outlier_chi2) return false;
  // ... and typical of the surround (inside its 99 % ellipse too): a colour that neither model
  // holds (a bicoloured apple's blush where the model saw only its ground colour) stays.
  const Eigen::Matrix2d Ss = surround_.cov + noise;
  const Eigen::Vector2d ds = ch->c - surround_.mean;
  const double d2s = ds.dot(Ss.inverse() * ds);
  if (d2s > o_.outlier_chi2) return false;
  // The surround's density above the fruit's: -d2s/2 - log|Ss|/2 > -d2f/2 - log|Sf|/2.
  return d2f - d2s > std::log(Ss.determinant() / Sf.determinant());
}

FruitColourSplit FruitColour::split(const std::vector<Eigen::Vector2i>& pixels) const {
  FruitColourSplit out;
  out.keep.assign(pixels.size(), 1);
  if (!valid()) return out.reason = reason_, out;
  int removed = 0;
  for (size_t k = 0; k < pixels.size(); ++k)
    if (otherColour(pixels[k])) out.keep[k] = 0, ++removed;
  if (removed > o_.max_removed_share * static_cast<double>(pixels.size())) {
    out.keep.assign(pixels.size(), 1);
    out.reason = "most points are not the centre's colour (the centre does not show the fruit)";
    return out;
  }
  out.applied = removed > 0;
  out.removed = removed;
  if (!out.applied) out.reason = "every point has the fruit's colour";
  return out;
}

}  // namespace pomona::cloud
