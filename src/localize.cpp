#include "pomona/localize.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

#include "pomona/cloud/box_looseness.hpp"
#include "pomona/cloud/fruit_colour.hpp"
#include "pomona/fit/sphere_checks.hpp"
#include "pomona/error.hpp"
#include "pomona/geometry.hpp"

namespace pomona {

bool LocalizeOptions::IsValid(std::string* why) const {
  std::string w;
  if (!lift.IsValid(&w)) {
    if (why) *why = "lift: " + w;
    return false;
  }
  if (!fit.IsValid(&w)) {
    if (why) *why = "fit: " + w;
    return false;
  }
  if (!visibility.IsValid(&w)) {
    if (why) *why = "visibility: " + w;
    return false;
  }
  if (!align.IsValid(&w)) {
    if (why) *why = "align: " + w;
    return false;
  }
  if (!colour.IsValid(&w)) {
    if (why) *why = w;
    return false;
  }
  if (!shape.IsValid(&w)) {
    if (why) *why = w;
    return false;
  }
  if (!size_prior.IsValid(&w)) {
    if (why) *why = w;
    return false;
  }
  if (!(box_radius_max_ratio >= 1 && box_radius_max_ratio < 1e6)) {
    if (why) *why = "box_radius_max_ratio must be >= 1";
    return false;
  }
  if (!(box_reading_sigma_x >= 0 && box_reading_sigma_x < 1 && box_reading_sigma_y >= 0 && box_reading_sigma_y < 1)) {
    if (why) *why = "box_reading_sigma_x and _y must be in [0, 1) (a fraction of the box's size; 0 = the edge model)";
    return false;
  }
  if (!(grow_to_admit_sigmas >= 0 && grow_to_admit_sigmas <= 10)) {
    if (why) *why = "grow_to_admit_sigmas must be in 0..10 (0 = off)";
    return false;
  }
  if (!(shrink_to_admit_share >= 0 && shrink_to_admit_share < 1)) {
    if (why) *why = "shrink_to_admit_share must be in [0, 1) (0 = off)";
    return false;
  }
  if (!(background_window_ratio >= 0 && background_window_ratio < 1e6)) {
    if (why) *why = "background_window_ratio must be >= 0 (0 = off)";
    return false;
  }
  const BoxAlignment& a = box_alignment;
  if (!(a.offset_px.allFinite() && a.width_ratio >= 0.5 && a.width_ratio <= 2 && a.height_ratio >= 0.5 &&
        a.height_ratio <= 2)) {
    if (why) *why = "box_alignment: offset must be finite and size ratios in 0.5..2";
    return false;
  }
  return true;
}

LocalizeOptions withRealFrameDefences(LocalizeOptions o) {
  const fit::VisibilityCheckOptions d;             // the defaults: 8 px past a band (real Azure Kinect
  o.visibility.band_search_px = d.band_search_px;  // frames: 5 px plus 1 px of mixed depth)
  o.visibility.no_depth_is_open = d.no_depth_is_open;
  o.visibility.edge_strip_px = d.edge_strip_px;
  o.visibility.skip_edge_pixels = d.skip_edge_pixels;
  o.silhouette_seeds = true;
  o.fuse_box_radius = true;
  o.box_sigma_from_colour = true;
  o.grow_to_admit_sigmas = LocalizeOptions{}.grow_to_admit_sigmas;
  o.shrink_to_admit_share = LocalizeOptions{}.shrink_to_admit_share;
  o.size_prior.enabled = true;
  o.colour.enabled = true;
  return o;
}

LocalizeOptions withoutRealFrameDefences(LocalizeOptions o) {
  o.visibility.band_search_px = 0;
  o.visibility.no_depth_is_open = false;
  o.visibility.edge_strip_px = 0;
  o.visibility.skip_edge_pixels = false;
  o.silhouette_seeds = false;
  o.fuse_box_radius = false;
  o.box_sigma_from_colour = false;
  o.grow_to_admit_sigmas = 0;
  o.shrink_to_admit_share = 0;
  o.size_prior.enabled = false;
  o.colour.enabled = false;  // the colour pass, its rescue and the box sizes from colour
  o.shape.enabled = false;
  return o;
}

double visibleFraction(const Sphere& s, const Intrinsics& K, size_t n_inlier_pixels) {
  // Expected silhouette: the ellipse inscribed in the sphere's exact image box, inside the image.
  const Box img = projectedBox(K, s);
  if (img.area() <= 0) return 0;
  const Eigen::Vector2d c = img.center();
  const double rx = img.width() / 2, ry = img.height() / 2;
  long expected = 0;
  const int x0 = std::max(0, static_cast<int>(std::floor(img.x0))),
            x1 = std::min(K.width - 1, static_cast<int>(std::ceil(img.x1)));
  const int y0 = std::max(0, static_cast<int>(std::floor(img.y0))),
            y1 = std::min(K.height - 1, static_cast<int>(std::ceil(img.y1)));
  // Per row, the pixels inside form one run (the test grows with |x - c.x| in floating point
  // too), found by bisection from the pixel nearest the centre: the count a test of every pixel
  // gives, in a few tests per row.
  if (x1 < x0) return 0;  // off the image sideways (and std::clamp below needs x0 <= x1)
  for (int y = y0; y <= y1; ++y) {
    const double dy = (y - c.y()) / ry, dy2 = dy * dy;  // pixel (x, y) is the ray K.ray({x, y})
    auto inside = [&](int x) {
      const double dx = (x - c.x()) / rx;
      return dx * dx + dy2 <= 1;
    };
    const int mid = static_cast<int>(std::clamp(std::round(c.x()), double(x0), double(x1)));
    if (!inside(mid)) continue;
    int lo = x0, hi = mid;  // the first inside pixel lies in [lo, hi]
    while (lo < hi) {
      const int m = lo + (hi - lo) / 2;
      if (inside(m))
        hi = m;
      else
        lo = m + 1;
    }
    const int first = lo;
    lo = mid, hi = x1;  // the last inside pixel lies in [lo, hi]
    while (lo < hi) {
      const int m = hi - (hi - lo) / 2;
      if (inside(m))
        lo = m;
      else
        hi = m - 1;
    }
    expected += lo - first + 1;
  }
  return expected > 0 ? std::min(1.0, static_cast<double>(n_inlier_pixels) / expected) : 0.0;
}

namespace {

// Pass 1 of localizeFruit: the image checks without the no-depth sides and the outline term,
// from the same grid as the full check of pass 2.
struct PlainChecks : fit::SphereHypothesisCheck {
  explicit PlainChecks(const fit::VisibilityCheck& c) : check(c) {}
  bool admits(const Sphere& s) const override { return check.admitsIgnoringNoDepthSides(s); }
  const fit::VisibilityCheck& check;
};

// An overshoot of a box outline side by more than this many sigmas of the box edge's error
// (VisibilityCheckOptions::edge_sigma_*) makes a first-pass fit a suspect for pass 2.
constexpr double kSuspectOvershootSigmas = 1.0;

// depthTellableSeeds: the largest inlier band, as a share of a seed's radius.
constexpr double kSeedBandShare = 0.5;

// The half-angles a box subtends across its middle, horizontally (x) and vertically (y): the
// angular radius of a sphere whose image the box holds, on each axis.
Eigen::Vector2d boxHalfAngles(const Intrinsics& K, const Box& box) {
  const Eigen::Vector2d c = box.center();
  auto angle = [&](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return std::acos(std::clamp(K.ray(a).normalized().dot(K.ray(b).normalized()), -1.0, 1.0));
  };
  return {0.5 * angle({box.x0, c.y()}, {box.x1, c.y()}), 0.5 * angle({c.x(), box.y0}, {c.x(), box.y1})};
}

// The radius of a sphere of angular radius theta whose front lies d away: with r = (d + r)
// sin(theta), r = d sin(theta) / (1 - sin(theta)).
double radiusAtFrontRange(double d, double sin_theta) { return d * sin_theta / (1 - sin_theta); }

// Spheres from the image where the depth alone is weak: the ray through the box's centre, the
// angular radius of the box's larger side (the one an occluder is less likely to have cut) at
// a few scales (loose boxes are larger than the fruit, cut ones smaller), and the range of the
// fruit's front from the window's points near the box centre (radiusAtFrontRange).
std::vector<Sphere> silhouetteSeeds(const Intrinsics& K, const Box& box, const std::vector<Eigen::Vector3d>& pts,
                                    const std::vector<Eigen::Vector2i>& px) {
  std::vector<Sphere> seeds;
  const Eigen::Vector2d c = box.center();
  const Eigen::Vector3d axis = K.ray(c).normalized();
  const double half = boxHalfAngles(K, box).maxCoeff();
  std::vector<double> range;
  for (size_t k = 0; k < pts.size(); ++k)
    if (std::abs(px[k].x() - c.x()) <= 0.2 * box.width() && std::abs(px[k].y() - c.y()) <= 0.2 * box.height())
      range.push_back(pts[k].norm());
  if (range.size() < 5) return seeds;
  std::nth_element(range.begin(), range.begin() + range.size() / 2, range.end());
  const double d = range[range.size() / 2];
  for (double scale : {0.9, 1.0, 1.1}) {
    const double sin_t = std::sin(std::atan(scale * std::tan(half)));
    if (!(half > 0 && sin_t < 0.9)) continue;
    const double r = radiusAtFrontRange(d, sin_t);
    seeds.push_back({axis * (d + r), r});
  }
  return seeds;
}

// depthCanTell: whether a sphere's front lies where the fit's inlier band (inlier_sigmas
// sigma(z) + floor) is under half its radius. depthTellableSeeds: the silhouette seeds that may
// join pass 1, where a failure may become a fit: those the depth can tell. There the depth's
// relief over the visible cap still tells a fruit from a leaf in front of it; in wider bands
// (passive stereo beyond about 1.2 m: ZED 2 at 1.8 m, 57 mm) a sphere sized to the box passes
// the checks on whatever surface the window holds, and seeded rescues of far, hidden fruit
// there were 45 mm off (median, docs/benchmarks.md).
bool depthCanTell(const Sphere& s, const fit::SphereFitOptions& fo) {
  const double front = s.center.norm() - s.radius;
  return fo.inlier_sigmas * fo.depth_noise.sigma(front) + fo.inlier_floor_m < kSeedBandShare * s.radius;
}

std::vector<Sphere> depthTellableSeeds(const std::vector<Sphere>& seeds, const fit::SphereFitOptions& fo) {
  std::vector<Sphere> kept;
  for (const Sphere& s : seeds)
    if (depthCanTell(s, fo)) kept.push_back(s);
  return kept;
}

// A refit of a fruit that the first pass read d away (centre and radius): the refit's
// covariance alone would claim to know which reading holds. d d^T, the spread between them,
// joins it (an error of the model, which the points' noise does not show: issue 12's 3-sigma
// coverage). Refits in turn (the colour pass, then pass 2) each measure from the first reading.
fit::SphereFitResult spreadOver(fit::SphereFitResult refit, const Sphere& first) {
  Eigen::Vector4d d;
  d << refit.sphere.center - first.center, refit.sphere.radius - first.radius;
  refit.model_spread = d * d.transpose();
  refit.covariance += refit.model_spread;
  refit.setSigmasFromCovariance();
  return refit;
}

// One fit's points: every lifted point and its pixel, and the window RANSAC samples from.
struct LiftedPoints {
  const std::vector<Eigen::Vector3d>& points;
  const std::vector<Eigen::Vector2i>& pixels;
  const std::vector<int>& window;
};

// The colour pass (LocalizeOptions::colour): where the colour image shows some of an ok fit's
// inliers to be of another colour than the fruit it fitted (the colour of its inliers inside
// the box; leaves against the rim, which a sphere grown past the fruit absorbs, are a minority
// there), the window is fitted again without them, from the fit itself and the seeds. Returns
// that fit where it is ok, with *kept the points it used (the others NaN); else nothing, and
// *kept untouched. The fit it revisits is ok or has drifted (localizeFruit); it never makes
// any other failure a fit: a fruit mostly hidden, whose box centre shows a leaf, would be
// fitted to whatever the colour left.
std::optional<fit::SphereFitResult> refitWithoutOtherColours(const OrganizedCloud& cloud, const Box& box,
                                                             const LiftedPoints& lifted, const fit::SphereFitResult& r,
                                                             const std::vector<Sphere>& seeds,
                                                             const fit::SphereHypothesisCheck& check,
                                                             const LocalizeOptions& o,
                                                             std::vector<Eigen::Vector3d>* kept) {
  const Eigen::Vector2d colour_offset = o.box_alignment.offset_px;  // depth pixel - colour pixel
  const cloud::FruitColour colour(cloud, box, colour_offset, lifted.pixels, r.inliers, o.colour);
  int lost = 0;  // the fit's inliers of another colour
  for (int i : r.inliers) lost += colour.otherColour(lifted.pixels[static_cast<size_t>(i)]);
  if (lost == 0 || lost < o.colour.min_refit_share * static_cast<double>(r.inliers.size())) return std::nullopt;
  const cloud::FruitColourSplit split = colour.split(lifted.pixels);
  if (!split.applied) return std::nullopt;
  std::vector<Eigen::Vector3d> without = lifted.points;
  for (size_t k = 0; k < without.size(); ++k)
    if (!split.keep[k]) without[k].setConstant(std::numeric_limits<double>::quiet_NaN());
  std::vector<Sphere> start = depthTellableSeeds(seeds, o.fit);
  start.push_back(r.sphere);
  fit::SphereFitResult refit = fit::fitSphere(without, o.fit, &lifted.pixels, &check, &lifted.window, &start);
  if (refit.status != fit::SphereFitStatus::ok) return std::nullopt;
  *kept = std::move(without);
  return refit;
}

// LocalizeOptions::grow_to_admit_sigmas: a fit the checks refused, though a hypothesis passed
// them, grown within its own sigma until they admit it (fit::growToAdmit); true when it was.
// Only where the depth can tell a fruit from a leaf (depthCanTell, as for the rescue): in wider
// bands the sigma is wide too, and a growth by it reads the box more than the fruit (RealSense at
// 1.0-1.6 m, 8 scenes, measured with the growth inside the rescue as well: without this test 6
// more fits and a diameter MAE of 5.3 -> 5.9 mm; with it 1 more fit and 5.7 mm). Not called
// inside the colour rescue, whose fits on the fruit-coloured points alone are looser (grown there
// too, the rescue test's 8 RealSense scenes under the sanitizers' arithmetic: 8 more fits,
// diameter MAE 3.7 -> 4.4 mm).
bool grownWhereRefused(const fit::SphereHypothesisCheck& check, const LocalizeOptions& o, fit::SphereFitResult& r) {
  if (!(o.grow_to_admit_sigmas > 0) || r.status != fit::SphereFitStatus::inconsistent || !r.hypothesis_admitted ||
      !depthCanTell(r.sphere, o.fit))
    return false;
  return fit::growToAdmit(check, o.grow_to_admit_sigmas, o.fit.max_radius_m, r);
}

// The colour rescue (FruitColourOptions::rescue_failures): a fit that failed (no sphere on the
// lifted points passes the image checks, the one that did grew out of them or to a radius
// bound, too few points agree with it) where the box holds points whose colour the surround
// does not hold. With the bands of no depth at every depth edge (issue 12: 5 px on real Azure
// Kinect frames), a fruit half hidden by leaves keeps a quarter of its pixels' depth, and the
// leaves in its depth window outnumber it two or three to one (the simulator,
// `silhouette_bands`: 121-398 of the fruit's points among 394-1087); RANSAC's samples then
// rarely hold only the fruit, and those that hold the leaves' surface are rightly refused. Those
// points alone are fitted (the others NaN) with pass 1's checks, from the silhouette seeds at
// their range; the fit is kept where it is ok and the depth can tell a fruit from a leaf at it.
// Returns it, with *kept the points it used. The colour is read through the frame's offset
// estimate: where that is off, leaf pixels beside the fruit read its colour (docs/benchmarks.md).
// fruitlike: the lifted points' indices unlikeSurround gives for the box (shared with the inner
// refit below, which needs the same).
std::optional<fit::SphereFitResult> rescueByColour(const Intrinsics& K, const Box& box, const LiftedPoints& lifted,
                                                   const std::vector<int>& fruitlike,
                                                   const fit::SphereHypothesisCheck& check, const LocalizeOptions& o,
                                                   std::vector<Eigen::Vector3d>* kept) {
  if (static_cast<int>(fruitlike.size()) < o.fit.min_points) return std::nullopt;
  std::vector<Eigen::Vector3d> only(lifted.points.size(),
                                    Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN()));
  std::vector<Eigen::Vector3d> pts;
  std::vector<Eigen::Vector2i> px;
  for (int i : fruitlike) {
    only[static_cast<size_t>(i)] = lifted.points[static_cast<size_t>(i)];
    if (!lifted.points[static_cast<size_t>(i)].allFinite()) continue;
    pts.push_back(lifted.points[static_cast<size_t>(i)]);
    px.push_back(lifted.pixels[static_cast<size_t>(i)]);
  }
  const std::vector<Sphere> seeds = depthTellableSeeds(silhouetteSeeds(K, box, pts, px), o.fit);
  fit::SphereFitResult rescued = fit::fitSphere(only, o.fit, &lifted.pixels, &check, &fruitlike, &seeds);
  if (rescued.status != fit::SphereFitStatus::ok || !depthCanTell(rescued.sphere, o.fit)) return std::nullopt;
  *kept = std::move(only);
  return rescued;
}

// FruitColourOptions::inner_refit_share: a drifted fit (its hypothesis admitted, its refinement
// refused by the checks) fitted again on the fruit-coloured points (unlikeSurround) inside the
// ellipse of that share of the box's half-sizes, the others NaN, with the full checks `check`
// from the seeds. At range the drift is as often inward as outward (issue 12, 1.0-1.6 m, Kinect:
// RANSAC's 32.6 mm sphere 1.7 mm from the truth refined to 27.3 mm, 8.6 mm off; another grown
// to 60 mm): the mixed depth at the outline bends the cap's edge away, the canopy pressed
// against it bends it near; neither lies inside. Returns the fit where it is ok and the depth
// can tell a fruit from a leaf at it (depthCanTell: far passive stereo's would pass on a leaf
// in front), with *kept the points it used.
std::optional<fit::SphereFitResult> refitInnerColour(const Box& box, const LiftedPoints& lifted,
                                                     const std::vector<int>& fruitlike,
                                                     const std::vector<Sphere>& seeds,
                                                     const fit::SphereHypothesisCheck& check, const LocalizeOptions& o,
                                                     std::vector<Eigen::Vector3d>* kept) {
  const Eigen::Vector2d c = box.center();
  const double ax = o.colour.inner_refit_share * box.width() / 2, ay = o.colour.inner_refit_share * box.height() / 2;
  std::vector<Eigen::Vector3d> inner(lifted.points.size(),
                                     Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN()));
  int n = 0;
  for (int i : fruitlike) {
    const Eigen::Vector2i& px = lifted.pixels[static_cast<size_t>(i)];
    const double u = (px.x() - c.x()) / ax, v = (px.y() - c.y()) / ay;
    if (u * u + v * v > 1 || !lifted.points[static_cast<size_t>(i)].allFinite()) continue;
    inner[static_cast<size_t>(i)] = lifted.points[static_cast<size_t>(i)];
    ++n;
  }
  if (n < o.fit.min_points) return std::nullopt;
  fit::SphereFitResult refit = fit::fitSphere(inner, o.fit, &lifted.pixels, &check, nullptr, &seeds);
  grownWhereRefused(check, o, refit);
  if (refit.status != fit::SphereFitStatus::ok || !depthCanTell(refit.sphere, o.fit)) return std::nullopt;
  *kept = std::move(inner);
  return refit;
}

