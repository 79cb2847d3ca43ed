#pragma once
// How a detector's boxes sit on the depth image. Colour and depth are registered imperfectly
// (real Azure Kinect frames: the depth-derived centre 6.5 px below the colour box centre in
// every unoccluded apple), and boxes are drawn loose or tight (annotated boxes 6 % wider and
// 12 % taller than the fruit). Both let the canopy that touches a fruit into its box, and a
// sphere grown into that canopy fits it (issue 12). Neither is known in advance for a camera or
// a detector, so both are estimated per frame from the fits the boxes did not cut short: the
// offset between each fitted sphere's image and its box, and the ratio of their sizes.
#include <optional>
#include <string>
#include <vector>

#include "pomona/geometry.hpp"
#include "pomona/types.hpp"

namespace pomona {

struct BoxAlignmentOptions;

struct BoxAlignment {
  Eigen::Vector2d offset_px = Eigen::Vector2d::Zero();  // fruit image centre - box centre, pixels
  double width_ratio = 1.0, height_ratio = 1.0;         // box size / fruit image size (estimates >= 1)
  int n_fits = 0;                                       // fits it was estimated from (0: identity)
  // The box moved onto the depth image and sized to the fruit.
  Box apply(const Box& box) const;
  // This alignment followed by `then` (estimated on boxes this one had already aligned).
  BoxAlignment followedBy(const BoxAlignment& then) const;
  // Offset at most options.max_offset_fraction of the image width, ratios in 1..max_size_ratio.
  BoxAlignment limitedTo(const BoxAlignmentOptions& options, const Intrinsics& K) const;
};

struct BoxAlignmentOptions {
  bool enabled = true;  // false: boxes are used as given
  int min_fits = 4;     // fewer usable fits: no estimate (identity)
  // Usable fit: status ok and a box between these shares of the sphere's image on both axes
  // (narrower: cut short by an occluder; wider: the fit, not the box, is off).
  double min_size_ratio = 0.85, max_size_ratio = 1.3;
  double max_offset_fraction = 0.05;  // of the image width: a larger median offset is refused
  // Each component is estimated only when its median is this many standard errors from no
  // change (fits grown into canopy or shifted by occlusion scatter; a frame-wide offset stands out).
  double significance = 3.0;
  // A second pass runs when the estimate moves a box by more than this (pixels) or resizes it
  // by more than min_ratio_change.
  double min_offset_px = 1.0;
  double min_ratio_change = 0.02;
  // Box sizes read from the colour image before the first pass (cloud/box_looseness.hpp): the
  // looseness the fits cannot see. Boxes count where at least min_colour_cover of their inscribed
  // ellipse shows a colour the surround does not hold (the fruit mostly in view).
  bool sizes_from_colour = true;
  double min_colour_cover = 0.5;
  bool IsValid(std::string* why) const;
};

// The image box of a fitted fruit: its sphere's (projectedBox), or a spheroid's (polar_ratio
// != 1) from its extents across the image's x and y; empty without a centre.
Box fruitImageBox(const Intrinsics& K, const Fruit& f);

// The sphere a fitted fruit's depth read, before the box's reading and the frame's size prior
// moved its radius (the front kept, as they keep it); nothing for a fruit without a centre.
std::optional<Sphere> depthSphere(const Fruit& fruit);

// From fruits fitted with boxes already aligned by `applied` (identity: as detected): the
// residual alignment (median offset and size ratio over the usable fits), or identity with
// n_fits = 0 when too few are usable.
BoxAlignment estimateBoxAlignment(const std::vector<Fruit>& fruits, const Intrinsics& K, const BoxAlignment& applied,
                                  const BoxAlignmentOptions& options = {});

// Whether `residual` changes boxes enough to refit them (options' min_offset_px, min_ratio_change).
bool worthRealigning(const BoxAlignment& residual, const BoxAlignmentOptions& options);

}  // namespace pomona
