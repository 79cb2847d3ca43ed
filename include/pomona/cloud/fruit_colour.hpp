#pragma once
// Lifted points whose colour is not the fruit's (issue 12: canopy pressed against the fruit).
// Depth alone cannot tell a leaf lying against an apple's rim from the apple's own edge: both
// sit in the apple's depth window, and a sphere grown past the fruit absorbs the leaf's points
// (on real Azure Kinect frames 27-41 % of the lifted points lay outside the fruit's outline).
// The colour image can: per box, a model of the fruit's colour from a fit's inliers inside
// the box and a model of what surrounds the box from a ring of pixels outside it, both 2-D
// Gaussians in chromaticity (r, g) = (R, G) / (R + G + B), which shading does not move. A
// point is set aside only when its colour is an outlier of the fruit's model (beyond its 99 %
// ellipse, a highlight's mix of the fruit's colour with white allowed), lies inside the
// surround's 99 % ellipse, and the surround's model explains it better. Both models come from
// the frame itself, so a green apple among green leaves (models that overlap) keeps its points,
// and nothing is assumed about the variety or the light. Clipped and dark pixels, whose
// chromaticity says little, are always kept.
#include <string>
#include <vector>

#include <Eigen/Core>

#include "pomona/types.hpp"

namespace pomona::cloud {

struct FruitColourOptions {
  bool enabled = true;
  // The fruit's model: the fit's inliers inside the ellipse of this share of the box's
  // half-sizes about its centre: most of the fruit (a bicoloured apple's blush and its ground
  // colour both), short of the rim where leaves press against it.
  double centre_share = 0.8;
  // The surround's model: pixels in the elliptical ring between these multiples of the box's
  // half-size, outside it, sampled on a grid of at most max_ring_samples.
  double ring_inner = 1.15, ring_outer = 1.6;
  int max_ring_samples = 600;
  double outlier_chi2 = 9.21;  // chi-square, 2 degrees of freedom, 99 %: not the fruit's colour
  int min_brightness = 45;     // B + G + R below this: no usable chromaticity, the point is kept
  int saturated_level = 250;   // a channel at or above: clipped, no chromaticity, the point is kept
  int min_samples = 20;        // fewer for either model: nothing is set aside
  // The colour camera's noise, 1 sigma in grey levels per channel: each pixel is judged through
  // its own chromaticity noise, which grows as the pixel darkens (a fruit's shaded side).
  double colour_noise_levels = 3.0;
  // When more than this share of the points would go, the box centre is not showing the fruit
  // (a leaf in front of it): nothing is set aside.
  double max_removed_share = 0.5;
  // localizeFruit refits a fruit without the points set aside only when they are at least this
  // share of its fit's inliers: a few points of another colour barely move a fit (a highlight,
  // a neighbour's edge), and each refit costs as much as the fit.
  double min_refit_share = 0.05;
  // localizeFruit also revisits a drifted fit (fit::SphereFitResult::hypothesis_admitted: an
  // admitted hypothesis whose refinement grew out of the image checks, by the canopy's points it
  // took), where the depth can tell a fruit from a leaf; false: ok fits only (diagnosis).
  bool refit_drifted = true;
  // localizeFruit also searches a failed fit's points for the fruit's colour: where the fit on
  // the lifted points failed (a fruit half hidden by leaves that hold most of its box's depth:
  // no sphere passes the image checks), it fits the points whose colour the surround does not
  // hold (unlikeSurround), kept where ok and the depth can tell a fruit from a leaf. false:
  // failures stay.
  bool rescue_failures = true;
  // localizeFruit fits a drifted fit (see refit_drifted) that neither the colour pass nor the
  // rescue mended again on the points inside the ellipse of this share of the box's half-sizes
  // about its centre (0.7: half its area) whose colour the surround does not hold
  // (unlikeSurround), with the full image checks, from the silhouette seeds; kept where ok and
  // the depth can tell a fruit from a leaf. Inside, away from the rim, lie neither the mixed
  // depth at the outline nor the canopy pressed against the fruit that the drift took; the
  // colour keeps out a leaf in front. 0 = off.
  double inner_refit_share = 0.7;
  bool IsValid(std::string* why) const;
};

// A 2-D Gaussian in chromaticity.
struct ChromaModel {
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  Eigen::Matrix2d cov = Eigen::Matrix2d::Identity();
  int n = 0;  // samples it was estimated from (0: none)
};

// The surround's model: the ring outside `box` (depth image pixels), colour read at pixel -
// colour_offset_px (the depth-to-colour offset a BoxAlignment estimated; zero when aligned).
// n = 0 when the cloud has no colour or the ring holds too few bright pixels.
ChromaModel surroundColour(const OrganizedCloud& cloud, const Box& box, const Eigen::Vector2d& colour_offset_px,
                           const FruitColourOptions& options);

// Is a pixel's colour one the surround of a box does not hold (outside its 99 % ellipse,
// outlier_chi2, the pixel's own chromaticity noise included)? Dark and clipped pixels, whose
// colour says little, never are; nor is anything when the surround has no model (no colour, too
// few bright pixels around the box: valid() false). The cloud outlives it.
class SurroundContrast {
 public:
  SurroundContrast(const OrganizedCloud& cloud, const Box& box, const Eigen::Vector2d& colour_offset_px,
                   const FruitColourOptions& options);
  bool valid() const { return surround_.n > 0; }
  // Depth pixel (x, y), its colour read at (x, y) - colour_offset_px; false off the image.
  bool unlike(int x, int y) const;

