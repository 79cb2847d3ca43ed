#pragma once
// The tests a sphere hypothesis must pass besides fitting the points (fitSphere calls them on
// every RANSAC candidate and refit): evidence the points alone do not carry.
//
// SilhouetteConstraint: the detection box against the sphere's projected box.
// VisibilityCheck: free-space test for an apple hypothesis: a sphere at c with radius r hides whatever lies
// behind it, so inside its projected disc the depth image may show the sphere itself or
// something in front of it (a leaf), never a surface clearly behind it. A leaf or a bigger
// "sphere" through leaf and apple fails this test; the true apple passes it however much of
// it is covered. And the sphere's own visible surface must lie inside the detection box,
// which rejects a nearer apple overlapping the box. Combined with the box test
// (fit::SilhouetteConstraint).
#include <string>
#include <vector>

#include "pomona/depth_noise.hpp"
#include "pomona/geometry.hpp"
#include "pomona/types.hpp"

namespace pomona::fit {

// A test every sphere hypothesis must pass (RANSAC candidates and the algebraic refit), for
// evidence the points alone do not carry: the detection box, the rest of the depth image.
class SphereHypothesisCheck {
 public:
  virtual ~SphereHypothesisCheck() = default;
  virtual bool admits(const Sphere& sphere) const = 0;
  // A soft silhouette term for the refinement, where the check knows the detection box: which
  // box sides are the fruit's own outline (bit k for side k: 0 left, 1 top, 2 right, 3 bottom),
  // judged for a sphere near `at`, and for a sphere the whitened overshoot of its image beyond
  // each of those sides (0 where it stays inside), into out[0..3]. None by default.
  virtual unsigned outlineSides(const Sphere& at) const {
    (void)at;
    return 0;
  }
  virtual void outlineResiduals(const Sphere& sphere, unsigned sides, double out[4]) const {
    (void)sphere, (void)sides;
    out[0] = out[1] = out[2] = out[3] = 0;
  }
};

// The detection box (of the visible part, or amodal) lies inside the bounding box of the
// apple's projected disc. Spheres that break this, such as a neighbouring apple in front
// whose surface fills a corner of the box, are not accepted.
struct SilhouetteConstraint : SphereHypothesisCheck {
  Intrinsics K;
  Box box_px;
  double tolerance_fraction = 0.15;  // of the box size, for loose detector boxes
  double tolerance_px = 3.0;
  bool admits(const Sphere& sphere) const override;
};

struct VisibilityCheckOptions {
  double inner_disc = 0.85;  // test only inside this share of the disc radius (edges are noisy)
  double margin_m = 0.01;    // "clearly behind": more than margin + noise_sigmas * sigma(z)
  double noise_sigmas = 3.0;
  DepthNoise depth_noise;         // as in SphereFitOptions
  double max_see_through = 0.15;  // largest share of tested pixels allowed behind the sphere
  // The box bounds the detected apple's visible part: a sphere whose own surface shows
  // (depth matches its front) well outside the box is some other object, such as a nearer
  // apple overlapping the box. Largest share of the sphere's surface pixels allowed outside
  // the box grown by box_grow (of its size, each side).
  double max_outside_box = 0.25;
  double box_grow = 0.15;
  // Two-sided silhouette: beyond each side of the box (grown by side_allowance of its size plus
  // side_allowance_px, for loose boxes and colour-depth misregistration) the sphere's disc
  // (side_disc of its radius) may only be where something nearer hides it. A side with at least
  // side_min_samples samples there, fewer than side_min_hidden of them hidden, refutes the
  // sphere: an apple's outline ends at the box unless an occluder cuts the box short. This is
  // what stops a sphere from growing into the canopy that touches the fruit.
  double side_disc = 0.95;
  double side_allowance = 0.05;
  double side_allowance_px = 3.0;
  int side_min_samples = 6;
  double side_min_hidden = 0.5;
  double hidden_margin_m = 0.002;  // "nearer": in front of the sphere by 3 sigma(z) + this
  // A side sample with no depth takes the first depth within this many pixels outwards (away
  // from the box): depth sensors leave a band without depth along depth edges (5 px plus 1 px
  // of mixed depth on real Azure Kinect frames, issue 12), which would otherwise hide what lies
  // beyond the fruit's outline exactly where a too-large sphere overshoots it. 0 = off
  // (localize.hpp's withoutRealFrameDefences).
  double band_search_px = 8.0;
  // A side sample with no depth there nor outwards counts as open (not hidden): what lies
  // beyond the fruit is out of range (sky, far rows), which nothing near enough to hide the
  // fruit would be (withoutRealFrameDefences turns it off).
  bool no_depth_is_open = true;
  int max_samples = 6000;  // pixels sampled (a regular grid) around the box
  // A pixel on a depth edge (a 4-neighbour more than edge_jump_m plus noise_sigmas * sigma(z)
  // away in depth) mixes the surfaces on either side of it (real Azure Kinect frames: about a
  // pixel of mixed depth at the end of the no-depth band at silhouettes; ToF flying pixels): it
  // reads behind a fruit's surface though nothing is seen through there. Such a pixel, behind
  // the sphere by less than its diameter, takes no part in the see-through test (issue 12: at
  // 1.0-1.6 m the mixed ring inside a fruit's band was 12-20 % of its disc, and the true sphere
  // was refused); a neighbour without depth does not make an edge (sparse depth leaves most
  // pixels next to one). false: every pixel counts (withoutRealFrameDefences).
  bool skip_edge_pixels = true;
  double edge_jump_m = 0.02;
  // The outline term (outlineSides, outlineResiduals): a box side is the fruit's outline unless
  // the strip outside it (the middle 60 % of the side; per row or column the first depth within
  // edge_strip_px outwards, past any no-depth band) shows something in front of the fruit
  // (nearer than its centre less half its radius, by 3 sigma(z) + hidden_margin_m) in at least
  // occluded_share of its samples. A strip with no depth at all is an outline (sky, far rows);
  // a side on the image's edge never is.
  // Beyond an outline side the sphere's image may reach by about the box edge's own error:
  // edge_sigma_fraction of the box size plus edge_sigma_px, 1 sigma (box jitter and looseness;
  // colour-depth offset left after the per-frame alignment). 0 edge_strip_px = no term
  // (withoutRealFrameDefences).
  double edge_strip_px = 12.0;
  double occluded_share = 0.3;
  // Where the box's size reads the fruit's (touchSides): a disc's outline touches its box side
  // only near the side's middle (within touch_span of the side's length from it, the outline
  // lies within 2 % of the radius from the side). There an occluder that cuts the box short
  // lies in front of the fruit; one beside the fruit elsewhere along the side does not cut it.
  // A side is the fruit's own extent unless at least touch_occluded_share of the strip's
  // samples within touch_span show something in front of the fruit.
  double touch_span = 0.1;
  double touch_occluded_share = 0.5;
  double edge_sigma_fraction = 0.04;
  double edge_sigma_px = 1.5;
  bool IsValid(std::string* why) const;
};

class VisibilityCheck : public SphereHypothesisCheck {
 public:
  // Samples the cloud on a regular grid over the box grown by the largest disc a plausible
  // sphere (max_radius_m) at the box's nearest depth could project to. The cloud outlives the
  // check.
  VisibilityCheck(const OrganizedCloud& cloud, const Intrinsics& K, const Box& box, double nearest_z_m,
                  double max_radius_m, const VisibilityCheckOptions& options = {});
  bool admits(const Sphere& sphere) const override;
  // admits() as with band_search_px 0 and no_depth_is_open off, from the same grid: the plain
  // check, with the no-depth sides' refutations left out (localizeFruit's first pass).
  bool admitsIgnoringNoDepthSides(const Sphere& sphere) const;
  // admits() as with no_depth_is_open off and band_search_px doubled (past the band at the
  // outline, as far again), from the same grid: only depth seen past the box's sides refutes.
  // A side without depth is open to admits(), but an occluder nearer than the sensor's least
  // range has none either (localize.hpp's shrink_to_admit_share: a RealSense fruit at 0.41 m, a
  // third hidden by a leaf inside the D415's 0.3 m, was refuted by admits() at its true size).
  bool admitsOnSeenDepth(const Sphere& sphere) const;
  struct Evidence {
    int tested = 0;                     // sampled pixels inside the inner disc
    int behind = 0;                     // ... clearly behind the sphere's front
    int on_surface = 0;                 // ... at the sphere's front, within noise
    int outside_box = 0;                // on_surface pixels outside the grown box
    int side_tested[4] = {0, 0, 0, 0};  // samples in the disc beyond the left, top, right, bottom side
    int side_hidden[4] = {0, 0, 0, 0};  // ... of them with something nearer in front
    int refutedSides(int min_samples, double min_hidden) const {
      int n = 0;
      for (int k = 0; k < 4; ++k) n += side_tested[k] >= min_samples && side_hidden[k] < min_hidden * side_tested[k];
      return n;
    }
    double seeThrough() const { return tested ? double(behind) / tested : 0.0; }
    double outsideBox() const { return on_surface ? double(outside_box) / on_surface : 0.0; }
  };
  Evidence evidence(const Sphere& sphere) const { return evidence(sphere, o_.band_search_px, o_.no_depth_is_open); }
  unsigned outlineSides(const Sphere& at) const override;
  void outlineResiduals(const Sphere& sphere, unsigned sides, double out[4]) const override;
  // The sides the fruit's own outline touches, for the box's reading of its size (localize.hpp,
  // fuse_box_radius): outlineSides' test on the strip's middle only (touch_span).
  unsigned touchSides(const Sphere& at) const;

