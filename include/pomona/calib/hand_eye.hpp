#pragma once
// Hand-eye calibration from board views and robot poses, both setups:
//   eye-in-hand: camera on the gripper; unknowns X = T_gripper_camera, Y = T_base_board;
//                p_camera = X^-1 * T_base_gripper^-1 * Y * p_board
//   eye-to-hand: fixed camera; unknowns X = T_base_camera, Y = T_gripper_board;
//                p_camera = X^-1 * T_base_gripper * Y * p_board
// Closed-form start (cv::calibrateHandEye, Park-Martin, on the PnP board poses), then a
// Ceres joint refinement of X and Y over all views (see HandEyeObjective; Huber loss;
// intrinsics optionally refined with the reprojection objective). Covariance of X: with the
// pose objective the inverse information of the whitened problem scaled by the reduced
// chi-square; with the reprojection objective the cluster-robust (sandwich)
// estimate with views as clusters, since robot-pose error is shared by a view's corners. Outlier
// views are rejected one at a time and the problem re-solved (HandEyeOptions::outlier_chi2). A degeneracy check fails
// or warns when the motions cannot determine X.
#include <string>
#include <vector>

#include "pomona/geometry.hpp"
#include "pomona/types.hpp"

namespace pomona::calib {

enum class HandEyeMode { eye_in_hand, eye_to_hand };
HandEyeMode parseHandEyeMode(const std::string& s);  // "eye-in-hand" | "eye_in_hand" | "eye-to-hand" | ...
std::string toString(HandEyeMode m);                 // "eye_in_hand" | "eye_to_hand"

struct HandEyeView {
  std::string name;                           // image or row name, for reports
  Pose T_base_gripper = Pose::Identity();     // robot pose, metres
  std::vector<Eigen::Vector3d> board_points;  // board frame
  std::vector<Eigen::Vector2d> corners_px;    // observed, same order
  Pose T_camera_board = Pose::Identity();     // PnP of this view (initialisation)
};

// What the joint refinement minimises:
//   pose:         per view, the board pose predicted by X, the robot pose and Y against the
//                 PnP pose, whitened by the view's fitted noise covariance (robot rotation
//                 through the lever arm, board rotation, translation, PnP from the corners).
//                 Errors-in-variables maximum likelihood when the error is in
//                 the poses (robot repeatability, PnP), which dominates in practice: a
//                 robot's 0.001 rad at 0.5 m moves a board by ~1 px, more than corner noise.
//   reprojection: every corner's reprojection error (Huber). ML for pixel noise only; with
//                 pose error it is measurably worse (docs/benchmarks.md), kept for study.
enum class HandEyeObjective { pose, reprojection };

struct HandEyeOptions {
  HandEyeMode mode = HandEyeMode::eye_in_hand;
  HandEyeObjective objective = HandEyeObjective::pose;
  // Pose objective: starting per-view rotation and translation noise (OpenCV's test noise), and
  // the units the noise fit balances; the solver then fits a per-view noise model to its
  // residuals (HandEyeNoiseEstimate) and solves again with it.
  double view_rotation_sigma_rad = 0.002;
  double view_translation_sigma_m = 0.005;
  double huber_px = 1.0;           // robust loss scale on corner residuals
  bool refine_intrinsics = false;  // fx fy cx cy jointly (distortion kept)
  // Outlier views are rejected one at a time, worst first, until none is left.
  //   reprojection objective: a view with RMS > outlier_factor * median RMS (and > min_outlier_px);
  //   pose objective: first a far-off view, RMS > gross_outlier_factor * median (a view's RMS
  //   varies with its distance, so 3x is not yet an outlier; but while a far-off view is in,
  //   the fitted noise describes nothing); then a view whose squared whitened residual (6 dof,
  //   noise fitted without the view) exceeds outlier_chi2: 27.86 is the chi-square quantile a
  //   good view passes with probability 1 - 1e-4.
  // A kept view above outlier_factor * median (and min_outlier_px) is warned about.
  double outlier_chi2 = 27.86;
  double outlier_factor = 3.0;
  double gross_outlier_factor = 8.0;
  double min_outlier_px = 1.0;
  int min_views = 3;
  double min_rotation_rad = 0.09;    // largest relative rotation must exceed this (~5 deg)
  double min_axis_angle_rad = 0.17;  // relative rotation axes must spread by this (~10 deg)
  bool IsValid(std::string* why) const;
};

struct ViewResidual {
  std::string name;
  double rms_px = 0;
  bool used = true;
};

// Pose objective: the per-view noise the residuals show (per axis, 1 sigma), fitted with the
// solution: gripper rotation error (it swings the board through the lever arm), the board
// pose's own rotation error, translation error (robot and camera together), and the corners'
// scatter about their PnP pose, which sizes each view's anisotropic PnP term.
struct HandEyeNoiseEstimate {
  double robot_rotation_rad = 0, camera_rotation_rad = 0, translation_m = 0, corner_px = 0;
};

struct HandEyeResult {
  bool ok = false;
  std::string reason;   // when not ok
  bool solved = false;  // a solve ran (false: refused before, e.g. too few views); views' RMS are its
  HandEyeMode mode = HandEyeMode::eye_in_hand;
  Pose X = Pose::Identity();                                                     // T_gripper_camera or T_base_camera
  Pose Y = Pose::Identity();                                                     // T_base_board or T_gripper_board
  Pose X_initial = Pose::Identity();                                             // closed-form start
  Eigen::Vector3d sigma_rotation_rad = Eigen::Vector3d::Zero();                  // of X's rotation vector, 1 sigma
  Eigen::Vector3d sigma_translation_m = Eigen::Vector3d::Zero();                 // of X's translation, 1 sigma
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();  // (rotation vector, translation)
  double rms_reprojection_px = 0;
  HandEyeNoiseEstimate noise;  // fitted to the final residuals (either objective)
  std::vector<ViewResidual> views;
  int views_used = 0;
  std::vector<std::string> warnings;
  Intrinsics intrinsics;  // refined when asked, else the input
};

// OpenCV's closed-form solvers (cv::calibrateHandEye) on the views' robot and PnP board poses,
// for either setup (eye-to-hand by inverting the robot poses). The solver starts from Park;
// the benchmark compares all five.
enum class ClosedFormMethod { tsai, park, horaud, andreff, daniilidis };
Pose closedFormHandEye(const std::vector<HandEyeView>& views, HandEyeMode mode, ClosedFormMethod method);

HandEyeResult solveHandEye(const std::vector<HandEyeView>& views, const Intrinsics& K,
                           const HandEyeOptions& options = {});

// Rotation angle between two poses' rotations and distance between their translations.
double rotationError(const Pose& a, const Pose& b);
double translationError(const Pose& a, const Pose& b);
// Rotation vectors (geometry.hpp) parameterise the covariance.
using pomona::rotationFromVector;
using pomona::rotationVector;

}  // namespace pomona::calib
