#pragma once
// Bounds on what a file or a flag may ask Pomona to allocate or believe. Every reader checks
// the sizes a header declares against these before it allocates, with overflow-checked
// arithmetic, so a corrupt or hostile file gets a clear pomona::Error instead of a hang, an
// out-of-memory kill or a silent wrong answer. The defaults admit every real sensor and photo
// with room to spare; raise them (pomona --max-pixels ..., or your own InputLimits) for more.
#include <cstdint>
#include <string>

namespace pomona::io {

struct InputLimits {
  // Pixels of one image (colour, depth, board photo): 64 MP, e.g. 8000 x 8000. Default.
  std::int64_t max_image_pixels = 64'000'000;
  // Points of one PCD (organized or not): 64 M, e.g. merged LiDAR scans.
  std::int64_t max_cloud_points = 64'000'000;
  // Inner corners per board side: real boards have 4 to 30.
  int max_board_side = 100;
  // Detections in one detections JSON image entry.
  int max_detections = 10'000;
  // |translation| of a robot or camera pose, metres: a long-reach arm or gantry is a few metres;
  // anything larger is a unit mistake (millimetres) or a corrupt value.
  double max_pose_translation_m = 50.0;

  bool IsValid(std::string* why) const;
};

// Overflow-checked product of two non-negative sizes; false when it would exceed `limit`.
bool checkedProduct(std::int64_t a, std::int64_t b, std::int64_t limit, std::int64_t* out);

}  // namespace pomona::io