// LocalizeOptions::background_window_ratio: is sphere s, fitted on the window `own`, behind the
// box's best-filled window `main` (its far end nearer than the sphere's front), which holds more
// than `ratio` times as many points, at least half of them inside the sphere's image?
bool behindTheBoxSurface(const Intrinsics& K, const Sphere& s, const cloud::SurfacePoints& main,
                         const cloud::SurfacePoints& own, double ratio) {
  if (!(static_cast<double>(own.points.size()) * ratio < static_cast<double>(main.points.size())) ||
      !(main.far_m < s.center.z() - s.radius))
    return false;
  const Box img = projectedBox(K, s);
  if (!(img.area() > 0)) return false;
  const Eigen::Vector2d c = img.center();
  const double ax = img.width() / 2, ay = img.height() / 2;
  size_t inside = 0;
  for (const Eigen::Vector2i& px : main.pixels) {
    const double u = (px.x() - c.x()) / ax, v = (px.y() - c.y()) / ay;
    inside += u * u + v * v <= 1;
  }
  return 2 * inside >= main.pixels.size();
}

// LocalizeOptions::fuse_box_radius: the radius the box reads for sphere s on each axis whose
// two sides the fruit's outline touches (sides: VisibilityCheck::touchSides bits): the sphere
// on s's centre ray with its front kept at s's range d (the depth measures it directly) whose
// image box (projectedBox) is as wide (as tall) as the box, its sides read in undistorted
// pixels at their midpoints. Solved exactly, not from the box's half-angle: off the optical
// axis the image of a sphere is an ellipse wider than its angular size says, and the half-angle
// reading of a wide-angle camera's edge fruit was 0.6 mm too large in radius (Azure Kinect,
// fruit beyond 17 degrees off axis, docs/benchmarks.md). Each side's error is the box edge's
// (edge_sigma_fraction of the size plus edge_sigma_px, 1 sigma), so an axis of w px reads its
// width to sqrt(2) that; or, where the frame measured it (rel_x, rel_y > 0:
// LocalizeOptions::box_reading_sigma_*), that fraction of the width, never under half a pixel
// per side; the radius's sigma is the width's over dw/dr there. The axes' readings combined by
// inverse variance; nothing (sigma 0) without a usable axis.
struct RadiusReading {
  double radius_m = 0, sigma_m = 0;
};
RadiusReading boxRadiusReading(const Intrinsics& K, const Box& box, const Sphere& s, unsigned sides,
                               const fit::VisibilityCheckOptions& vo, double rel_x, double rel_y) {
  RadiusReading out;
  const double d = s.center.norm() - s.radius;
  if (!(d > 0) || !(box.area() > 0)) return out;
  const Eigen::Vector3d u = s.center.normalized();
  const Eigen::Vector2d c = box.center();
  auto undistorted = [&](double x, double y) {
    const Eigen::Vector3d v = K.ray({x, y});
    return Eigen::Vector2d(K.fx * v.x() / v.z() + K.cx, K.fy * v.y() / v.z() + K.cy);
  };
  // The image size along the axis of the sphere of radius r with its front at d (0: none).
  auto imageSize = [&](double r, bool x_axis) {
    const Box b = projectedBox(K, {u * (d + r), r});
    return x_axis ? b.width() : b.height();
  };
  double info = 0, weighted = 0;
  auto read = [&](bool usable, bool x_axis, double half_angle, double measured) {
    if (!usable) return;
    const double size_px = x_axis ? (undistorted(box.x1, c.y()) - undistorted(box.x0, c.y())).x()
                                  : (undistorted(c.x(), box.y1) - undistorted(c.x(), box.y0)).y();
    const double sin_t = std::sin(half_angle);
    if (!(sin_t > 0 && sin_t < 0.9) || !(size_px > 0)) return;
    // Newton on the image size from the half-angle reading (within a few percent of it).
    double r = radiusAtFrontRange(d, sin_t), slope = 0;
    for (int it = 0; it < 6; ++it) {
      const double h = 1e-6 + 1e-4 * r, w = imageSize(r, x_axis);
      slope = (imageSize(r + h, x_axis) - imageSize(r - h, x_axis)) / (2 * h);
      if (!(w > 0) || !(slope > 0)) return;
      const double step = (w - size_px) / slope;
      r = std::max(0.5 * r, r - step);
      if (std::abs(step) < 1e-7) break;
    }
    const double rel = measured > 0 ? std::max(measured, std::sqrt(2.0) * 0.5 / size_px)
                                    : std::sqrt(2.0) * (vo.edge_sigma_fraction * size_px + vo.edge_sigma_px) / size_px;
    const double sigma = rel * size_px / slope;
    if (!(r > 0) || !(sigma > 0) || !std::isfinite(r + sigma)) return;
    info += 1 / (sigma * sigma);
    weighted += r / (sigma * sigma);
  };
  const Eigen::Vector2d half = boxHalfAngles(K, box);
  read((sides & 5u) == 5u, true, half.x(), rel_x);
  read((sides & 10u) == 10u, false, half.y(), rel_y);
  if (info > 0) out.radius_m = weighted / info, out.sigma_m = 1 / std::sqrt(info);
  return out;
}

}  // namespace

