#pragma once
// Per-view noise model of the hand-eye pose objective (private to the solver).
//
// A view's residual is r = [log(R_obs^T R_pred); t_pred - t_obs] with C_pred = X^-1 A Y, the
// board pose predicted from the robot pose, against the board pose the camera measured. Its
// covariance is a sum of terms whose shapes the geometry fixes and whose sizes the data give:
//   robot rotation    the gripper turning by Exp(w) swings the board through the lever arm
//                     (shape J_w J_w^T, numerical, at the current X and Y);
//   camera rotation   the board pose's own rotation error (rotation block);
//   translation       robot (base frame) and camera translation error: both isotropic once
//                     rotated into the camera frame, so one term (translation block);
//   PnP               sigma_px^2 (J^T J)^-1 of the view's corners: the anisotropic PnP error
//                     (depth worst), sized by the corners' own reprojection residual.
// The first three sizes are fitted to the residuals by non-negative least squares on the
// per-view outer products r r^T (moment matching with the leverage correction); the PnP size
// is measured from the corners. Whitening each view by its own covariance makes the pose
// objective the errors-in-variables maximum likelihood, and its inverse information the
// covariance of X and Y (bench_handeye compares it with the Cramér–Rao bound).
#include <vector>

#include <Eigen/Core>

#include "pomona/calib/hand_eye.hpp"

namespace pomona::calib::detail {

using Mat6 = Eigen::Matrix<double, 6, 6>;
using Vec6 = Eigen::Matrix<double, 6, 1>;

// The robot pose as it enters p_camera = X^-1 A Y p_board: A = T_base_gripper^-1 (eye-in-hand)
// or T_base_gripper (eye-to-hand).
inline Pose gripperMotion(HandEyeMode mode, const Pose& T_base_gripper) {
  return mode == HandEyeMode::eye_in_hand ? Pose(T_base_gripper.inverse()) : T_base_gripper;
}

Vec6 poseResidual(const Pose& X, const Pose& A, const Pose& Y, const Pose& C_obs);

// Unit-size covariance shapes of one view's residual.
struct ViewNoiseShapes {
  Mat6 robot_rotation, camera_rotation, translation, pnp;
};
ViewNoiseShapes viewNoiseShapes(const HandEyeView& view, HandEyeMode mode, const Pose& X, const Pose& Y,
                                const Intrinsics& K);

// Variances per axis (rad^2, m^2, px^2).
struct ViewNoiseLevels {
  double robot_rotation = 0, camera_rotation = 0, translation = 0, corner_px = 0;
  Mat6 covariance(const ViewNoiseShapes& s) const;
};

// Pooled per-coordinate variance of the corners against their own PnP pose (px^2), with the
// 6 pose parameters per view taken off the degrees of freedom.
double cornerVariance(const std::vector<HandEyeView>& views, const std::vector<bool>& use, const Intrinsics& K);

// Fits robot_rotation, camera_rotation and translation (>= 0) so that the shapes' sum matches
// residual outer products; scale_r, scale_t (rad, m) balance the units. dof_fraction: residual
// degrees of freedom over residual count (leverage). Returns false when nothing could be
// fitted (noise-free data, no corner term): then `levels` is left as it was. When the corner
// term explains the residuals by itself the three levels are 0.
bool fitNoiseLevels(const std::vector<Vec6>& residuals, const std::vector<ViewNoiseShapes>& shapes, double scale_r,
                    double scale_t, double dof_fraction, ViewNoiseLevels* levels);

// The same three levels by maximum likelihood (r_v ~ N(0, dof_fraction * S_v), Fisher scoring
// from the moment fit), with the terms the data support chosen by BIC among all subsets: a
// term is kept only when it raises the log-likelihood by more than log(6V) / 2. Without this a
// camera-rotation term that the PnP term already covers takes a share of the residual and
// blurs the whitening (issue 14: 1.22x Park with an accurate robot). floor: the diagonal
// added to every S_v (as the solver whitens). Returns false as fitNoiseLevels does.
bool fitNoiseLevelsSelected(const std::vector<Vec6>& residuals, const std::vector<ViewNoiseShapes>& shapes,
                            double scale_r, double scale_t, double dof_fraction, const Mat6& floor,
                            ViewNoiseLevels* levels);

}  // namespace pomona::calib::detail
