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

// How to read the rows when they are not T_base_gripper in metres with x y z w quaternions.
struct PoseFileReading {
  bool inverted = false;         // rows are T_gripper_base: inverted on reading
  bool quaternion_wxyz = false;  // the qx,qy,qz,qw columns hold w x y z (a header
                                 // image,tx,ty,tz,qw,qx,qy,qz says so by itself)
  double unit_m = 1.0;           // metres per translation unit: 0.001 for millimetres
};

// Throws pomona::Error naming the file and row: wrong header, bad numbers, a quaternion whose
// norm is not 1 within 1e-3 (normalised when within), duplicate image names or duplicate poses.
// Refuses translations beyond limits.max_pose_translation_m, and one row far off the others
// (millimetres among metres).
std::vector<RobotPose> readPosesCsv(const std::string& path, const InputLimits& limits = {},
                                    const PoseFileReading& reading = {});

// Rows image,tx,ty,tz,qx,qy,qz,qw (T_base_gripper, metres, quaternion x y z w; 10 significant
// digits), the layout readPosesCsv reads; through a temporary file, renamed.
void writePosesCsv(const std::string& path, const std::vector<RobotPose>& poses);
// One such row, no newline (what `calibrate handeye --suggest` prints to paste into the file).
std::string posesCsvRow(const RobotPose& pose);

void writeHandEyeYaml(const std::string& path, const calib::HandEyeResult& result);
// The camera-to-arm transform of a result file: T_gripper_camera (eye-in-hand) or
// T_base_camera (eye-to-hand), with the mode.
struct HandEyeFile {
  calib::HandEyeMode mode = calib::HandEyeMode::eye_in_hand;
  Pose T = Pose::Identity();
  // The board's pose at calibration time: T_base_board (eye-in-hand) or T_gripper_board
  // (eye-to-hand), when the file has it.
  bool has_board = false;
  Pose T_board = Pose::Identity();
  double rms_reprojection_px = 0;  // of the calibration, 0 when absent
};
HandEyeFile readHandEyeYaml(const std::string& path);

}  // namespace pomona::io
