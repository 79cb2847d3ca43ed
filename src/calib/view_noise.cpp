#include "view_noise.hpp"

#include <array>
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

ViewNoiseShapes viewNoiseShapes(const HandEyeView& view, HandEyeMode mode, const Pose& X, const Pose& Y,
                                const Intrinsics& K) {
  ViewNoiseShapes s;
  const double h = 1e-6;
  // Robot rotation: the gripper pose B = T_base_gripper turns by Exp(w) in its own frame;
  // A = B^-1 (eye-in-hand) or B (eye-to-hand).
  auto motion = [&](const Eigen::Vector3d& w) { return gripperMotion(mode, rotatedRight(view.T_base_gripper, w)); };
  Eigen::Matrix<double, 6, 3> J;
  for (int k = 0; k < 3; ++k) {
    Eigen::Vector3d d = Eigen::Vector3d::Zero();
    d[k] = h;
    J.col(k) =
        (poseResidual(X, motion(d), Y, view.T_camera_board) - poseResidual(X, motion(-d), Y, view.T_camera_board)) /
        (2 * h);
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
      return K.project(view.T_camera_board.linear() * rotationFromVector(p.head<3>()) * P +
                       view.T_camera_board.translation() + p.tail<3>());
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
    const Mat6 obs =
        Dn * (residuals[v] * residuals[v].transpose() - dof_fraction * levels->corner_px * shapes[v].pnp) * Dn;
    const Mat6 t[3] = {Dn * shapes[v].robot_rotation * Dn, Dn * shapes[v].camera_rotation * Dn,
                       Dn * shapes[v].translation * Dn};
    for (int i = 0; i < 6; ++i)
      for (int j = i; j < 6; ++j, ++row) {
        const double w = i == j ? 1.0 : std::sqrt(2.0);  // Frobenius norm: off-diagonals count twice
        for (int k = 0; k < 3; ++k) M(row, k) = w * dof_fraction * t[k](i, j);
        b(row) = w * obs(i, j);
      }
  }
  // Non-negative least squares over three unknowns: the best of the 7 active sets.
  // The empty set (all levels 0) is a candidate too: the corner term may explain everything.
  double best = b.allFinite() ? b.squaredNorm() : std::numeric_limits<double>::infinity();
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
  if (!(best < std::numeric_limits<double>::infinity())) return false;
  // Nothing beyond the corners' own PnP error: zero levels are the answer. With no corner
  // term either the data are noise-free, and nothing can be fitted.
  if (best_x.isZero() && !(levels->corner_px > 0)) return false;
  levels->robot_rotation = best_x[0];  // the shapes carry the units: x is in rad^2, m^2
  levels->camera_rotation = best_x[1];
  levels->translation = best_x[2];
  return true;
}

namespace {

// Negative log-likelihood (without the constant) of the residuals under levels theta of the
// three terms, the corner term fixed.
double negLogLik(const std::vector<Vec6>& r, const std::vector<ViewNoiseShapes>& sh, const Eigen::Vector3d& theta,
                 double corner, double f, const Mat6& floor) {
  double L = 0;
  for (size_t v = 0; v < r.size(); ++v) {
    const Mat6 S = f * (theta[0] * sh[v].robot_rotation + theta[1] * sh[v].camera_rotation +
                        theta[2] * sh[v].translation + corner * sh[v].pnp) +
                   floor;
    const Eigen::LDLT<Mat6> ldlt(S);
    if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().array() > 0).all()) return INFINITY;
    L += 0.5 * (ldlt.vectorD().array().log().sum() + r[v].dot(ldlt.solve(r[v])));
  }
  return L;
}

