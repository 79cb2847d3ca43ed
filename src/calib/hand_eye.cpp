#include "pomona/calib/hand_eye.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <opencv2/calib3d.hpp>
#include <Eigen/Core>
#include <opencv2/core/eigen.hpp>

#include "pomona/error.hpp"
#include "util/format.hpp"
#include "view_noise.hpp"

namespace pomona::calib {

HandEyeMode parseHandEyeMode(const std::string& s) {
  if (s == "eye-in-hand" || s == "eye_in_hand") return HandEyeMode::eye_in_hand;
  if (s == "eye-to-hand" || s == "eye_to_hand") return HandEyeMode::eye_to_hand;
  throw Error("unknown hand-eye mode '" + s + "' (eye-in-hand or eye-to-hand)");
}

std::string toString(HandEyeMode m) { return m == HandEyeMode::eye_in_hand ? "eye_in_hand" : "eye_to_hand"; }

bool HandEyeOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (!(huber_px > 0)) return fail("huber_px must be positive");
  if (!(view_rotation_sigma_rad > 0 && view_translation_sigma_m > 0)) return fail("view sigmas must be positive");
  if (!(outlier_factor > 1) || !(min_outlier_px >= 0)) return fail("outlier_factor > 1 and min_outlier_px >= 0");
  if (!(outlier_chi2 > 0) || !(gross_outlier_factor >= outlier_factor))
    return fail("outlier_chi2 must be positive and gross_outlier_factor >= outlier_factor");
  if (min_views < 3) return fail("min_views must be >= 3");
  if (!(min_rotation_rad >= 0 && min_axis_angle_rad >= 0)) return fail("degeneracy thresholds must be >= 0");
  return true;
}

double rotationError(const Pose& a, const Pose& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle();
}
double translationError(const Pose& a, const Pose& b) { return (a.translation() - b.translation()).norm(); }

