#include "pomona/io/input_limits.hpp"

#include <cmath>

namespace pomona::io {

bool InputLimits::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (max_image_pixels <= 0) return fail("max_image_pixels must be positive");
  if (max_cloud_points <= 0) return fail("max_cloud_points must be positive");
  if (max_board_side < 3) return fail("max_board_side must be >= 3");
  if (max_detections <= 0) return fail("max_detections must be positive");
  if (!(max_pose_translation_m > 0) || !std::isfinite(max_pose_translation_m))
    return fail("max_pose_translation_m must be positive and finite");
  return true;
}

bool checkedProduct(std::int64_t a, std::int64_t b, std::int64_t limit, std::int64_t* out) {
  if (a < 0 || b < 0) return false;
  if (a != 0 && b > limit / a) return false;
  const std::int64_t p = a * b;
  if (p > limit) return false;
  if (out) *out = p;
  return true;
}

}  // namespace pomona::io
