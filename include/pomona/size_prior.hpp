#pragma once
// The frame's own fruit sizes as a prior on each fruit's radius (empirical Bayes).
//
// Where a fruit is partly hidden and far, neither its depth nor its box reads its size well:
// at 1.0-1.6 m on an Azure Kinect with every artefact of the simulator (issue 12), the fits
// whose box reads no size (one side of each axis cut short by a leaf) were 17 % of the fits
// and had a diameter MAE of 12 mm, biased +7 mm (a sphere grown into the hidden side). The
// apples of one tree in one frame are of one cultivar and stage; the fruit whose radius both
// the depth and the box read (Fruit::box_radius_sigma_m > 0) say how big they are. Each fruit's
// radius is combined with the mean of the *other* sized fruit by inverse variance: the sigma of
// its own readings (Fruit::radius_reading_sigma_m, scaled by readingScale) against their spread
// (the standard deviation of their radii, measurement error included, so the prior is never
// tighter than the frame shows), the move limited to that sigma (max_move_sigmas). A
// well-measured fruit barely moves; a poorly measured one moves most of the way. The centre
// moves along its ray by the change, the front staying where the depth read it (as for the
// box's reading). docs/benchmarks.md measures it.
#include <string>
#include <vector>

#include "pomona/types.hpp"

namespace pomona {

struct SizePriorOptions {
  bool enabled = true;
  // Fewest other sized fruit (ok, the box's reading joined) the prior needs; fewer: no prior.
  int min_sized = 4;
  // The prior's spread is at least this fraction of its mean: a frame whose few sized fruit
  // happen to agree must not pin the others to them (the apples of one tree vary by 8-12 % in
  // diameter, one standard deviation).
  double min_spread_fraction = 0.05;
  // The fruit's own sigma is scaled by how well the frame's depth and box readings agree with
  // the sigmas they claim (readingScale), bounded to [min_reading_scale, 1 / min_reading_scale]:
  // the fits' sigmas allow for artefacts a clean frame does not have, and a prior weighed
  // against such a sigma would pull a well-measured fruit towards the others.
  double min_reading_scale = 0.1;
  // No radius moves by more than this many of its own (scaled) sigmas: Efron and Morris's
  // limited translation (JASA 1972), which keeps most of the prior's gain over the frame while a
  // fruit far from the others (an unusually large apple, or a sphere fitted to something else)
  // keeps its own reading within that much. 0 = no limit.
  double max_move_sigmas = 1.0;
  bool IsValid(std::string* why) const;
};

// The prior for one fruit: the mean and spread of the other sized fruits' radii (0 = none).
struct SizePrior {
  double radius_m = 0, sigma_m = 0;
  int n_sized = 0;
};

// How far the frame's sized fruit's depth and box readings of their radius disagree, in units
// of the sigmas they claim: sqrt(median(z^2) / 0.4549), z = (depth - box) / sqrt(var_depth +
// var_box), the median of a chi-square with one degree of freedom being 0.4549; 1 with fewer
// than options.min_sized such fruit.
double readingScale(const std::vector<Fruit>& fruits, const SizePriorOptions& options);

// The prior each fruit of a frame gets (leaving itself out), in order; sigma 0 where too few
// other fruit are sized or the fruit has no fit.
std::vector<SizePrior> frameSizePriors(const std::vector<Fruit>& fruits, const SizePriorOptions& options);

// Combines each ok fruit's radius with its prior (frameSizePriors) in place: radius_m,
// radius_sigma_m and center_m change (center_sigma_m does not), measured_radius_m and
// measured_radius_sigma_m keep the radius before, size_prior_m / size_prior_sigma_m record the
// prior. Does nothing when !options.enabled.
void applyFrameSizePrior(std::vector<Fruit>* fruits, const SizePriorOptions& options);

}  // namespace pomona
