#pragma once
// Locating apples in one frame: detections + organized cloud -> fitted fruits (camera frame).
// A robot controller usually calls Pipeline (pipeline.hpp), which runs this per frame.
// Stages (each readable on its own): lift (cloud/lift.hpp) -> sphere fit (fit/sphere_fit.hpp).
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "pomona/box_alignment.hpp"
#include "pomona/cloud/box_looseness.hpp"
#include "pomona/cloud/fruit_colour.hpp"
#include "pomona/cloud/lift.hpp"
#include "pomona/fit/sphere_checks.hpp"
#include "pomona/fit/sphere_fit.hpp"
#include "pomona/fit/spheroid_fit.hpp"
#include "pomona/size_prior.hpp"
#include "pomona/types.hpp"

namespace pomona {

struct LocalizeOptions {
  cloud::LiftOptions lift;
  fit::SphereFitOptions fit;
  // The image checks every hypothesis passes and the outline term (fit/sphere_checks.hpp); its
  // depth_noise is always fit.depth_noise.
  fit::VisibilityCheckOptions visibility;
  // Hypotheses from the box's angular size at the depth's range join RANSAC's: in the second
  // pass, and in the first where the depth noise can tell a fruit from a leaf (localize.cpp).
  bool silhouette_seeds = true;
  // A fit on a depth window behind the box's best-filled one, which holds more than this many
  // times its points, at least half of them inside the sphere's image (in front of it), is
  // refused: it is the background seen around a fruit whose own fit failed, hidden by that
  // fruit from every image check (0.3-1.3 m behind it in the simulator, status ok). A fruit
  // behind a leaf keeps its fit: the box of its visible part holds more of the fruit than of the
  // leaf (at 3, fruit 60-80 % hidden behind leaves were refused: docs/benchmarks.md). 0 = off.
  double background_window_ratio = 5.0;
  // The box's angular size joins the final ok fit's radius (localize.cpp, boxRadiusReading):
  // on each axis whose two box sides the fruit's outline touches (VisibilityCheck::touchSides),
  // the aligned box's half-angle at the fit's front range reads the radius, with the box
  // edge's error (visibility.edge_sigma_*) as its sigma; the two readings are combined with the
  // fit's by inverse variance, the centre moved along its ray so the front stays where the depth
  // put it. Where the visible cap is small and noisy (issue 12: a 5 px band on a 14 px fruit at
  // 1.5 m) the depth alone reads the radius to about 10 mm; near, its sigma is far under the
  // box's and the box barely moves it. A box more than box_radius_max_ratio times larger than
  // the fit (two fruit in one box) is not read; a smaller one is, however much smaller: its
  // axes' sides are the fruit's outline (a box cut short by a leaf is not read on that axis),
  // and the depth's sphere that far larger had grown into the canopy (issue 12 at 1.0-1.6 m:
  // refused below 1 / 1.5 until the twenty-second session, docs/benchmarks.md). Off with the
  // spheroid refinement (shape.enabled), whose box term already holds its axes.
  bool fuse_box_radius = true;
  double box_radius_max_ratio = 1.5;
  // The box's reading of the radius is only as good as the frame's boxes: the edge model
  // (visibility.edge_sigma_*) allows for loose, jittered annotations, and tight boxes read the
  // size far better than it says (issue 12's simulator: 0.1 of its sigma on boxes drawn on the
  // fruit's outline, 0.85 with every artefact). With box_sigma_from_colour, localizeAligned
  // measures it in each frame from the boxes' scatter against their fruit's colour
  // (cloud::BoxLooseness::width_reading_sigma: the fraction of the box's width and height one
  // box reads its fruit's image to) and sets box_reading_sigma_x / _y to it; 0 there (no
  // estimate: too few boxes, no colour contrast) keeps the edge model.
  bool box_sigma_from_colour = true;
  double box_reading_sigma_x = 0, box_reading_sigma_y = 0;
  // A fit the image checks refuse, though a RANSAC hypothesis passed them, may only be too
  // small for its box: the depth of a fruit's middle reads its curvature, which a flattened
  // fruit has tighter than its equator, and at range the no-depth band at the outline leaves
  // only the middle (issue 12: at 1.0-1.6 m with every artefact, a sixth of the Kinect
  // failures: fits 2-10 mm off, 25-27 mm for fruit of 30-33 mm, refused by the box test). Such
  // a fit is grown with its front kept, to at most this many of its radius sigmas (the
  // flattening allowance included: a growth the fit itself says its radius may be off by), and
  // the first size the checks admit is the fit (fit::growToAdmit; its move joins its covariance
  // on every axis). Tried last, where the colour refits and the rescue left the fit refused, and
  // inside the inner refit; never on a fit the checks admit, nor on a window behind the box's
  // best-filled one, nor where the depth cannot tell a fruit from a leaf. 0 = off.
  double grow_to_admit_sigmas = 2.0;
  // Pass 2 (the defences) refits a fit the full checks refuse; where that refit fails too, the
  // fit stayed ok until the twenty-third session, though the checks refute it: a sphere grown into
  // the canopy pressed against the fruit, whose overshoot of the fruit's outline the no-depth
  // band there hid from pass 1 (issue 12: at 1.0-1.6 m with every artefact, 47 of 666 ok Kinect
  // fits, each refitted alone; the 18 without a box reading every one too large, diameter bias
  // +27.5 mm; docs/benchmarks.md). Where depth seen
  // past the box's sides refutes it too (a side without depth is no evidence: an occluder nearer
  // than the sensor's least range has none), such a fit is shrunk with its front kept to the
  // largest size the full checks admit, down to this share of its radius (fit::shrinkToAdmit;
  // its move joins its covariance on every axis); where none is admitted it stays as it was
  // (made a failure instead, 1.3-1.6 % more of those Kinect fruit failed, 10.9 % on one seed of
  // three: the real set asks for a centre for 90 %). 0 = off.
  double shrink_to_admit_share = 0.5;
  // After the last pass, each fit's radius joins the frame's other sized fruit as a prior
  // (size_prior.hpp: empirical Bayes, the prior's mean and spread read from the frame; a fit
  // the depth and box read well barely moves). Needs the box's readings (fuse_box_radius).
  SizePriorOptions size_prior;
  // Points whose colour is not the fruit's (a leaf against its rim) are kept out of the fit
  // where the colour image tells them apart (cloud/fruit_colour.hpp); false: the colour image is
  // not used at all (nor for the box sizes, align.sizes_from_colour).
  cloud::FruitColourOptions colour;
  // Opt-in: the final ok fit refined to a spheroid about the fruit's axis (fit/spheroid_fit.hpp),
  // the radius reported the equatorial one (what a caliper measures) and Fruit::polar_ratio set.
  fit::SpheroidFitOptions shape;
  // Boxes are moved and resized by box_alignment before lifting (identity by default; a
  // Pipeline carries the last frame's estimate). align: the per-frame estimate of the rest.
  BoxAlignment box_alignment;
  BoxAlignmentOptions align;
  bool IsValid(std::string* why) const;
};

// One Fruit per detection, in order, ids carried through (or "d<index>" when empty), each with
// its detection as given. A fruit that cannot be fitted keeps its entry with a status saying
// why and no centre. Two passes when the boxes prove misaligned (localizeAligned);
// alignment_out (optional): the alignment the returned fits used.
std::vector<Fruit> localizeFruits(const OrganizedCloud& cloud, const Intrinsics& K,
                                  const std::vector<Detection2D>& detections, const LocalizeOptions& options = {},
                                  BoxAlignment* alignment_out = nullptr);

// The two passes of localizeFruits for callers that run the fits themselves (in parallel, say):
// size the detections' boxes from the colour image (sizedFromColour), fit every detection with
// that alignment, estimate the residual alignment from those fits, and when it is worth it
// (worthRealigning) fit again with the two composed. pass fits `detections` in order; previous
// is null in the first pass and the first pass's fruits (in order) in the second, whose depth
// spheres (depthSphere, box_alignment.hpp) it gives localizeFruit as hints: a fruit the first pass fitted is not
// lost only because its box moved by a few pixels (issue 12: at 1.0-1.6 m with every artefact, 3 %
// of the first pass's fits failed in the second, docs/benchmarks.md).
using LocalizePass = std::function<std::vector<Fruit>(const LocalizeOptions&, const std::vector<Fruit>* previous)>;
std::vector<Fruit> localizeAligned(const OrganizedCloud& cloud, const Intrinsics& K,
                                   const std::vector<Detection2D>& detections, const LocalizeOptions& options,
                                   const LocalizePass& pass, BoxAlignment* alignment_out = nullptr);

// options.box_alignment with the detections' looseness read from the colour image composed in
// (cloud/box_looseness.hpp: the boxes as options.box_alignment sizes them), where align.enabled,
// align.sizes_from_colour and colour.enabled (the colour image in use); as given otherwise or
// without an estimate. localizeAligned's first pass starts from it. looseness_out (optional):
// the estimate itself (n_boxes 0 where none was made).
BoxAlignment sizedFromColour(const OrganizedCloud& cloud, const std::vector<Detection2D>& detections,
                             const LocalizeOptions& options, cloud::BoxLooseness* looseness_out = nullptr);

// Issue 12's defences against real-frame artefacts, on by default: the first depth past a
// no-depth band beside a box side (and no depth there at all counted as open), the box outline
// term and hypotheses from the box's angular size. The first two act in a second pass on fits
// the first pass made that overshoot the box's outline or that the no-depth sides refute
// (spheres grown into the canopy), which never makes a failure a fit; the seeds also join the
// first pass where the depth noise is small enough to tell a fruit from a leaf (its inlier band
// under half the seed's radius). The colour pass (colour) refits an ok fit without its points
// of another colour than the fruit, before the second pass; also a fit that drifted (its
// hypothesis passed the checks, its refinement grew out of them), kept where the depth can tell
// a fruit from a leaf; and a fit that failed is tried once more on the points whose colour the
// box's surround does not hold (colour.rescue_failures), kept on the same terms; before the
// first pass the boxes are shrunk to the fruit's colour (align.sizes_from_colour); mixed pixels
// on depth edges are not taken as seen through (visibility.skip_edge_pixels). The
// spheroid refinement (shape) is opt-in and not one of them; withoutRealFrameDefences turns it
// off too. With every artefact of the
// simulator they cut the diameter bias by three quarters; docs/benchmarks.md.
// withRealFrameDefences sets them as the defaults do; withoutRealFrameDefences turns them off
// (the fit of the ninth session and before).
LocalizeOptions withRealFrameDefences(LocalizeOptions options);
LocalizeOptions withoutRealFrameDefences(LocalizeOptions options);

// A single detection, its box aligned by options.box_alignment; also returns the lifted points
// and the fit for inspection. hint (optional, camera frame): a sphere the fruit is expected near
// (an earlier pass's fit of it, say), one more hypothesis in each depth window's RANSAC: it
// becomes the fit only where the image checks admit it and it fits the points best.
Fruit localizeFruit(const OrganizedCloud& cloud, const Intrinsics& K, const Detection2D& detection,
                    const LocalizeOptions& options, cloud::FruitPoints* points = nullptr,
                    fit::SphereFitResult* fit = nullptr, const Sphere* hint = nullptr);

// Share of the fitted sphere's projected disc (inside the image) covered by inlier pixels.
double visibleFraction(const Sphere& sphere, const Intrinsics& K, size_t n_inlier_pixels);

}  // namespace pomona