Fruit localizeFruit(const OrganizedCloud& cloud, const Intrinsics& K, const Detection2D& det, const LocalizeOptions& o,
                    cloud::FruitPoints* points_out, fit::SphereFitResult* fit_out, const Sphere* hint) {
  Fruit f;
  f.detection = det;
  f.id = det.id;
  Detection2D aligned = det;
  aligned.box_px = o.box_alignment.apply(det.box_px);
  cloud::FruitPoints pts = cloud::liftDetection(cloud, aligned, o.lift);
  f.n_points = static_cast<int>(pts.n_points());
  if (pts.status != cloud::LiftStatus::ok) {
    f.status = cloud::toFruitStatus(pts.status);
    if (points_out) *points_out = std::move(pts);
    return f;
  }
  // One RANSAC per depth window (best-filled first), each choosing inliers from all lifted
  // points, every hypothesis vetted against the box and the free space in the depth image.
  // The fit with the lowest robust cost over all lifted points wins, an ok status first.
  std::vector<Eigen::Vector3d> all;
  std::vector<Eigen::Vector2i> all_px;
  std::vector<std::vector<int>> window_idx;
  double nearest = std::numeric_limits<double>::infinity();
  for (const auto& sp : pts.surfaces) {
    window_idx.emplace_back();
    for (size_t k = 0; k < sp.points.size(); ++k) {
      window_idx.back().push_back(static_cast<int>(all.size()));
      all.push_back(sp.points[k]);
      all_px.push_back(sp.pixels[k]);
    }
    nearest = std::min(nearest, sp.near_m);
  }
  all.insert(all.end(), pts.loose.points.begin(), pts.loose.points.end());
  all_px.insert(all_px.end(), pts.loose.pixels.begin(), pts.loose.pixels.end());
  fit::VisibilityCheckOptions vo = o.visibility;
  vo.depth_noise = o.fit.depth_noise;
  const fit::VisibilityCheck check(cloud, K, pts.box_clipped, nearest, o.fit.max_radius_m, vo);
  // Pass 1: the image checks without the no-depth sides and the outline term, every depth
  // window competing; with silhouette_seeds, the box's seeds where the depth can tell a fruit
  // from a leaf join RANSAC's hypotheses (where the bands at depth edges shrink the visible cap,
  // random minimal samples may never draw a sphere the checks admit, though the true one passes).
  const PlainChecks plain(check);
  fit::SphereFitResult r;
  size_t chosen = 0;
  std::vector<Sphere> chosen_seeds;  // the chosen window's silhouette seeds, all of them (pass 2)
  const bool use_hint = hint && hint->center.allFinite() && std::isfinite(hint->radius) && hint->radius > 0;
  for (size_t w = 0; w < window_idx.size(); ++w) {
    const bool have_ok = w > 0 && r.status == fit::SphereFitStatus::ok;
    if (have_ok && static_cast<int>(window_idx[w].size()) * 2 < r.n_inliers) break;  // cannot win
    const auto& sp = pts.surfaces[w];
    std::vector<Sphere> seeds;
    if (o.silhouette_seeds) seeds = silhouetteSeeds(K, aligned.box_px, sp.points, sp.pixels);
    std::vector<Sphere> tellable = depthTellableSeeds(seeds, o.fit);
    if (use_hint) tellable.push_back(*hint);
    fit::SphereFitResult cand = fit::fitSphere(all, o.fit, &all_px, &plain, &window_idx[w], &tellable);
    if (cand.status == fit::SphereFitStatus::ok && w > 0 && o.background_window_ratio > 0 &&
        behindTheBoxSurface(K, cand.sphere, pts.surfaces[0], sp, o.background_window_ratio)) {
      cand.status = fit::SphereFitStatus::inconsistent;
      cand.reason = "the sphere lies behind the surface that fills the box (the background around the fruit)";
    }
    const bool cand_ok = cand.status == fit::SphereFitStatus::ok;
    if (w == 0 || (cand_ok && (!have_ok || cand.robust_cost < r.robust_cost)))
      r = std::move(cand), chosen = w, chosen_seeds = std::move(seeds);
  }
  Sphere first_reading = r.sphere;  // pass 1's (or a refit's or the rescue's): every refit's spread is measured from it
  std::vector<Eigen::Vector3d> kept;  // all, the points of another colour NaN (empty: none set aside)
  // A drifted fit: RANSAC's sphere passed the checks, its refinement left them, grown into the
  // canopy pressed against the fruit by the points it took from it (issue 12: 15 of the 17
  // RealSense failures with every artefact, 0.4-1.2 m, where the true sphere passes the checks).
  // The colour pass may tell those points apart; its refit is kept only where the depth can
  // tell a fruit from a leaf (depthCanTell: far passive stereo's refits were 20-33 mm off).
  const bool drifted =
      o.colour.refit_drifted && r.status == fit::SphereFitStatus::inconsistent && r.hypothesis_admitted;
  const LiftedPoints lifted{all, all_px, window_idx[chosen]};
  if (o.colour.enabled && (r.status == fit::SphereFitStatus::ok || drifted)) {
    std::vector<Eigen::Vector3d> without;
    auto recoloured = refitWithoutOtherColours(cloud, aligned.box_px, lifted, r, chosen_seeds, plain, o, &without);
    if (recoloured && (!drifted || depthCanTell(recoloured->sphere, o.fit))) {
      r = spreadOver(std::move(*recoloured), first_reading);
      kept = std::move(without);
    }
  }
  // The points of the fruit's colour (unlikeSurround), read once for the rescue and the inner refit.
  std::optional<std::vector<int>> fruitlike;
  auto fruitColoured = [&]() -> const std::vector<int>& {
    if (!fruitlike)
      fruitlike = cloud::unlikeSurround(cloud, aligned.box_px, o.box_alignment.offset_px, all_px, o.colour);
    return *fruitlike;
  };
  if (o.colour.enabled && o.colour.rescue_failures && r.status != fit::SphereFitStatus::ok) {
    std::vector<Eigen::Vector3d> only;
    if (auto rescued = rescueByColour(K, aligned.box_px, lifted, fruitColoured(), plain, o, &only)) {
      r = std::move(*rescued);
      first_reading = r.sphere;  // pass 1 read no fruit: the rescue is the first reading
      kept = std::move(only);
    }
  }
  // Still drifted (neither the colour pass nor the rescue mended it): the inner half of the box's
  // fruit colour.
  if (o.colour.enabled && o.colour.inner_refit_share > 0 && r.status == fit::SphereFitStatus::inconsistent &&
      r.hypothesis_admitted) {
    std::vector<Eigen::Vector3d> inner;
    if (auto refit = refitInnerColour(aligned.box_px, lifted, fruitColoured(), chosen_seeds, check, o, &inner)) {
      r = std::move(*refit);
      first_reading = r.sphere;  // pass 1 read no fruit: the refit is the first reading
      kept = std::move(inner);
    }
  }
  // Still refused, though a hypothesis passed (no refit above mended it): perhaps only too small
  // for the checks (LocalizeOptions::grow_to_admit_sigmas), grown within its own sigma.
  if (grownWhereRefused(plain, o, r)) first_reading = r.sphere;
  // Pass 2, the defences (withRealFrameDefences): a fit (pass 1's, or the colour pass's) whose
  // image overshoots a box side that is the fruit's outline, or that the no-depth sides refute,
  // is a sphere grown into the canopy where the no-depth band at the outline hid its overshoot
  // (issue 12). It is fitted again on its own depth window (without the points the colour pass
  // set aside) with the full checks, the outline term and the silhouette seeds, from those seeds
  // and itself; that fit replaces it where it is ok.
  // Only ok fits are revisited: pass 2 never makes a failure a fit (rescued with the outline
  // term, a fruit hidden behind leaves or far off would get a sphere on another surface squeezed
  // into its box), and it never chooses between windows (a far surface squeezed into the box
  // would win).
  const bool defended = vo.edge_strip_px > 0 || vo.band_search_px > 0 || vo.no_depth_is_open;
  if (defended && r.status == fit::SphereFitStatus::ok) {
    double over[4];
    check.outlineResiduals(r.sphere, check.outlineSides(r.sphere), over);
    const double worst = std::max({over[0], over[1], over[2], over[3]});
    const bool refuted = !check.admits(r.sphere);
    if (worst > kSuspectOvershootSigmas || refuted) {
      std::vector<Sphere> start = std::move(chosen_seeds);
      start.push_back(r.sphere);
      fit::SphereFitResult refined =
          fit::fitSphere(kept.empty() ? all : kept, o.fit, &all_px, &check, &window_idx[chosen], &start);
      if (refined.status == fit::SphereFitStatus::ok)
        r = spreadOver(std::move(refined), first_reading);
      else if (refuted && o.shrink_to_admit_share > 0 && !check.admitsOnSeenDepth(r.sphere))
        fit::shrinkToAdmit(check, o.shrink_to_admit_share, o.fit.min_radius_m,
                           r);  // LocalizeOptions::shrink_to_admit_share
    }
  }
  // The fruit's shape: the final ok fit refined to a spheroid about its axis, on the points it
  // used (without those the colour pass set aside).
  if (o.shape.enabled && r.status == fit::SphereFitStatus::ok)
    r = fit::refineSpheroid(kept.empty() ? all : kept, r, o.fit, o.shape, &all_px, &check);
  f.status = fit::toFruitStatus(r.status);
  if (r.status == fit::SphereFitStatus::ok) {
    f.center_m = r.sphere.center;
    f.radius_m = r.sphere.radius;
    f.depth_radius_m = r.sphere.radius;
    f.center_sigma_m = r.center_sigma_m;
    f.radius_sigma_m = r.radius_sigma_m;
    // The box's angular size joins the radius (LocalizeOptions::fuse_box_radius); the front
    // stays where the depth read it, so the centre moves along its ray by the change.
    // The fruit's flattening moves both readings alike (SphereFitOptions::flattening_rms): they
    // are weighed without it, and it joins the combined radius's variance after.
    const double shape_var = r.shape_spread(3, 3), depth_var = r.covariance(3, 3) - shape_var;
    // The depth's reading without the flattening, the jackknife's floor kept (the covariance is
    // the larger of the model's, flattening included, and the jackknife's).
    const double reading_var = std::max(depth_var, r.jackknife_variance(3));
    f.radius_reading_sigma_m = reading_var > 0 ? std::sqrt(reading_var) : 0;
    if (o.fuse_box_radius && !o.shape.enabled && depth_var > 0) {
      const RadiusReading box = boxRadiusReading(K, aligned.box_px, r.sphere, check.touchSides(r.sphere), vo,
                                                 o.box_reading_sigma_x, o.box_reading_sigma_y);
      const double ratio = box.radius_m / r.sphere.radius;
      // Only a box much larger than the fit is refused (two fruit in one box). A smaller one read
      // on axes whose sides are the fruit's own outline (touchSides: a box cut short by a leaf is
      // not read there) is the likelier reading: the depth's sphere grew into the canopy.
      if (box.sigma_m > 0 && ratio <= o.box_radius_max_ratio) {
        const double wd = 1 / depth_var, wb = 1 / (box.sigma_m * box.sigma_m);
        const double fused = (wd * r.sphere.radius + wb * box.radius_m) / (wd + wb);
        if (fused >= o.fit.min_radius_m && fused <= o.fit.max_radius_m) {
          f.center_m = withFrontKept(r.sphere, fused).center;
          // The depth's covariance knows nothing of the box: as for a refit (spreadOver), the
          // centre's spread is measured from the first reading, the fit's own covariance kept.
          const Eigen::Vector3d spread = *f.center_m - first_reading.center;
          const Eigen::Vector3d own = (r.covariance - r.model_spread).diagonal().head<3>().cwiseMax(0.0);
          f.center_sigma_m = (own + spread.cwiseAbs2()).cwiseSqrt();
          f.radius_m = fused;
          f.radius_sigma_m = std::sqrt(1 / (wd + wb) + shape_var);
          f.box_radius_m = box.radius_m;
          f.box_radius_sigma_m = box.sigma_m;
          if (reading_var > 0) f.radius_reading_sigma_m = 1 / std::sqrt(1 / reading_var + wb);
        }
      }
    }
    f.measured_radius_m = f.radius_m;
    f.measured_radius_sigma_m = f.radius_sigma_m;
    f.n_points = r.n_inliers;
    f.visible_fraction =
        visibleFraction({*f.center_m, f.radius_m}, K, static_cast<size_t>(r.n_inliers) * pts.stride * pts.stride);
    f.polar_ratio = r.polar_ratio;
    f.polar_ratio_sigma = r.polar_ratio_sigma;
    if (r.polar_ratio_sigma > 0) f.polar_axis = o.shape.axis_camera;
  }
  if (points_out) *points_out = std::move(pts);
  if (fit_out) *fit_out = std::move(r);
  return f;
}

