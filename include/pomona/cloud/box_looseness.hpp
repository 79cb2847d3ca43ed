#pragma once
// How much larger than their fruit a frame's boxes are, read from the colour image alone.
// Annotated and detected boxes are drawn loose (issue 12's real frames: 6 % wider and 12 % taller
// than the fruit), and a loose box lets the canopy pressed against its fruit into the lift, where
// a sphere grown into it fits it. The fits cannot tell: a grown fit looks like a tight box, so
// the size ratio estimated from them (BoxAlignment) stays near 1 while the growth and the
// looseness hide each other. The box and the colour image share their pixels, so the colour
// says it without any fit and whatever the colour-to-depth registration: in each box, the gap
// between each side and the first pixel of a colour its surround does not hold
// (cloud::SurroundContrast), read along lines across the box's middle, each line's half-chord
// scaled to the middle's (a line u half-sizes off the middle crosses the outline on a chord
// sqrt(1 - u^2) as long); per box the smaller of the two gaps on each axis (an occluder widens
// one, rarely both). The frame's ratio is the median over the boxes whose fruit is mostly in view
// (min_colour_cover of the box's inscribed ellipse holds the fruit's colour), kept where it
// stands out of the boxes' scatter as BoxAlignment's estimates do; boxes are only shrunk. A green
// fruit among leaves, a cloud without colour or too few boxes give no estimate (ratios 1).
#include <vector>

#include "pomona/box_alignment.hpp"
#include "pomona/cloud/fruit_colour.hpp"
#include "pomona/types.hpp"

namespace pomona::cloud {

struct BoxLooseness {
  double width_ratio = 1, height_ratio = 1;  // box size / fruit image size, >= 1 (1: no estimate)
  int n_boxes = 0;                           // boxes it was read from (0: none)
  // How well one box of this frame, resized by the ratio above, reads its fruit's image size,
  // as a fraction of that size (1 sigma; 0: no estimate): the boxes' own scatter about the
  // frame's ratio (1.4826 MAD of the per-box ratios, the colour's edge pixel included, so it
  // errs large) and the ratio's remaining error shared by every box (the median's standard
  // error, and the part of the median the ratio did not apply: all of it where the ratio stayed 1
  // as not standing out or below 1, the excess where it was capped at align.max_size_ratio).
  double width_reading_sigma = 0, height_reading_sigma = 0;
};

// boxes in the colour image's pixels (as detected, or resized about their centres by a carried
// alignment's ratios); options.min_fits, significance, max_size_ratio and min_colour_cover of
// align apply, and the colour rules of colour.
BoxLooseness estimateBoxLooseness(const OrganizedCloud& cloud, const std::vector<Box>& boxes,
                                  const FruitColourOptions& colour, const BoxAlignmentOptions& align);

}  // namespace pomona::cloud