namespace {

void toParams(const Pose& T, double* p) {
  const Eigen::Vector3d r = rotationVector(T.linear());
  for (int k = 0; k < 3; ++k) p[k] = r[k], p[3 + k] = T.translation()[k];
}

Pose fromParams(const double* p) {
  Pose T = Pose::Identity();
  T.linear() = rotationFromVector(Eigen::Vector3d(p[0], p[1], p[2]));
  T.translation() = Eigen::Vector3d(p[3], p[4], p[5]);
  return T;
}

// p_camera = X^-1 * A * Y * p_board, with A = T_base_gripper^-1 (eye-in-hand) or T_base_gripper
// (eye-to-hand); residual = projection - observed corner (pixels).
struct CornerCost {
  CornerCost(const Pose& A, const Eigen::Vector3d& P, const Eigen::Vector2d& uv, const Intrinsics& K)
      : A_(A), P_(P), uv_(uv), d_(K.distortion) {}
  template <typename T>
  bool operator()(const T* x, const T* y, const T* k, T* res) const {
    T P[3] = {T(P_.x()), T(P_.y()), T(P_.z())}, q[3];
    ceres::AngleAxisRotatePoint(y, P, q);
    for (int i = 0; i < 3; ++i) q[i] += y[3 + i];
    T g[3];  // A * q
    for (int i = 0; i < 3; ++i)
      g[i] = T(A_.linear()(i, 0)) * q[0] + T(A_.linear()(i, 1)) * q[1] + T(A_.linear()(i, 2)) * q[2] +
             T(A_.translation()[i]);
    // X^-1 * g = R_x^T (g - t_x): rotate by -r_x.
    const T neg[3] = {-x[0], -x[1], -x[2]};
    T d[3] = {g[0] - x[3], g[1] - x[4], g[2] - x[5]}, c[3];
    ceres::AngleAxisRotatePoint(neg, d, c);
    const T xn = c[0] / c[2], yn = c[1] / c[2];
    T xd, yd;
    distortNormalized(d_, xn, yn, &xd, &yd);
    res[0] = k[0] * xd + k[2] - T(uv_.x());
    res[1] = k[1] * yd + k[3] - T(uv_.y());
    return true;
  }
  Pose A_;
  Eigen::Vector3d P_;
  Eigen::Vector2d uv_;
  std::array<double, 5> d_;
};

// Pose residual of one view: the board pose predicted by X, A and Y against the observed one
// (PnP), [rotation vector of R_obs^T R_pred; translation difference], whitened by W (W^T W =
// the view's residual covariance inverse, view_noise.hpp).
struct PoseCost {
  PoseCost(const Pose& A, const Pose& C_obs, const detail::Mat6& W) : A_(A), C_(C_obs), W_(W) {}
  template <typename T>
  bool operator()(const T* x, const T* y, T* res) const {
    // Predicted C = X^-1 A Y as a rotation matrix and translation.
    T Ry[9], Rx[9];
    ceres::AngleAxisToRotationMatrix(y, Ry);  // column-major
    ceres::AngleAxisToRotationMatrix(x, Rx);
    Eigen::Map<const Eigen::Matrix<T, 3, 3>> RY(Ry), RX(Rx);
    const Eigen::Matrix<T, 3, 3> RA = A_.linear().cast<T>();
    const Eigen::Matrix<T, 3, 1> tA = A_.translation().cast<T>();
    const Eigen::Matrix<T, 3, 1> ty(y[3], y[4], y[5]), tx(x[3], x[4], x[5]);
    const Eigen::Matrix<T, 3, 3> R = RX.transpose() * RA * RY;
    const Eigen::Matrix<T, 3, 1> t = RX.transpose() * (RA * ty + tA - tx);
    const Eigen::Matrix<T, 3, 3> E = C_.linear().transpose().cast<T>() * R;
    T e[9];
    Eigen::Map<Eigen::Matrix<T, 3, 3>> em(e);
    em = E;
    T r[3];
    ceres::RotationMatrixToAngleAxis(e, r);
    Eigen::Matrix<T, 6, 1> raw;
    for (int k = 0; k < 3; ++k) raw[k] = r[k], raw[3 + k] = t[k] - T(C_.translation()[k]);
    Eigen::Map<Eigen::Matrix<T, 6, 1>> out(res);
    out = W_.cast<T>() * raw;
    return true;
  }
  Pose A_, C_;
  detail::Mat6 W_;
};

Pose gripperMotion(const HandEyeView& v, HandEyeMode m) { return detail::gripperMotion(m, v.T_base_gripper); }

// Degeneracy: relative rotations between views must be large enough and their axes spread.
std::string degeneracy(const std::vector<HandEyeView>& views, const HandEyeOptions& o) {
  double max_angle = 0, max_axis_spread = 0;
  std::vector<Eigen::Vector3d> axes;
  for (size_t i = 0; i < views.size(); ++i)
    for (size_t j = i + 1; j < views.size(); ++j) {
      const Eigen::AngleAxisd aa(views[i].T_base_gripper.linear().transpose() * views[j].T_base_gripper.linear());
      max_angle = std::max(max_angle, aa.angle());
      if (aa.angle() > 0.02) axes.push_back(aa.axis());
    }
  for (size_t i = 0; i < axes.size(); ++i)
    for (size_t j = i + 1; j < axes.size(); ++j)
      max_axis_spread = std::max(max_axis_spread, std::acos(std::min(1.0, std::abs(axes[i].dot(axes[j])))));
  if (max_angle < o.min_rotation_rad)
    return "too little rotation between robot poses (largest " + std::to_string(max_angle * 180 / M_PI) + " deg)";
  if (max_axis_spread < o.min_axis_angle_rad)
    return "rotation axes too parallel (spread " + std::to_string(max_axis_spread * 180 / M_PI) +
           " deg): X is not observable";
  return "";
}

struct Solve {
  double x[6], y[6], k[4];
  std::vector<detail::Mat6> W;    // pose objective: per-view whitening, from the noise model
  detail::ViewNoiseLevels noise;  // its fitted levels
  std::vector<double> view_rms;
  double rms = 0;
  ceres::Solver::Summary summary;
  bool covariance_failed = false;  // Evaluate failed (non-finite residuals)
};

void solveOnce(const std::vector<HandEyeView>& views, const Intrinsics& K, const std::vector<bool>& use,
               const HandEyeOptions& o, Solve* s, Eigen::Matrix<double, 6, 6>* cov) {
  ceres::Problem problem;
  std::vector<std::vector<ceres::ResidualBlockId>> blocks(views.size());
  for (size_t v = 0; v < views.size(); ++v) {
    if (!use[v]) continue;
    const Pose A = gripperMotion(views[v], o.mode);
    if (o.objective == HandEyeObjective::pose) {
      auto* cost =
          new ceres::AutoDiffCostFunction<PoseCost, 6, 6, 6>(new PoseCost(A, views[v].T_camera_board, s->W[v]));
      blocks[v].push_back(problem.AddResidualBlock(cost, new ceres::HuberLoss(3.0), s->x, s->y));
      continue;
    }
    for (size_t i = 0; i < views[v].corners_px.size(); ++i) {
      auto* cost = new ceres::AutoDiffCostFunction<CornerCost, 2, 6, 6, 4>(
          new CornerCost(A, views[v].board_points[i], views[v].corners_px[i], K));
      blocks[v].push_back(problem.AddResidualBlock(cost, new ceres::HuberLoss(o.huber_px), s->x, s->y, s->k));
    }
  }
  if (!o.refine_intrinsics && problem.HasParameterBlock(s->k)) problem.SetParameterBlockConstant(s->k);
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = 100;
  so.logging_type = ceres::SILENT;
  so.num_threads = 1;
  ceres::Solve(so, &problem, &s->summary);
  // Reprojection RMS per view (whatever the objective), for the report and outlier rejection.
  s->view_rms.assign(views.size(), 0);
  double all = 0;
  size_t n_all = 0;
  for (size_t v = 0; v < views.size(); ++v) {
    double sq = 0;
    const Pose A = gripperMotion(views[v], o.mode);
    for (size_t i = 0; i < views[v].corners_px.size(); ++i) {
      const CornerCost c(A, views[v].board_points[i], views[v].corners_px[i], K);
      double r[2];
      c(s->x, s->y, s->k, r);
      sq += r[0] * r[0] + r[1] * r[1];
    }
    s->view_rms[v] = std::sqrt(sq / std::max<size_t>(1, views[v].corners_px.size()));
    if (use[v]) all += sq, n_all += views[v].corners_px.size();
  }
  s->rms = n_all ? std::sqrt(all / n_all) : 0;
  if (!cov) return;
  // Cluster-robust covariance of (x, y[, k]) with views as clusters: H^-1 (sum_v g_v g_v^T) H^-1,
  // g_v = J_v^T r_v, times V / (V - 1).
  const bool with_k = o.refine_intrinsics && o.objective == HandEyeObjective::reprojection;
  const int np = with_k ? 16 : 12;
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(np, np), M = Eigen::MatrixXd::Zero(np, np);
  double chi2 = 0;
  int V = 0;
  for (size_t v = 0; v < views.size(); ++v) {
    if (!use[v]) continue;
    ++V;
    ceres::Problem::EvaluateOptions eo;
    eo.residual_blocks = blocks[v];
    eo.parameter_blocks = {s->x, s->y};
    if (with_k) eo.parameter_blocks.push_back(s->k);
    eo.apply_loss_function = false;
    std::vector<double> r;
    ceres::CRSMatrix J;
    // With non-finite residuals Ceres fails and leaves J empty: no covariance can be formed.
    if (!problem.Evaluate(eo, nullptr, &r, nullptr, &J) || J.num_rows != static_cast<int>(r.size()) ||
        J.num_cols != np) {
      s->covariance_failed = true;
      *cov = Eigen::Matrix<double, 6, 6>::Constant(std::numeric_limits<double>::quiet_NaN());
      return;
    }
    Eigen::MatrixXd Jd = Eigen::MatrixXd::Zero(J.num_rows, J.num_cols);
    for (int row = 0; row < J.num_rows; ++row)
      for (int k = J.rows[row]; k < J.rows[row + 1]; ++k) Jd(row, J.cols[k]) = J.values[k];
    const Eigen::VectorXd rv = Eigen::Map<Eigen::VectorXd>(r.data(), static_cast<Eigen::Index>(r.size()));
    H += Jd.transpose() * Jd;
    chi2 += rv.squaredNorm();
    const Eigen::VectorXd g = Jd.transpose() * rv;
    M += g * g.transpose();
  }
  const Eigen::MatrixXd Hi = H.completeOrthogonalDecomposition().pseudoInverse();
  Eigen::MatrixXd C;
  if (o.objective == HandEyeObjective::pose) {
    // Whitened residuals: the inverse information, scaled by the reduced chi-square (about 1
    // once the noise model is fitted; larger if the model misses something).
    const double dof = std::max(1.0, 6.0 * V - np);
    // The noise levels behind the whitening were estimated from the same residuals, so the
    // standardised error is Student-t rather than normal: report the t variance, nu / (nu - 2)
    // times the plug-in one. nu counts views, not residuals: a view's six residuals share its
    // noise shapes, so the levels rest on about one piece of evidence per view, less the two
    // levels typically fitted: nu = V - 2 (1.33 for 10 views). nu = 3V - 6 (1.09) left the
    // PnP-dominated sets at 94 % coverage where exactly Gaussian errors give 98.4 % for six
    // axes at once (docs/benchmarks.md).
    const double nu = static_cast<double>(V) - 2.0;
    C = Hi * (chi2 / dof) * (nu > 4 ? nu / (nu - 2) : 3.0);
  } else {
    C = Hi * M * Hi * (V > 1 ? double(V) / (V - 1) : 1.0);
  }
  *cov = C.topLeftCorner<6, 6>();
}

detail::Vec6 noiseFloor(const HandEyeOptions& o) {
  // Noise of at least 0.1 % of the starting sigmas keeps the whitening finite on exact data.
  detail::Vec6 floor;
  floor << Eigen::Vector3d::Constant(std::pow(1e-3 * o.view_rotation_sigma_rad, 2)),
      Eigen::Vector3d::Constant(std::pow(1e-3 * o.view_translation_sigma_m, 2));
  return floor;
}

// The used views' pose residuals and noise shapes at the current solution.
struct ViewResiduals {
  std::vector<size_t> view;  // index into views
  std::vector<detail::Vec6> r;
  std::vector<detail::ViewNoiseShapes> shapes;
};

ViewResiduals viewResiduals(const std::vector<HandEyeView>& views, const Intrinsics& K, const std::vector<bool>& use,
                            const HandEyeOptions& o, const Solve& s) {
  const Pose X = fromParams(s.x), Y = fromParams(s.y);
  ViewResiduals out;
  for (size_t v = 0; v < views.size(); ++v) {
    if (!use[v]) continue;
    out.view.push_back(v);
    out.r.push_back(detail::poseResidual(X, gripperMotion(views[v], o.mode), Y, views[v].T_camera_board));
    out.shapes.push_back(detail::viewNoiseShapes(views[v], o.mode, X, Y, K));
  }
  return out;
}

// Noise levels fitted to the views that the noise explains. An outlier left in the moment fit
// inflates the levels that excuse it and bends the model's shape (a 5 deg view turns all
// translation error into robot rotation through the lever arm, after which the solver can
// wander along it), so: each view's squared whitened residual d2 against levels fitted to the
// other included views (leave one out), views with d2 > outlier_chi2 left out of the fit, until
// the included set settles. d2 (per used view, in the order of rv) is returned for the outlier
// test.
struct NoiseFit {
  detail::ViewNoiseLevels levels;
  std::vector<double> d2;
};

NoiseFit fitNoise(const ViewResiduals& rv, const HandEyeOptions& o, const detail::ViewNoiseLevels& start) {
  const size_t V = rv.r.size();
  if (V == 0) return {start, {}};
  const detail::Mat6 floor = detail::Vec6(noiseFloor(o)).asDiagonal();
  auto fit = [&](const std::vector<bool>& include, size_t skip, detail::ViewNoiseLevels* levels) {
    std::vector<detail::Vec6> r;
    std::vector<detail::ViewNoiseShapes> sh;
    for (size_t j = 0; j < V; ++j)
      if (include[j] && j != skip) r.push_back(rv.r[j]), sh.push_back(rv.shapes[j]);
    const double n = 6.0 * static_cast<double>(r.size());
    if (r.size() >= 2)
      detail::fitNoiseLevels(r, sh, o.view_rotation_sigma_rad, o.view_translation_sigma_m, std::max(0.1, (n - 12) / n),
                             levels);
  };
  NoiseFit out;
  out.levels = start;
  // The moment fit is quadratic in the residuals, so one far-off view would shape every level
  // (and every leave-one-out fit but its own): start from the views whose residual size, in the
  // options' units, is within 3x the median, a choice no minority of outliers can move.
  std::vector<double> size(V);
  for (size_t k = 0; k < V; ++k)
    size[k] =
        rv.r[k].head<3>().norm() / o.view_rotation_sigma_rad + rv.r[k].tail<3>().norm() / o.view_translation_sigma_m;
  std::vector<double> sorted = size;
  std::nth_element(sorted.begin(), sorted.begin() + V / 2, sorted.end());
  std::vector<bool> include(V);
  for (size_t k = 0; k < V; ++k) include[k] = size[k] <= 3 * sorted[V / 2];
  for (int round = 0; round < 5; ++round) {
    out.d2.assign(V, 0);
    std::vector<bool> next(V);
    for (size_t k = 0; k < V; ++k) {
      detail::ViewNoiseLevels loo = start;
      fit(include, k, &loo);
      const detail::Mat6 S = loo.covariance(rv.shapes[k]) + floor;
      const double d2 = rv.r[k].dot(S.ldlt().solve(rv.r[k]));
      out.d2[k] = std::isfinite(d2) ? d2 : INFINITY;
      next[k] = out.d2[k] <= o.outlier_chi2;
    }
    // Keep at least half the views (and 4) in the fit: past that the model, not the views, is off.
    if (static_cast<size_t>(std::count(next.begin(), next.end(), true)) < std::max<size_t>(4, (V + 1) / 2) ||
        next == include)
      break;
    include = next;
  }
  // The levels the solver whitens with: maximum likelihood with the supported terms chosen.
  {
    std::vector<detail::Vec6> r;
    std::vector<detail::ViewNoiseShapes> sh;
    for (size_t j = 0; j < V; ++j)
      if (include[j]) r.push_back(rv.r[j]), sh.push_back(rv.shapes[j]);
    const double n = 6.0 * static_cast<double>(r.size());
    if (r.size() >= 2)
      detail::fitNoiseLevelsSelected(r, sh, o.view_rotation_sigma_rad, o.view_translation_sigma_m,
                                     std::max(0.1, (n - 12) / n), floor, &out.levels);
  }
  return out;
}

// Pose objective: fits the per-view noise model to the residuals at the current solution and
// re-derives every used view's whitening. Views not in use keep theirs.
void reweight(const std::vector<HandEyeView>& views, const Intrinsics& K, const std::vector<bool>& use,
              const HandEyeOptions& o, Solve* s) {
  const ViewResiduals rv = viewResiduals(views, K, use, o, *s);
  s->noise.corner_px = detail::cornerVariance(views, use, K);
  s->noise = fitNoise(rv, o, s->noise).levels;
  const detail::Mat6 floor = detail::Vec6(noiseFloor(o)).asDiagonal();
  for (size_t k = 0; k < rv.view.size(); ++k) {
    const detail::Mat6 S = s->noise.covariance(rv.shapes[k]) + floor;
    const Eigen::LLT<detail::Mat6> llt(S);
    if (llt.info() != Eigen::Success) continue;  // keep the previous whitening
    s->W[rv.view[k]] = llt.matrixL().solve(detail::Mat6::Identity());
  }
}

using util::fixedDecimals;

struct ViewOutlier {
  int view = -1;  // -1: none
  std::string reason;
};

// Pose objective: each used view's squared whitened residual r^T S^-1 r, S from noise levels
// fitted without it (fitNoise), about chi-square with 6 degrees of freedom for a good view. The
// worst beyond options.outlier_chi2 is returned.
ViewOutlier worstByWhitenedResidual(const std::vector<HandEyeView>& views, const Intrinsics& K,
                                    const std::vector<bool>& use, const HandEyeOptions& o, const Solve& s) {
  const ViewResiduals rv = viewResiduals(views, K, use, o, s);
  if (rv.r.size() < 4) return {};
  const NoiseFit nf = fitNoise(rv, o, s.noise);
  // A good view's d2 has median about 5.3 (chi-square, 6 dof). Far above that for most views,
  // the noise model does not describe the data at all: then no view is singled out.
  std::vector<double> sorted = nf.d2;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  if (!(sorted[sorted.size() / 2] < 3 * 5.35)) return {};
  ViewOutlier worst;
  double worst_d2 = o.outlier_chi2;
  for (size_t k = 0; k < rv.r.size(); ++k)
    if (nf.d2[k] > worst_d2) {
      worst_d2 = nf.d2[k];
      worst.view = static_cast<int>(rv.view[k]);
      worst.reason = "its board pose disagrees with the robot's by " +
                     fixedDecimals(rv.r[k].tail<3>().norm() * 1000, 1) + " mm / " +
                     fixedDecimals(rv.r[k].head<3>().norm() * 180 / M_PI, 2) + " deg, whitened residual^2 " +
                     fixedDecimals(nf.d2[k], 1) + " (limit " + fixedDecimals(o.outlier_chi2, 1) + "), RMS " +
                     fixedDecimals(s.view_rms[rv.view[k]], 2) + " px";
    }
  return worst;
}

// The view with the largest RMS when it is above `factor` times the median of the used views and
// above min_outlier_px; its reason also gives how far its board pose is off.
ViewOutlier worstByRms(const std::vector<HandEyeView>& views, const std::vector<bool>& use, const HandEyeOptions& o,
                       double factor, const Solve& s) {
  std::vector<double> rms;
  for (size_t v = 0; v < views.size(); ++v)
    if (use[v]) rms.push_back(s.view_rms[v]);
  if (rms.empty()) return {};
  std::nth_element(rms.begin(), rms.begin() + rms.size() / 2, rms.end());
  const double med = rms[rms.size() / 2];
  ViewOutlier worst;
  double worst_rms = std::max(factor * med, o.min_outlier_px);
  for (size_t v = 0; v < views.size(); ++v)
    if (use[v] && s.view_rms[v] > worst_rms) {
      worst_rms = s.view_rms[v];
      worst.view = static_cast<int>(v);
      worst.reason = "RMS " + fixedDecimals(s.view_rms[v], 2) + " px, " +
                     fixedDecimals(s.view_rms[v] / std::max(med, 1e-12), 1) + "x the median of the used views";
    }
  if (worst.view >= 0) {
    const HandEyeView& w = views[static_cast<size_t>(worst.view)];
    const detail::Vec6 r =
        detail::poseResidual(fromParams(s.x), gripperMotion(w, o.mode), fromParams(s.y), w.T_camera_board);
    worst.reason = "its board pose disagrees with the robot's by " + fixedDecimals(r.tail<3>().norm() * 1000, 1) +
                   " mm / " + fixedDecimals(r.head<3>().norm() * 180 / M_PI, 2) + " deg, " + worst.reason;
  }
  return worst;
}

// Share of the fitted board-pose variance (trace over the used views, rotation in radians times
// the board distance, so both blocks are metres) that the corners' pixel noise does not explain:
// robot rotation, translation and the board pose's own rotation error.
double poseErrorShare(const std::vector<HandEyeView>& views, const Intrinsics& K, const std::vector<bool>& use,
                      const HandEyeOptions& o, const Solve& s) {
  const Pose X = fromParams(s.x), Y = fromParams(s.y);
  double pose_part = 0, all = 0;
  for (size_t v = 0; v < views.size(); ++v) {
    if (!use[v]) continue;
    const detail::ViewNoiseShapes sh = detail::viewNoiseShapes(views[v], o.mode, X, Y, K);
    const double z2 = std::pow(views[v].T_camera_board.translation().norm(), 2);
    auto trace = [&](const detail::Mat6& m) {
      return z2 * m.topLeftCorner<3, 3>().trace() + m.bottomRightCorner<3, 3>().trace();
    };
    const double pose = trace(s.noise.robot_rotation * sh.robot_rotation) +
                        trace(s.noise.translation * sh.translation) +
                        trace(s.noise.camera_rotation * sh.camera_rotation);
    pose_part += pose;
    all += pose + trace(s.noise.corner_px * sh.pnp);
  }
  return all > 0 ? pose_part / all : 0.0;
}

}  // namespace

