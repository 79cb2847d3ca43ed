#pragma once
// Core value types shared by every stage. Units: metres, radians; pixel fields say _px.
// Camera frame = optical frame (x right, y down, z forward, origin at the colour camera).
// Poses are Eigen::Isometry3d named T_a_b: p_a = T_a_b * p_b.
#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace pomona {

using Pose = Eigen::Isometry3d;  // always named T_target_source at use sites

// Pinhole camera with optional OpenCV (k1 k2 p1 p2 k3) distortion.
struct Intrinsics {
  int width = 0;                          // px
  int height = 0;                         // px
  double fx = 0, fy = 0, cx = 0, cy = 0;  // px
  std::array<double, 5> distortion{};     // k1 k2 p1 p2 k3; all zero = none

  bool hasDistortion() const;
  // True when sizes and focal lengths are positive and finite; else why.
  bool IsValid(std::string* why = nullptr) const;
  // Camera-frame point (z > 0) to pixel, distortion applied.
  Eigen::Vector2d project(const Eigen::Vector3d& p_camera) const;
  // Pixel and depth z (metres along the optical axis) to camera-frame point;
  // distortion is removed iteratively.
  Eigen::Vector3d unproject(const Eigen::Vector2d& px, double z) const;
  // Undistorted normalised ray direction (x/z, y/z, 1) of a pixel.
  Eigen::Vector3d ray(const Eigen::Vector2d& px) const;
};

// An axis-aligned image box, corners in pixels (x0 <= x1, y0 <= y1 when valid).
struct Box {
  double x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  double width() const { return x1 - x0; }
  double height() const { return y1 - y0; }
  double area() const { return width() > 0 && height() > 0 ? width() * height() : 0.0; }
  Eigen::Vector2d center() const { return {(x0 + x1) / 2, (y0 + y1) / 2}; }
};
double intersectionArea(const Box& a, const Box& b);  // square pixels; 0 when they do not overlap
double iou(const Box& a, const Box& b);

struct Detection2D {
  Box box_px;
  double score = 1.0;
  int class_id = 0;
  std::string class_name = "apple";
  std::string id;  // optional; carried through to results
};

// 8-bit BGR image, row-major, 3 bytes per pixel.
struct ColorImage {
  int width = 0, height = 0;
  std::vector<std::uint8_t> bgr;
  const std::uint8_t* at(int x, int y) const { return &bgr[3 * (static_cast<size_t>(y) * width + x)]; }
  std::uint8_t* at(int x, int y) { return &bgr[3 * (static_cast<size_t>(y) * width + x)]; }
  bool empty() const { return width <= 0 || height <= 0; }
};

// 16-bit depth aligned to colour: metres = raw * scale_m; raw 0 = no data.
struct DepthImage {
  int width = 0, height = 0;
  double scale_m = 0.001;
  std::vector<std::uint16_t> raw;
  std::uint16_t at(int x, int y) const { return raw[static_cast<size_t>(y) * width + x]; }
  double metres(int x, int y) const { return at(x, y) * scale_m; }
  bool empty() const { return width <= 0 || height <= 0; }
};

// Organized point cloud in the camera frame: one point per pixel, NaN where no depth.
struct OrganizedCloud {
  int width = 0, height = 0;
  std::vector<Eigen::Vector3f> xyz;              // metres
  std::vector<std::array<std::uint8_t, 3>> bgr;  // colour per point
  size_t index(int x, int y) const { return static_cast<size_t>(y) * width + x; }
  bool valid(size_t i) const { return std::isfinite(xyz[i].z()) && xyz[i].z() > 0; }
  size_t countValid() const;
  bool empty() const { return width <= 0 || height <= 0; }
};

// A cloud with no image grid (LiDAR, photogrammetry, views merged in one frame): points in
// metres in any frame, colour per point or none (bgr empty).
struct PointCloud {
  std::vector<Eigen::Vector3f> xyz;
  std::vector<std::array<std::uint8_t, 3>> bgr;  // empty, or one per point
  size_t size() const { return xyz.size(); }
};