 private:
  // The sampled pixels: a regular grid (every step_px_ pixels from (grid_x0_, grid_y0_)), one
  // depth per cell (0 where the cloud has none). A cell's ray is (ray_x_[col], ray_y_[row], 1)
  // when the lens has no distortion, else rays_[cell]: compact, so that building the grid
  // costs little next to the tests it serves.
  std::vector<float> z_;
  std::vector<double> ray_x_, ray_y_;
  std::vector<Eigen::Vector3d> rays_;  // only for distorted lenses
  int grid_x0_ = 0, grid_y0_ = 0, cols_ = 0, rows_ = 0;
  double step_px_ = 1;  // sample grid step
  // The first depth found from grid cell (row, col) outwards past the given side (0 left, 1 top,
  // 2 right, 3 bottom) within band_px; 0 when none.
  float depthOutwards(int row, int col, int side, double band_px) const;
  // Is pixel (x, y) on a depth edge (VisibilityCheckOptions::skip_edge_pixels)?
  bool onDepthEdge(int x, int y) const;
  const OrganizedCloud* cloud_;  // the cloud outlives the check (read for skip_edge_pixels)
  // With a side sample without depth read through the first depth within band_search_px
  // outwards (0: none), and counted open where there is none (no_depth_is_open; else hidden):
  // the options' own for admits(), other settings for the variants above.
  Evidence evidence(const Sphere& sphere, double band_search_px, bool no_depth_is_open) const;
  bool admits(const Sphere& sphere, double band_search_px, bool no_depth_is_open) const;
  // outlineSides and touchSides: the sides, off the image's edge, whose outline strip (its
  // samples within half_span of the side's length from its middle) shows something in front of
  // the fruit at `at` in under occluded_share of them, or no depth at all; none without a strip.
  unsigned unhiddenSides(const Sphere& at, double half_span, double occluded_share) const;
  SilhouetteConstraint box_;
  VisibilityCheckOptions o_;
  std::vector<float> strip_z_[4];  // depths in the strip outside each side (outlineSides)
  std::vector<float> strip_along_[4];  // ... each one's place along the side, a share of it from the middle
  unsigned image_edge_sides_ = 0;  // sides on the image's edge: cut by it, never an outline
};

}  // namespace pomona::fit