Pose closedFormHandEye(const std::vector<HandEyeView>& views, HandEyeMode mode, ClosedFormMethod method) {
  static const cv::HandEyeCalibrationMethod kMethods[] = {cv::CALIB_HAND_EYE_TSAI, cv::CALIB_HAND_EYE_PARK,
                                                          cv::CALIB_HAND_EYE_HORAUD, cv::CALIB_HAND_EYE_ANDREFF,
                                                          cv::CALIB_HAND_EYE_DANIILIDIS};
  std::vector<cv::Mat> Rg, tg, Rc, tc;
  for (const auto& v : views) {
    // Eye-to-hand: with T_gripper_base as "gripper2base", OpenCV's "cam2gripper" is T_base_camera.
    const Pose G = mode == HandEyeMode::eye_in_hand ? v.T_base_gripper : v.T_base_gripper.inverse();
    cv::Mat R, t, R2, t2;
    cv::eigen2cv(Eigen::Matrix3d(G.linear()), R);
    cv::eigen2cv(Eigen::Vector3d(G.translation()), t);
    cv::eigen2cv(Eigen::Matrix3d(v.T_camera_board.linear()), R2);
    cv::eigen2cv(Eigen::Vector3d(v.T_camera_board.translation()), t2);
    Rg.push_back(R), tg.push_back(t), Rc.push_back(R2), tc.push_back(t2);
  }
  cv::Mat R, t;
  cv::calibrateHandEye(Rg, tg, Rc, tc, R, t, kMethods[static_cast<int>(method)]);
  Eigen::Matrix3d Re;
  Eigen::Vector3d te;
  cv::cv2eigen(R, Re);
  cv::cv2eigen(t, te);
  Pose X = Pose::Identity();
  X.linear() = Eigen::Quaterniond(Re).normalized().toRotationMatrix();
  X.translation() = te;
  return X;
}