std::vector<Fruit> localizeAligned(const OrganizedCloud& cloud, const Intrinsics& K,
                                   const std::vector<Detection2D>& dets, const LocalizeOptions& options,
                                   const LocalizePass& pass, BoxAlignment* alignment_out) {
  LocalizeOptions o = options;
  cloud::BoxLooseness looseness;
  o.box_alignment = sizedFromColour(cloud, dets, options, &looseness);
  if (o.box_sigma_from_colour && looseness.n_boxes > 0)
    o.box_reading_sigma_x = std::min(looseness.width_reading_sigma, 0.99),
    o.box_reading_sigma_y = std::min(looseness.height_reading_sigma, 0.99);
  std::vector<Fruit> fruits = pass(o, nullptr);
  if (fruits.size() != dets.size())
    throw Error("localizeAligned: the pass returned " + std::to_string(fruits.size()) + " fruits for " +
                std::to_string(dets.size()) + " detections (one per detection, in order)");
  LocalizeOptions used = o;
  const BoxAlignment residual = estimateBoxAlignment(fruits, K, o.box_alignment, o.align);
  if (worthRealigning(residual, o.align)) {
    used.box_alignment = o.box_alignment.followedBy(residual).limitedTo(o.align, K);
    const std::vector<Fruit> first = std::move(fruits);
    fruits = pass(used, &first);
  }
  applyFrameSizePrior(&fruits, o.size_prior);
  if (alignment_out) *alignment_out = used.box_alignment;
  return fruits;
}

