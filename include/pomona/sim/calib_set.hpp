#pragma once
// Synthetic hand-eye calibration sets with ground truth: board poses seen from varied
// viewpoints, the robot poses that produce them (eye-in-hand or eye-to-hand), noise on the
// robot poses, on the camera's board poses (pose-level sets, as in OpenCV's own hand-eye
// test) and on the corner pixels, and rendered board images for image-level sets.
#include <cstdint>
#include <string>
#include <vector>

#include "pomona/calib/board.hpp"
#include "pomona/calib/hand_eye.hpp"

namespace pomona::sim {

struct CalibSetOptions {
  calib::HandEyeMode mode = calib::HandEyeMode::eye_in_hand;
  int n_views = 10;
  double robot_rotation_noise_rad = 0.001;  // per axis, 1 sigma
  double robot_translation_noise_m = 0.001;
  double camera_rotation_noise_rad = 0.002;  // on the board pose before its corners are projected
  double camera_translation_noise_m = 0.005;
  double pixel_noise_px = 0.0;  // on each corner
  // The camera's board pose as a real camera gets it: PnP from the corners (true projection
  // plus pixel_noise_px), so its error is PnP's anisotropic one (depth worst); the camera
  // noise levels above are then unused.
  bool camera_pose_by_pnp = false;
  std::string camera = "realsense-d415";
  calib::BoardDefinition board{"chessboard", 9, 6, 0.03};
  std::uint64_t seed = 1;
  bool IsValid(std::string* why) const;
};

struct CalibSet {
  calib::HandEyeMode mode;
  Intrinsics K;
  calib::BoardDefinition board;
  Pose X_true, Y_true;  // T_gripper_camera / T_base_board, or T_base_camera / T_gripper_board
  std::vector<Pose> T_base_gripper_true;
  std::vector<Pose> T_camera_board_true;
  std::vector<calib::HandEyeView> views;  // noisy robot poses, noisy corners and board poses
};

CalibSet generateCalibSet(const CalibSetOptions& options);

// One more view of a set's truth: the gripper truly at T_base_gripper (a commanded pose), the
// noise of `options` (its mode, board and camera are the set's). For planning experiments.
calib::HandEyeView observeCalibView(const CalibSet& set, const Pose& T_base_gripper, const CalibSetOptions& options,
                                    std::uint64_t seed, const std::string& name);

// The board seen by K from T_camera_board: white border, black/white squares, grey background,
// 2x2 supersampled, Gaussian pixel noise (grey levels).
ColorImage renderBoardImage(const Intrinsics& K, const calib::BoardDefinition& board, const Pose& T_camera_board,
                            double noise_grey, std::uint64_t seed);

}  // namespace pomona::sim