namespace {

// Views the solver can use: matching corner counts, finite poses and corners, translations an
// arm can have. Throws pomona::Error naming the view.
void checkViews(const std::vector<HandEyeView>& views) {
  for (const auto& v : views) {
    if (v.corners_px.size() != v.board_points.size() || v.corners_px.size() < 4)
      throw Error("hand-eye view '" + v.name + "': " + std::to_string(v.corners_px.size()) + " corners for " +
                  std::to_string(v.board_points.size()) + " board points (need >= 4, equal counts)");
    if (!v.T_base_gripper.matrix().allFinite() || !v.T_camera_board.matrix().allFinite())
      throw Error("hand-eye view '" + v.name + "': non-finite pose");
    // Far beyond any arm (100 km; millimetres read as metres stay below, so that
    // diagnoseHandEye can name them); keeps the squared residuals finite.
    if (v.T_base_gripper.translation().norm() > 1e5 || v.T_camera_board.translation().norm() > 1e5)
      throw Error("hand-eye view '" + v.name + "': a pose translation exceeds 100 km (metres expected)");
    for (const auto& c : v.corners_px)
      if (!c.allFinite()) throw Error("hand-eye view '" + v.name + "': non-finite corner");
  }
}

// The start (again after each rejected view, so that an outlier's pull on the previous solution
// cannot leave the solver in its basin): closed form for X on the used views; Y from the view
// whose estimate is the median (in x); whitening from the options' sigmas, isotropic.
Pose startSolve(const std::vector<HandEyeView>& views, const std::vector<bool>& use, const HandEyeOptions& o,
                Solve* s) {
  std::vector<HandEyeView> used;
  for (size_t v = 0; v < views.size(); ++v)
    if (use[v]) used.push_back(views[v]);
  const Pose X0 = closedFormHandEye(used, o.mode, ClosedFormMethod::park);
  toParams(X0, s->x);
  // Y_v = A_v^-1 * X * T_camera_board(v); take the one nearest the translation median.
  std::vector<Pose> ys;
  for (const auto& v : used) ys.push_back(gripperMotion(v, o.mode).inverse() * X0 * v.T_camera_board);
  std::vector<double> tx;
  for (const auto& y : ys) tx.push_back(y.translation().x());
  std::vector<double> sorted = tx;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  const size_t m = static_cast<size_t>(std::find(tx.begin(), tx.end(), sorted[sorted.size() / 2]) - tx.begin());
  toParams(ys[m], s->y);
  detail::Vec6 w;
  w << Eigen::Vector3d::Constant(1 / o.view_rotation_sigma_rad),
      Eigen::Vector3d::Constant(1 / o.view_translation_sigma_m);
  s->W.assign(views.size(), detail::Mat6(w.asDiagonal()));
  s->noise = {};
  s->noise.camera_rotation = std::pow(o.view_rotation_sigma_rad, 2);
  s->noise.translation = std::pow(o.view_translation_sigma_m, 2);
  return X0;
}

// Solves from the start; the pose objective then alternates fitting the noise model to the
// residuals and solving again, twice.
void solveAndRefine(const std::vector<HandEyeView>& views, const Intrinsics& K, const std::vector<bool>& use,
                    const HandEyeOptions& o, Solve* s) {
  solveOnce(views, K, use, o, s, nullptr);
  for (int i = 0; i < 2 && o.objective == HandEyeObjective::pose; ++i) {
    reweight(views, K, use, o, s);
    solveOnce(views, K, use, o, s, nullptr);
  }
}

// Outlier views, one at a time until none is left (HandEyeOptions::outlier_chi2): the worst
// view is rejected when its RMS is far above the median or (pose objective) its whitened
// residual beyond what its noise explains; then the problem and the noise model are solved
// again from a fresh start. Returns why each view was rejected ("" = kept).
std::vector<std::string> rejectOutlierViews(const std::vector<HandEyeView>& views, const Intrinsics& K,
                                            std::vector<bool>* use, const HandEyeOptions& o, Solve* s,
                                            HandEyeResult* res) {
  const bool pose_objective = o.objective == HandEyeObjective::pose;
  std::vector<std::string> rejected_because(views.size());
  for (;;) {
    const int n_used = static_cast<int>(std::count(use->begin(), use->end(), true));
    // Far-off views first (by RMS): while they are in, the fitted noise model describes neither
    // them nor the others, and whitened residuals mean little.
    ViewOutlier worst = worstByRms(views, *use, o, pose_objective ? o.gross_outlier_factor : o.outlier_factor, *s);
    if (worst.view < 0 && pose_objective) worst = worstByWhitenedResidual(views, K, *use, o, *s);
    if (worst.view < 0) break;
    if (n_used - 1 < o.min_views) {
      res->warnings.push_back("view '" + views[static_cast<size_t>(worst.view)].name + "' looks like an outlier (" +
                              worst.reason + ") but rejecting it would leave fewer than " +
                              std::to_string(o.min_views) + " views: kept");
      break;
    }
    (*use)[static_cast<size_t>(worst.view)] = false;
    rejected_because[static_cast<size_t>(worst.view)] = worst.reason;
    startSolve(views, *use, o, s);
    solveAndRefine(views, K, *use, o, s);
  }
  return rejected_because;
}

// Per-view RMS and use, and a warning for each rejected view and for a kept view far above the
// others (worth a look even when its pose is within the noise).
void reportViews(const std::vector<HandEyeView>& views, const std::vector<bool>& use,
                 const std::vector<std::string>& rejected_because, const HandEyeOptions& o, const Solve& s,
                 HandEyeResult* res) {
  for (size_t v = 0; v < views.size(); ++v) {
    res->views[v].rms_px = s.view_rms[v];
    res->views[v].used = use[v];
    if (!use[v]) res->warnings.push_back("view '" + views[v].name + "' rejected: " + rejected_because[v]);
  }
  std::vector<double> kept;
  for (size_t v = 0; v < views.size(); ++v)
    if (use[v]) kept.push_back(s.view_rms[v]);
  std::nth_element(kept.begin(), kept.begin() + kept.size() / 2, kept.end());
  const double med = kept.empty() ? 0 : kept[kept.size() / 2];
  for (size_t v = 0; v < views.size(); ++v)
    if (use[v] && s.view_rms[v] > o.outlier_factor * med && s.view_rms[v] > o.min_outlier_px)
      res->warnings.push_back("view '" + views[v].name + "' kept but its RMS " + fixedDecimals(s.view_rms[v], 2) +
                              " px is " + fixedDecimals(s.view_rms[v] / med, 1) +
                              "x the median of the kept views: check it");
  res->views_used = static_cast<int>(std::count(use.begin(), use.end(), true));
}

}  // namespace

