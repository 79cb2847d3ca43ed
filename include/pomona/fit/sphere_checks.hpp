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
  int max_samples = 6000;          // pixels sampled (a regular grid) around the box
};

class VisibilityCheck : public SphereHypothesisCheck {
 public:
  // Samples the cloud on a regular grid over the box grown by the largest disc a plausible
  // sphere (max_radius_m) at the box's nearest depth could project to.
  VisibilityCheck(const OrganizedCloud& cloud, const Intrinsics& K, const Box& box, double nearest_z_m,
                  double max_radius_m, const VisibilityCheckOptions& options = {});
  bool admits(const Sphere& sphere) const override;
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
  Evidence evidence(const Sphere& sphere) const;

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
  SilhouetteConstraint box_;
  VisibilityCheckOptions o_;
};

}  // namespace pomona::fit
