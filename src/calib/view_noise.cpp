#include "view_noise.hpp"

#include <cmath>
#include <limits>

#include <Eigen/Dense>

namespace pomona::calib::detail {

namespace {

Pose rotatedRight(const Pose& T, const Eigen::Vector3d& w) {
  Pose out = T;
  out.linear() = T.linear() * rotationFromVector(w);
  return out;
}

}  // namespace

Vec6 poseResidual(const Pose& X, const Pose& A, const Pose& Y, const Pose& C_obs) {
  const Pose C = X.inverse() * A * Y;
  Vec6 r;
  r << rotationVector(C_obs.linear().transpose() * C.linear()), C.translation() - C_obs.translation();
  return r;
}

ViewNoiseShapes viewNoiseShapes(const HandEyeView& view, HandEyeMode mode, const Pose& X, const Pose& Y, const Intrinsics& K) {
  ViewNoiseShapes s;
  const double h = 1e-6;
  // Robot rotation: the gripper pose B = T_base_gripper turns by Exp(w) in its own frame;
  // A = B^-1 (eye-in-hand) or B (eye-to-hand).
  auto motion = [&](const Eigen::Vector3d& w) {
    const Pose B = rotatedRight(view.T_base_gripper, w);
    return mode == HandEyeMode::eye_in_hand ? Pose(B.inverse()) : B;
  };
  Eigen::Matrix<double, 6, 3> J;
  for (int k = 0; k < 3; ++k) {
    Eigen::Vector3d d = Eigen::Vector3d::Zero();
    d[k] = h;
    J.col(k) = (poseResidual(X, motion(d), Y, view.T_camera_board) - poseResidual(X, motion(-d), Y, view.T_camera_board)) / (2 * h);
  }
  s.robot_rotation = J * J.transpose();
  s.camera_rotation.setZero();
  s.camera_rotation.topLeftCorner<3, 3>().setIdentity();
  s.translation.setZero();
  s.translation.bottomRightCorner<3, 3>().setIdentity();
  // PnP: (J^T J)^-1 of the corners for the perturbation (R Exp(phi), t + tau) of the board pose.
  Mat6 H = Mat6::Zero();
  for (const Eigen::Vector3d& P : view.board_points) {
    auto project = [&](const Vec6& p) {
      return K.project(view.T_camera_board.linear() * rotationFromVector(p.head<3>()) * P + view.T_camera_board.translation() + p.tail<3>());
    };
    Eigen::Matrix<double, 2, 6> Jc;
    for (int k = 0; k < 6; ++k) {
      Vec6 d = Vec6::Zero();
      d[k] = h;
      Jc.col(k) = (project(d) - project(-d)) / (2 * h);
    }
    H += Jc.transpose() * Jc;
  }
  s.pnp = H.ldlt().solve(Mat6::Identity());
  if (!s.pnp.allFinite()) s.pnp.setZero();
  return s;
}

Mat6 ViewNoiseLevels::covariance(const ViewNoiseShapes& s) const {
  return robot_rotation * s.robot_rotation + camera_rotation * s.camera_rotation + translation * s.translation +
         corner_px * s.pnp;
}

double cornerVariance(const std::vector<HandEyeView>& views, const std::vector<bool>& use, const Intrinsics& K) {
  double sq = 0;
  size_t n = 0, poses = 0;
  for (size_t v = 0; v < views.size(); ++v) {
    if (!use[v]) continue;
    ++poses;
    for (size_t i = 0; i < views[v].corners_px.size(); ++i) {
      sq += (K.project(views[v].T_camera_board * views[v].board_points[i]) - views[v].corners_px[i]).squaredNorm();
      n += 2;
    }
  }
  const double dof = static_cast<double>(n) - 6.0 * static_cast<double>(poses);
  return dof > 0 ? sq / dof : 0.0;
}

bool fitNoiseLevels(const std::vector<Vec6>& residuals, const std::vector<ViewNoiseShapes>& shapes, double scale_r,
                    double scale_t, double dof_fraction, ViewNoiseLevels* levels) {
  // In units of (scale_r, scale_t), stack the 21 upper-triangle entries of every view:
  // r r^T - corner term = dof_fraction * (a * robot + b * camera + c * translation).
  Vec6 d;
  d << Eigen::Vector3d::Constant(1 / scale_r), Eigen::Vector3d::Constant(1 / scale_t);
  const Mat6 Dn = d.asDiagonal();
  const size_t V = residuals.size();
  Eigen::MatrixXd M(21 * static_cast<Eigen::Index>(V), 3);
  Eigen::VectorXd b(21 * static_cast<Eigen::Index>(V));
  Eigen::Index row = 0;
  for (size_t v = 0; v < V; ++v) {
    const Mat6 obs = Dn * (residuals[v] * residuals[v].transpose() - dof_fraction * levels->corner_px * shapes[v].pnp) * Dn;
    const Mat6 t[3] = {Dn * shapes[v].robot_rotation * Dn, Dn * shapes[v].camera_rotation * Dn, Dn * shapes[v].translation * Dn};
    for (int i = 0; i < 6; ++i)
      for (int j = i; j < 6; ++j, ++row) {
        const double w = i == j ? 1.0 : std::sqrt(2.0);  // Frobenius norm: off-diagonals count twice
        for (int k = 0; k < 3; ++k) M(row, k) = w * dof_fraction * t[k](i, j);
        b(row) = w * obs(i, j);
      }
  }
  // Non-negative least squares over three unknowns: the best of the 7 active sets.
  double best = std::numeric_limits<double>::infinity();
  Eigen::Vector3d best_x = Eigen::Vector3d::Zero();
  for (int mask = 1; mask < 8; ++mask) {
    std::vector<int> cols;
    for (int k = 0; k < 3; ++k)
      if (mask & (1 << k)) cols.push_back(k);
    Eigen::MatrixXd Ms(M.rows(), static_cast<Eigen::Index>(cols.size()));
    for (size_t c = 0; c < cols.size(); ++c) Ms.col(static_cast<Eigen::Index>(c)) = M.col(cols[c]);
    const Eigen::VectorXd xs = Ms.colPivHouseholderQr().solve(b);
    if (!xs.allFinite() || (xs.array() < 0).any()) continue;
    const double cost = (Ms * xs - b).squaredNorm();
    if (cost < best) {
      best = cost;
      best_x.setZero();
      for (size_t c = 0; c < cols.size(); ++c) best_x[cols[c]] = xs[static_cast<Eigen::Index>(c)];
    }
  }
  if (!(best < std::numeric_limits<double>::infinity()) || best_x.isZero()) return false;
  levels->robot_rotation = best_x[0];  // the shapes carry the units: x is in rad^2, m^2
  levels->camera_rotation = best_x[1];
  levels->translation = best_x[2];
  return true;
}

}  // namespace pomona::calib::detail