HandEyeResult solveHandEye(const std::vector<HandEyeView>& views, const Intrinsics& K, const HandEyeOptions& o) {
  HandEyeResult res;
  res.mode = o.mode;
  res.intrinsics = K;
  std::string why;
  if (!o.IsValid(&why)) throw Error("hand-eye options: " + why);
  if (!K.IsValid(&why)) throw Error("hand-eye intrinsics: " + why);
  checkViews(views);
  for (const auto& v : views) res.views.push_back({v.name, 0, true});
  if (static_cast<int>(views.size()) < o.min_views) {
    res.reason = std::to_string(views.size()) + " usable views (need at least " + std::to_string(o.min_views) + ")";
    return res;
  }
  const std::string deg = degeneracy(views, o);
  if (!deg.empty()) {
    res.reason = "degenerate motion: " + deg;
    return res;
  }
  Solve s;
  s.k[0] = K.fx, s.k[1] = K.fy, s.k[2] = K.cx, s.k[3] = K.cy;
  std::vector<bool> use(views.size(), true);
  const bool pose_objective = o.objective == HandEyeObjective::pose;
  res.X_initial = startSolve(views, use, o, &s);
  solveAndRefine(views, K, use, o, &s);
  const std::vector<std::string> rejected_because = rejectOutlierViews(views, K, &use, o, &s, &res);
  Eigen::Matrix<double, 6, 6> cov;
  if (pose_objective) reweight(views, K, use, o, &s);
  solveOnce(views, K, use, o, &s, &cov);
  res.X = fromParams(s.x);
  res.Y = fromParams(s.y);
  res.covariance = cov;
  res.sigma_rotation_rad = cov.diagonal().head<3>().cwiseMax(0).cwiseSqrt();
  res.sigma_translation_m = cov.diagonal().tail<3>().cwiseMax(0).cwiseSqrt();
  res.rms_reprojection_px = s.rms;
  res.solved = true;
  if (!pose_objective) {
    // Not used by this objective, but it tells whether the objective suits the data.
    reweight(views, K, use, o, &s);
    const double share = poseErrorShare(views, K, use, o, s);
    if (share > 0.5)
      res.warnings.push_back(
          "--objective reprojection treats the corners as the only error, but " + fixedDecimals(100 * share, 0) +
          " % of the board-pose variance comes from pose errors (robot or board pose), not corner noise: "
          "the pose objective (the default) is the right model here");
  }
  res.noise = {std::sqrt(s.noise.robot_rotation), std::sqrt(s.noise.camera_rotation), std::sqrt(s.noise.translation),
               std::sqrt(s.noise.corner_px)};
  reportViews(views, use, rejected_because, o, s, &res);
  if (o.refine_intrinsics)
    res.intrinsics.fx = s.k[0], res.intrinsics.fy = s.k[1], res.intrinsics.cx = s.k[2], res.intrinsics.cy = s.k[3];
  if (!s.summary.IsSolutionUsable()) {
    res.reason = "Ceres: " + s.summary.message;
    return res;
  }
  if (s.covariance_failed || !cov.allFinite() || !res.X.matrix().allFinite() ||
      !std::isfinite(res.rms_reprojection_px)) {
    res.reason = "the solution or its covariance is not finite (poses or corners with absurd values?)";
    return res;
  }
  if (res.views_used < 6)
    res.warnings.push_back("only " + std::to_string(res.views_used) + " views used: 10 or more give a steadier result");
  res.ok = true;
  return res;
}

}  // namespace pomona::calib