 private:
  const OrganizedCloud& cloud_;
  FruitColourOptions o_;
  ChromaModel surround_;
  Eigen::Vector2i offset_;
};

// Indices of the pixels SurroundContrast finds unlike the surround. Unlike FruitColour it needs
// no fit: what sets these points apart is the surround alone, so a leaf in front of the box
// centre does not make itself the fruit's colour.
std::vector<int> unlikeSurround(const OrganizedCloud& cloud, const Box& box, const Eigen::Vector2d& colour_offset_px,
                                const std::vector<Eigen::Vector2i>& pixels, const FruitColourOptions& options);

struct FruitColourSplit {
  bool applied = false;    // false: nothing set aside (reason says why)
  std::string reason;      // when not applied
  std::vector<char> keep;  // per point: 1 = the fruit's colour or undecided, 0 = set aside
  int removed = 0;
};

// The fruit's colour against the surround's for one box: the fruit's model estimated from
// those of `fruit_points` (indices into pixels: a fit's inliers, say) inside the box's inner
// ellipse (centre_share), once trimmed to its own 99 % ellipse; the surround's from
// surroundColour with the same box and offset. The cloud outlives it.
class FruitColour {
 public:
  FruitColour(const OrganizedCloud& cloud, const Box& box, const Eigen::Vector2d& colour_offset_px,
              const std::vector<Eigen::Vector2i>& pixels, const std::vector<int>& fruit_points,
              const FruitColourOptions& options);
  bool valid() const { return fruit_.n > 0; }  // false: no models (reason says why); nothing is set aside
  const std::string& reason() const { return reason_; }
  const ChromaModel& fruit() const { return fruit_; }
  // Is depth pixel `pixel` of another colour than the fruit (the rule above)? False when not valid.
  bool otherColour(const Eigen::Vector2i& pixel) const;
  // Every pixel classified; nothing set aside when more than max_removed_share would be.
  FruitColourSplit split(const std::vector<Eigen::Vector2i>& pixels) const;

 private:
  const OrganizedCloud& cloud_;
  FruitColourOptions o_;
  ChromaModel surround_, fruit_;
  Eigen::Vector2i offset_;
  Eigen::Matrix2d W0_ = Eigen::Matrix2d::Identity();  // fruit_.cov's inverse
  std::string reason_;
};

}  // namespace pomona::cloud
