#pragma once
// Does a stored hand-eye calibration still hold? A fresh set of board views and robot poses is
// predicted through the stored X: board corners projected by X^-1 A Y against the corners
// seen. The board may have moved since calibration, so Y is re-estimated from the fresh views
// with X held (the mean of A_v^-1 X C_v), unless the caller says it has not moved; a drifted X
// still shows, because the views disagree on Y once the gripper turns between them.
#include <string>
#include <vector>

#include "pomona/calib/hand_eye.hpp"

namespace pomona::calib {

struct HandEyeCheckView {
  std::string name;
  double rms_px = 0;   // predicted against seen corners
  double mean_mm = 0;  // predicted corners against the PnP corners, 3D, camera frame
};

struct HandEyeCheck {
  std::vector<HandEyeCheckView> views;
  Pose Y = Pose::Identity();  // the board pose used (re-estimated or the stored one)
  bool board_refit = true;
  double median_rms_px = 0, median_mm = 0, max_rms_px = 0;
};

// X: T_gripper_camera (eye-in-hand) or T_base_camera (eye-to-hand). Y_stored: the stored board
// pose, or nullptr to re-estimate it. Throws on fewer than 2 views or malformed views.
HandEyeCheck checkHandEye(const std::vector<HandEyeView>& views, const Intrinsics& K, HandEyeMode mode, const Pose& X,
                          const Pose* Y_stored = nullptr);

}  // namespace pomona::calib