BoxAlignment sizedFromColour(const OrganizedCloud& cloud, const std::vector<Detection2D>& dets,
                             const LocalizeOptions& o, cloud::BoxLooseness* looseness_out) {
  BoxAlignment a = o.box_alignment;
  if (!o.align.enabled || !o.align.sizes_from_colour || !o.colour.enabled || dets.empty()) return a;
  std::vector<Box> boxes;
  boxes.reserve(dets.size());
  for (const Detection2D& d : dets) {  // in the colour image: sized, not moved
    BoxAlignment size_only = a;
    size_only.offset_px.setZero();
    boxes.push_back(size_only.apply(d.box_px));
  }
  const cloud::BoxLooseness loose = cloud::estimateBoxLooseness(cloud, boxes, o.colour, o.align);
  if (looseness_out) *looseness_out = loose;
  a.width_ratio *= loose.width_ratio;
  a.height_ratio *= loose.height_ratio;
  a.width_ratio = std::min(a.width_ratio, o.align.max_size_ratio);
  a.height_ratio = std::min(a.height_ratio, o.align.max_size_ratio);
  return a;
}

std::vector<Fruit> localizeFruits(const OrganizedCloud& cloud, const Intrinsics& K,
                                  const std::vector<Detection2D>& dets, const LocalizeOptions& o,
                                  BoxAlignment* alignment_out) {
  std::string why;
  if (!o.IsValid(&why)) throw Error("localize options: " + why);
  if (!K.IsValid(&why)) throw Error("intrinsics: " + why);
  if (cloud.width != K.width || cloud.height != K.height)
    throw Error("cloud is " + std::to_string(cloud.width) + "x" + std::to_string(cloud.height) +
                " but intrinsics are " + std::to_string(K.width) + "x" + std::to_string(K.height));
  auto pass = [&](const LocalizeOptions& lo, const std::vector<Fruit>* previous) {
    std::vector<Fruit> out;
    out.reserve(dets.size());
    for (size_t i = 0; i < dets.size(); ++i) {
      const std::optional<Sphere> hint = previous ? depthSphere((*previous)[i]) : std::nullopt;
      out.push_back(localizeFruit(cloud, K, dets[i], lo, nullptr, nullptr, hint ? &*hint : nullptr));
      if (out.back().id.empty()) out.back().id = "d" + std::to_string(i);
    }
    return out;
  };
  return localizeAligned(cloud, K, dets, o, pass, alignment_out);
}

}  // namespace pomona
