#pragma once
// Deterministic ray-cast renderer for Scene: colour, noisy depth from the camera model,
// the organized cloud, and per-apple truth measured on the rendered pixels.
#include <cstdint>
#include <string>
#include <vector>

#include "pomona/sim/scene.hpp"

namespace pomona::sim {

struct AppleTruth {
  std::string id;
  Eigen::Vector3d center_m;
  double radius_m = 0;
  Variety variety = Variety::red;
  int visible_px = 0;           // pixels where this apple is the nearest surface
  int silhouette_px = 0;        // pixels whose ray hits this apple's sphere at all
  double visible_fraction = 0;  // visible_px / silhouette_px
  Box box_px;                   // bounding box of the visible pixels (pixel edges); empty if none.
                                // With artefacts: as drawn on the colour image (misregistered, loose)
};

// Per-pixel label of the nearest surface.
enum class Surface : std::uint8_t { none, apple, leaf, branch, ground, hedge };

struct Rendered {
  Frame frame;                      // colour, noisy depth, intrinsics, organized cloud
  std::vector<AppleTruth> truth;    // one per scene apple, same order
  std::vector<float> true_depth_m;  // noise-free z per pixel (0 = none)
  std::vector<Surface> surface;     // nearest surface per pixel
  std::vector<int> object;          // index of that surface in its list (-1 none)
};

// noise_seed drives depth and colour noise (separately from the scene seed).
Rendered render(const Scene& scene, const CameraModel& camera, std::uint64_t noise_seed);

// The truth boxes of apples with at least min_visible_px visible pixels, as detections (ids
// carried): what a perfect detector would give.
std::vector<Detection2D> truthDetections(const std::vector<AppleTruth>& truth, int min_visible_px = 50);

}  // namespace pomona::sim
