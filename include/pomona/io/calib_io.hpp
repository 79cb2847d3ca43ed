#pragma once
// Hand-eye files (design.md): robot poses CSV (header image,tx,ty,tz,qx,qy,qz,qw; T_base_gripper
// in metres, quaternion x y z w) and the result YAML (OpenCV FileStorage).
#include <string>
#include <vector>

#include "pomona/calib/hand_eye.hpp"
#include "pomona/io/input_limits.hpp"

namespace pomona::io {

struct RobotPose {
  std::string image;
  Pose T_base_gripper = Pose::Identity();
  int line = 0;  // in the CSV, for messages
};

// Throws pomona::Error naming the file and row: wrong header, bad numbers, a quaternion whose
// norm is not 1 within 1e-3 (normalised when within), duplicate image names or duplicate poses.
// Refuses translations beyond limits.max_pose_translation_m, and one row far off the others
// (millimetres among metres).
std::vector<RobotPose> readPosesCsv(const std::string& path, const InputLimits& limits = {});

void writeHandEyeYaml(const std::string& path, const calib::HandEyeResult& result);
// The camera-to-arm transform of a result file: T_gripper_camera (eye-in-hand) or
// T_base_camera (eye-to-hand), with the mode.
struct HandEyeFile {
  calib::HandEyeMode mode = calib::HandEyeMode::eye_in_hand;
  Pose T = Pose::Identity();
};
HandEyeFile readHandEyeYaml(const std::string& path);

}  // namespace pomona::io