// One camera frame: colour, aligned depth, intrinsics and (optionally) the organized cloud.
struct Frame {
  std::string source;  // where it came from (directory or file)
  ColorImage color;
  DepthImage depth;  // empty for a cloud-only (ZED-style) frame
  Intrinsics intrinsics;
  std::optional<OrganizedCloud> cloud;
  std::string sensor;  // depth sensor preset named by the input (pomona/depth_noise.hpp); "" = not said
};

// Why a detection did or did not become a located apple: ok, not_fitted (no stage ran), the
// lift's failures (invalid_box .. too_few_points, cloud/lift.hpp) and the fit's (too_few_points
// .. radius_out_of_bounds, fit/sphere_fit.hpp). Serialised as these names (results JSON, CSV).
enum class FruitStatus {
  ok,
  not_fitted,
  invalid_box,
  out_of_image,
  no_valid_depth,
  too_few_points,
  degenerate,
  inconsistent,
  not_converged,
  radius_out_of_bounds,
};
std::string toString(FruitStatus s);
// The status named `name`; throws pomona::Error listing the names when there is none.
FruitStatus parseFruitStatus(const std::string& name);

// A localised apple: what every stage adds up to. Fields match the results JSON.
struct Fruit {
  std::string id;
  Detection2D detection;
  FruitStatus status = FruitStatus::not_fitted;
  std::optional<Eigen::Vector3d> center_m;  // camera frame
  double radius_m = 0;
  Eigen::Vector3d center_sigma_m = Eigen::Vector3d::Zero();
  double radius_sigma_m = 0;
  double visible_fraction = 0;
  int n_points = 0;
  // The radius the depth fit read alone, and the box's reading of it with its sigma (0: none),
  // when the two were combined (LocalizeOptions::fuse_box_radius); else depth_radius_m equals
  // radius_m. The fused centre lies (radius_m - depth_radius_m) farther along its ray.
  double depth_radius_m = 0;
  double box_radius_m = 0, box_radius_sigma_m = 0;
  // The frame's size prior (size_prior.hpp, LocalizeOptions::size_prior) when it joined the
  // radius: the mean and spread of the other sized fruits' radii (sigma 0: none joined), and the
  // radius before it and its sigma (the depth's and the box's; radius_m and radius_sigma_m where
  // it did not join).
  // The centre moved along its ray by radius_m - measured_radius_m; fusion over frames fuses
  // each frame's measured readings (the prior would count once per view).
  double measured_radius_m = 0, measured_radius_sigma_m = 0;
  double size_prior_m = 0, size_prior_sigma_m = 0;
  // The sigma of the fruit's own readings of its radius (the depth's, with the box's where it
  // joined), without the error the fruit's unknown flattening adds (SphereFitOptions::
  // flattening_rms), which every reading of a size shares, the frame's other fruit too: what the
  // size prior weighs the fruit by. 0 = not known. Not serialised.
  double radius_reading_sigma_m = 0;
  // The fruit's shape (fit/spheroid_fit.hpp): polar / equatorial radius about its stem-calyx
  // axis (1 = a sphere; radius_m is the equatorial radius), and its sigma (0 = not estimated).
  double polar_ratio = 1;
  double polar_ratio_sigma = 0;
  Eigen::Vector3d polar_axis = -Eigen::Vector3d::UnitY();  // the axis of that shape (camera frame, unit)
  std::optional<Eigen::Vector3d> center_base_m;  // arm base frame, when a hand-eye result is given
  int cluster = -1;                              // -1 = noise / not clustered
  int pick_rank = -1;                            // -1 = not planned
  std::optional<bool> approach_clear;
  // The chosen approach corridor (planHarvest): travel direction (unit, camera frame; and in
  // the base frame when a hand-eye result is given), its cost (leaf voxels pushed through) and
  // what blocks it: "none", "leaves", "branch" or "fruit" (empty until planned).
  std::optional<Eigen::Vector3d> approach_dir_m;
  std::optional<Eigen::Vector3d> approach_dir_base;
  double approach_cost = 0;
  std::string blocked_by;
};

}  // namespace pomona