// Fisher scoring over the terms in `active` (others held at 0), theta >= 0.
Eigen::Vector3d fitML(const std::vector<Vec6>& r, const std::vector<ViewNoiseShapes>& sh, Eigen::Vector3d theta,
                      const std::array<bool, 3>& active, double corner, double f, const Mat6& floor, double* L_out) {
  for (int k = 0; k < 3; ++k)
    if (!active[static_cast<size_t>(k)]) theta[k] = 0;
  double L = negLogLik(r, sh, theta, corner, f, floor);
  for (int it = 0; it < 30 && std::isfinite(L); ++it) {
    Eigen::Vector3d g = Eigen::Vector3d::Zero();
    Eigen::Matrix3d I = Eigen::Matrix3d::Zero();
    for (size_t v = 0; v < r.size(); ++v) {
      const Mat6 G[3] = {f * sh[v].robot_rotation, f * sh[v].camera_rotation, f * sh[v].translation};
      const Mat6 S = theta[0] * G[0] + theta[1] * G[1] + theta[2] * G[2] + f * corner * sh[v].pnp + floor;
      const Mat6 Si = S.ldlt().solve(Mat6::Identity());
      const Vec6 a = Si * r[v];
      Mat6 SiG[3];
      for (int k = 0; k < 3; ++k) SiG[k] = Si * G[k];
      for (int k = 0; k < 3; ++k) {
        if (!active[static_cast<size_t>(k)]) continue;
        g[k] += 0.5 * (SiG[k].trace() - a.dot(G[k] * a));
        for (int l = 0; l < 3; ++l)
          if (active[static_cast<size_t>(l)]) I(k, l) += 0.5 * (SiG[k] * SiG[l]).trace();
      }
    }
    for (int k = 0; k < 3; ++k)
      if (!active[static_cast<size_t>(k)]) I(k, k) = 1, g[k] = 0;
    const Eigen::Vector3d step = I.ldlt().solve(g);
    if (!step.allFinite()) break;
    double t = 1;
    bool moved = false;
    for (int half = 0; half < 12; ++half, t *= 0.5) {
      const Eigen::Vector3d next = (theta - t * step).cwiseMax(0.0);
      const double Ln = negLogLik(r, sh, next, corner, f, floor);
      if (Ln < L) {
        moved = (next - theta).norm() > 1e-9 * (theta.norm() + 1e-30);
        theta = next, L = Ln;
        break;
      }
    }
    if (!moved) break;
  }
  *L_out = L;
  return theta;
}

}  // namespace

bool fitNoiseLevelsSelected(const std::vector<Vec6>& residuals, const std::vector<ViewNoiseShapes>& shapes,
                            double scale_r, double scale_t, double dof_fraction, const Mat6& floor,
                            ViewNoiseLevels* levels) {
  ViewNoiseLevels start = *levels;
  if (!fitNoiseLevels(residuals, shapes, scale_r, scale_t, dof_fraction, &start)) return false;
  // (The empty set of terms is a candidate below: the corners may explain everything.)
  // Starting values for a term the moment fit dropped: a small share of the units' scale.
  const Eigen::Vector3d floor_theta(1e-2 * scale_r * scale_r, 1e-2 * scale_r * scale_r, 1e-2 * scale_t * scale_t);
  const Eigen::Vector3d theta0 =
      Eigen::Vector3d(start.robot_rotation, start.camera_rotation, start.translation).cwiseMax(floor_theta);
  const double penalty =
      0.5 * std::log(6.0 * static_cast<double>(residuals.size()));  // BIC, per parameter, in -log L units
  double best = INFINITY;
  Eigen::Vector3d best_theta = Eigen::Vector3d::Zero();
  for (int mask = 0; mask < 8; ++mask) {
    const std::array<bool, 3> active = {(mask & 1) != 0, (mask & 2) != 0, (mask & 4) != 0};
    double L = INFINITY;
    const Eigen::Vector3d th = fitML(residuals, shapes, theta0, active, levels->corner_px, dof_fraction, floor, &L);
    const double bic = L + penalty * (active[0] + active[1] + active[2]);
    if (std::isfinite(bic) && bic < best) best = bic, best_theta = th;
  }
  if (!std::isfinite(best)) {
    *levels = start;  // the moment fit, when no likelihood is finite
    return true;
  }
  levels->robot_rotation = best_theta[0];
  levels->camera_rotation = best_theta[1];
  levels->translation = best_theta[2];
  return true;
}

}  // namespace pomona::calib::detail
