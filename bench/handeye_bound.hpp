#pragma once
// Cramér–Rao bound on X for a pose-level hand-eye set: the smallest covariance any unbiased
// estimator of X can have, given the set's true geometry and its noise model. It tells how far
// below OpenCV's closed-form methods any method could go with the same 10 poses.
//
// Model (as sim::generateCalibSet draws it): per view the robot pose is observed as
// (R_B Exp(e_rr), t_B + e_rt) and the camera's board pose as (R_C Exp(e_cr), t_C + e_ct), each
// e zero-mean Gaussian with the given per-axis sigma. Linearising the view residual
// r = [log(R_Cobs^T R_Cpred); t_Cpred - t_Cobs], C_pred = X^-1 A(B) Y, around the truth gives
// r = J_theta d_theta + J_e e; the per-view residual covariance is S = J_e D J_e^T and the
// Fisher information of theta = (X, Y) is sum J_theta^T S^-1 J_theta (errors-in-variables
// with the true robot poses eliminated). X is perturbed as (R_X Exp(phi), t_X + tau), so |phi| is
// the rotation error angle and |tau| the translation error the benchmark reports.
#include <vector>

#include <Eigen/Dense>

#include "pomona/sim/calib_set.hpp"

namespace bench {

struct PoseNoise {
  double robot_rotation_rad, robot_translation_m, camera_rotation_rad, camera_translation_m;  // per axis, 1 sigma
};

// Covariance of a board pose estimated by PnP from corners with isotropic pixel noise sigma_px:
// sigma_px^2 (J^T J)^-1, J the corners' projection Jacobian for the perturbation
// (R Exp(phi), t + tau). Used for image-level sets, where the camera pose noise comes from PnP.
inline Eigen::Matrix<double, 6, 6> pnpCovariance(const pomona::Intrinsics& K, const pomona::Pose& T_camera_board,
                                                 const std::vector<Eigen::Vector3d>& board_points, double sigma_px) {
  Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
  for (const auto& P : board_points) {
    auto project = [&](const Eigen::Matrix<double, 6, 1>& p) {
      const Eigen::Vector3d q = T_camera_board.linear() * pomona::calib::rotationFromVector(p.head<3>()) * P +
                                T_camera_board.translation() + p.tail<3>();
      return Eigen::Vector2d(K.fx * q.x() / q.z() + K.cx, K.fy * q.y() / q.z() + K.cy);
    };
    Eigen::Matrix<double, 2, 6> J;
    for (int k = 0; k < 6; ++k) {
      Eigen::Matrix<double, 6, 1> dk = Eigen::Matrix<double, 6, 1>::Zero();
      dk[k] = 1e-6;
      J.col(k) = (project(dk) - project(-dk)) / 2e-6;
    }
    H += J.transpose() * J;
  }
  return sigma_px * sigma_px * H.inverse();
}

// Covariance bound of X's (rotation perturbation phi, translation tau), 6x6. camera_cov: the
// per-view covariance of the camera's board pose (same perturbation); empty = n's camera sigmas.
inline Eigen::Matrix<double, 6, 6> handEyeCramerRao(const pomona::sim::CalibSet& set, const PoseNoise& n,
                                                    const std::vector<Eigen::Matrix<double, 6, 6>>& camera_cov = {}) {
  using Vec6 = Eigen::Matrix<double, 6, 1>;
  using pomona::Pose;
  auto perturbed = [](const Pose& T, const Eigen::Vector3d& w, const Eigen::Vector3d& t) {
    Pose out = T;
    out.linear() = T.linear() * pomona::calib::rotationFromVector(w);
    out.translation() += t;
    return out;
  };
  Eigen::Matrix<double, 12, 12> F = Eigen::Matrix<double, 12, 12>::Zero();
  Eigen::Matrix<double, 12, 1> d;
  d << Eigen::Vector3d::Constant(n.robot_rotation_rad), Eigen::Vector3d::Constant(n.robot_translation_m),
      Eigen::Vector3d::Constant(n.camera_rotation_rad), Eigen::Vector3d::Constant(n.camera_translation_m);
  Eigen::Matrix<double, 12, 12> D = d.cwiseAbs2().asDiagonal();
  for (size_t v = 0; v < set.T_base_gripper_true.size(); ++v) {
    if (!camera_cov.empty()) D.bottomRightCorner<6, 6>() = camera_cov[v];
    // theta (12: X then Y), e (12: robot rot, robot trans, camera rot, camera trans).
    auto residual = [&](const Eigen::Matrix<double, 12, 1>& th, const Eigen::Matrix<double, 12, 1>& e) {
      const Pose X = perturbed(set.X_true, th.segment<3>(0), th.segment<3>(3));
      const Pose Y = perturbed(set.Y_true, th.segment<3>(6), th.segment<3>(9));
      const Pose B = perturbed(set.T_base_gripper_true[v], e.segment<3>(0), e.segment<3>(3));
      const Pose C_obs = perturbed(set.T_camera_board_true[v], e.segment<3>(6), e.segment<3>(9));
      const Pose A = set.mode == pomona::calib::HandEyeMode::eye_in_hand ? Pose(B.inverse()) : B;
      const Pose C = X.inverse() * A * Y;
      Vec6 r;
      r << pomona::calib::rotationVector(C_obs.linear().transpose() * C.linear()),
          C.translation() - C_obs.translation();
      return r;
    };
    const double h = 1e-6;
    const Eigen::Matrix<double, 12, 1> zero = Eigen::Matrix<double, 12, 1>::Zero();
    Eigen::Matrix<double, 6, 12> Jt, Je;
    for (int k = 0; k < 12; ++k) {
      Eigen::Matrix<double, 12, 1> dk = zero;
      dk[k] = h;
      Jt.col(k) = (residual(dk, zero) - residual(-dk, zero)) / (2 * h);
      Je.col(k) = (residual(zero, dk) - residual(zero, -dk)) / (2 * h);
    }
    const Eigen::Matrix<double, 6, 6> S = Je * D * Je.transpose();
    F += Jt.transpose() * S.ldlt().solve(Jt);
  }
  return F.inverse().topLeftCorner<6, 6>();
}

}  // namespace bench
