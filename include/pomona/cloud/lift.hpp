#pragma once
// Lifting a 2D detection into the organized cloud: the points of the apple's own surface.
//
// Pixels inside the box's inscribed ellipse (inflated a little) with valid depth are kept.
// Their depths are split into up to max_surfaces depth windows, each as deep as an apple can
// be (the best-filled window first, then the best of what is left): the apple, a leaf in
// front of it, the trunk or ground behind. Points outside every window are dropped, and so
// are isolated pixels (speckle, flying pixels) by a grid-neighbour continuity test. Which
// window is the apple, and which of its points lie on the apple, is decided by the sphere
// fit's consensus (fit/sphere_fit.hpp; localize.hpp tries each window).
#include <string>
#include <vector>

#include "pomona/types.hpp"

namespace pomona::cloud {

struct LiftOptions {
  double box_inflate = 1.15;              // ellipse semi-axes = box half-sizes * this
  double max_depth_m = 4.0;               // farther points are ignored
  double max_radius_m = 0.065;            // largest plausible apple radius: sets the depth window
  double window_margin_m = 0.01;          // added to the window for depth noise
  int max_surfaces = 3;                   // depth windows kept, best-filled first
  double continuity_step_m = 0.006;       // neighbour depth step tolerated at 0 m ...
  double continuity_step_per_m2 = 0.012;  // ... plus this times z^2 (stereo noise grows with z^2)
  int min_neighbours = 2;                 // of 8, within the step, to keep a pixel
  int min_points = 20;                    // fewer: status too_few_points
  // Large (near) boxes are sampled on a pixel grid of stride k so that about this many
  // pixels with valid depth remain (counted on a coarse grid first, so sparse depth keeps
  // its points): the fit's accuracy is set by noise correlation long before then, and time
  // per apple stays bounded. 0 = every pixel.
  int max_candidates = 1500;
  bool IsValid(std::string* why) const;
};

enum class LiftStatus { ok, invalid_box, out_of_image, no_valid_depth, too_few_points };
std::string toString(LiftStatus s);
FruitStatus toFruitStatus(LiftStatus s);  // the same name

// The points of one depth window.
struct SurfacePoints {
  double near_m = 0, far_m = 0;         // window limits (z, metres)
  std::vector<Eigen::Vector3d> points;  // camera frame, metres
  std::vector<Eigen::Vector2i> pixels;  // pixel of each point
};

struct FruitPoints {
  LiftStatus status = LiftStatus::ok;
  std::string reason;                   // why, when not ok
  std::vector<SurfacePoints> surfaces;  // best-filled first; those under min_points dropped
  // Surface points in no kept window (an apple cut by a window edge continues here): the fit
  // may take them as inliers, never as samples.
  SurfacePoints loose;
  Box box_clipped;       // the box clipped to the image
  int stride = 1;        // pixel grid step used (see max_candidates)
  int n_box_pixels = 0;  // pixels inside the ellipse (sampled)
  int n_valid = 0;       // of those, with valid depth
  size_t n_points() const {
    size_t n = 0;
    for (const auto& s : surfaces) n += s.points.size();
    return n;
  }
  std::vector<Eigen::Vector3d> allPoints() const {  // every window's points, in window order
    std::vector<Eigen::Vector3d> all;
    for (const auto& s : surfaces) all.insert(all.end(), s.points.begin(), s.points.end());
    return all;
  }
};

// Bad boxes are a status (per detection); invalid options throw pomona::Error.
FruitPoints liftDetection(const OrganizedCloud& cloud, const Detection2D& detection, const LiftOptions& options = {});

}  // namespace pomona::cloud
