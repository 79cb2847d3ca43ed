#pragma once
// Rigid poses at the API boundary: building them from the numbers users type or store
// (translation in metres + unit quaternion, x y z w order), checking ones handed in, and the
// camera's pose in the arm base frame from a hand-eye result.
// Every check throws pomona::Error naming `field` and what was expected.
#include <optional>
#include <string>
#include <vector>

#include "pomona/calib/hand_eye.hpp"
#include "pomona/types.hpp"

namespace pomona {

// tx ty tz qx qy qz qw (metres; quaternion x y z w, normalised when within 1e-3 of unit
// length). Refuses non-finite values, a quaternion farther from unit length, and a
// translation longer than max_translation_m (a value in millimetres, most likely).
Pose poseFromXyzQuaternion(const std::vector<double>& tx_ty_tz_qx_qy_qz_qw, const std::string& field,
                           double max_translation_m = 50.0);

// Finite, last row 0 0 0 1, rotation orthonormal (|R^T R - I| within tolerance) with
// determinant +1. Files written with fewer digits pass a looser tolerance (hand-eye YAML: 1e-4).
void checkPose(const Pose& T, const std::string& field);
bool isRigid(const Pose& T, std::string* why = nullptr, double tolerance = 1e-6);

// The camera's pose in the base frame at capture:
//   eye-in-hand: T_base_camera = T_base_gripper * T_gripper_camera (the pose is required);
//   eye-to-hand: T_base_camera is the calibration itself (a gripper pose is refused: it does
//   not move the camera, and passing one usually means the mode is wrong).
// T_handeye is T_gripper_camera or T_base_camera respectively. The messages name the
// calibration and the pose as the caller calls them (a file, a command-line flag).
Pose cameraInBase(calib::HandEyeMode mode, const Pose& T_handeye, const std::optional<Pose>& T_base_gripper,
                  const std::string& calibration_name,
                  const std::string& pose_name = "the gripper pose at capture (T_base_gripper)");

}  // namespace pomona
