#include "pomona/calib/hand_eye_planning.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Dense>

#include "pomona/error.hpp"
#include "util/rng.hpp"
#include "view_noise.hpp"

namespace pomona::calib {

namespace {

using Mat12 = Eigen::Matrix<double, 12, 12>;

Pose perturbed(const Pose& T, const Eigen::Vector3d& w, const Eigen::Vector3d& t) {
  Pose out = T;
  out.linear() = T.linear() * rotationFromVector(w);
  out.translation() += t;
  return out;
}

detail::ViewNoiseLevels levelsOf(const PlanNoise& n) {
  detail::ViewNoiseLevels l;
  l.robot_rotation = n.robot_rotation_rad * n.robot_rotation_rad;
  l.camera_rotation = n.camera_rotation_rad * n.camera_rotation_rad;
  l.translation = n.translation_m * n.translation_m;
  l.corner_px = n.corner_px * n.corner_px;
  return l;
}

// Information J^T S^-1 J that one view (gripper pose B, camera seeing the board at C) adds to
// (X, Y), both perturbed on the right as in bench/handeye_bound.hpp.
Mat12 viewInformation(HandEyeMode mode, const Pose& X, const Pose& Y, const Pose& B, const Pose& C, const Intrinsics& K,
                      const std::vector<Eigen::Vector3d>& board_points, const detail::ViewNoiseLevels& levels) {
  const Pose A = detail::gripperMotion(mode, B);
  Eigen::Matrix<double, 6, 12> J;
  const double h = 1e-6;
  for (int k = 0; k < 12; ++k) {
    Eigen::Matrix<double, 12, 1> d = Eigen::Matrix<double, 12, 1>::Zero();
    d[k] = h;
    auto r = [&](const Eigen::Matrix<double, 12, 1>& th) {
      return detail::poseResidual(perturbed(X, th.segment<3>(0), th.segment<3>(3)), A,
                                  perturbed(Y, th.segment<3>(6), th.segment<3>(9)), C);
    };
    J.col(k) = (r(d) - r(-d)) / (2 * h);
  }
  HandEyeView v;
  v.T_base_gripper = B;
  v.T_camera_board = C;
  v.board_points = board_points;
  const detail::ViewNoiseShapes shapes = detail::viewNoiseShapes(v, mode, X, Y, K);
  detail::Mat6 S = levels.covariance(shapes);
  S.diagonal() += detail::Vec6::Constant(1e-14);  // keeps S invertible for a noise-free term set
  return J.transpose() * S.ldlt().solve(J);
}

// A weak prior (1 rad, 1 m on X and Y) so that the information is invertible before it has
// enough views; far below what any view adds.
Mat12 weakPrior() { return Mat12::Identity(); }

double criterion(const Mat12& F, double lever_m, Eigen::Matrix<double, 6, 6>* cov_x = nullptr) {
  const Mat12 C = F.ldlt().solve(Mat12::Identity());
  if (cov_x) *cov_x = C.topLeftCorner<6, 6>();
  return C.block<3, 3>(3, 3).trace() + lever_m * lever_m * C.block<3, 3>(0, 0).trace();
}

std::vector<PlannedPose> greedy(Mat12 F, HandEyeMode mode, const Pose& X, const Pose& Y, const Intrinsics& K,
                                const BoardDefinition& board, int n, const detail::ViewNoiseLevels& levels,
                                const PosePlanOptions& o, std::vector<PlannedPose> candidates) {
  const std::vector<Eigen::Vector3d> P = board.objectPoints();
  std::vector<Mat12> info;
  info.reserve(candidates.size());
  for (const auto& c : candidates)
    info.push_back(viewInformation(mode, X, Y, c.T_base_gripper, c.T_camera_board, K, P, levels));
  std::vector<PlannedPose> out;
  std::vector<bool> taken(candidates.size(), false);
  for (int k = 0; k < n; ++k) {
    double best = std::numeric_limits<double>::infinity();
    int best_i = -1;
    for (size_t i = 0; i < candidates.size(); ++i) {
      if (taken[i]) continue;
      const double c = criterion(F + info[i], o.lever_m);
      if (c < best) best = c, best_i = static_cast<int>(i);
    }
    if (best_i < 0) break;
    taken[static_cast<size_t>(best_i)] = true;
    F += info[static_cast<size_t>(best_i)];
    PlannedPose p = candidates[static_cast<size_t>(best_i)];
    Eigen::Matrix<double, 6, 6> cov;
    criterion(F, o.lever_m, &cov);
    p.sigma_rotation_rad = cov.diagonal().head<3>().cwiseMax(0).cwiseSqrt();
    p.sigma_translation_m = cov.diagonal().tail<3>().cwiseMax(0).cwiseSqrt();
    out.push_back(p);
  }
  return out;
}

}  // namespace

bool PosePlanOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (!workspace_min.allFinite() || !workspace_max.allFinite() ||
      (workspace_max.array() <= workspace_min.array()).any())
    return fail("workspace_max must exceed workspace_min on every axis");
  if (!(min_distance_m > 0 && max_distance_m > min_distance_m)) return fail("0 < min_distance_m < max_distance_m");
  if (!(max_tilt_rad >= 0 && max_tilt_rad < 1.4 && max_roll_rad >= 0 && max_roll_rad <= M_PI))
    return fail("max_tilt_rad in [0, 1.4) and max_roll_rad in [0, pi]");
  if (!(margin_px >= 0) || !(lever_m >= 0) || !(workspace_margin_m >= 0))
    return fail("margin_px, lever_m and workspace_margin_m must be >= 0");
  if (candidates < 1 || candidates > 100000) return fail("candidates must be in 1..100000");
  return true;
}

PosePlanOptions workspaceAround(const std::vector<HandEyeView>& views, PosePlanOptions o) {
  if (views.empty()) throw Error("workspaceAround: no views");
  if (!(o.workspace_margin_m >= 0)) throw Error("pose plan options: workspace_margin_m must be >= 0");
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (const auto& v : views)
    lo = lo.cwiseMin(v.T_base_gripper.translation()), hi = hi.cwiseMax(v.T_base_gripper.translation());
  o.workspace_min = lo - Eigen::Vector3d::Constant(o.workspace_margin_m);
  o.workspace_max = hi + Eigen::Vector3d::Constant(o.workspace_margin_m);
  return o;
}

std::vector<PlannedPose> candidatePoses(HandEyeMode mode, const Pose& X, const Pose& Y, const Intrinsics& K,
                                        const BoardDefinition& board, const PosePlanOptions& o) {
  std::string why;
  if (!o.IsValid(&why)) throw Error("pose plan options: " + why);
  if (!K.IsValid(&why)) throw Error("pose plan intrinsics: " + why);
  if (!board.IsValid(&why)) throw Error("pose plan board: " + why);
  const std::vector<Eigen::Vector3d> P = board.objectPoints();
  const Eigen::Vector3d centre((board.cols - 1) * board.square_m / 2, (board.rows - 1) * board.square_m / 2, 0);
  Rng rng(o.seed);
  std::vector<PlannedPose> out;
  // Rejection sampling; a bounded number of draws so that an infeasible workspace ends.
  for (int draw = 0; draw < 20 * o.candidates && static_cast<int>(out.size()) < o.candidates; ++draw) {
    const double tilt = o.max_tilt_rad * std::sqrt(rng.uniform()), az = rng.uniform(0, 2 * M_PI);
    const double d = rng.uniform(o.min_distance_m, o.max_distance_m);
    Pose C = Pose::Identity();
    C.linear() = rotationFromVector({tilt * std::cos(az), tilt * std::sin(az), 0}) *
                 rotationFromVector({0, 0, rng.uniform(-o.max_roll_rad, o.max_roll_rad)});
    const Eigen::Vector3d target(rng.uniform(-0.15, 0.15) * d, rng.uniform(-0.1, 0.1) * d, d);
    C.translation() = target - C.linear() * centre;
    bool inside = true;
    for (const auto& p : P) {
      const Eigen::Vector3d q = C * p;
      const Eigen::Vector2d uv = K.project(q);
      inside &= q.z() > 0.05 && uv.x() > o.margin_px && uv.y() > o.margin_px && uv.x() < K.width - o.margin_px &&
                uv.y() < K.height - o.margin_px;
      if (!inside) break;
    }
    if (!inside) continue;
    const Pose B = mode == HandEyeMode::eye_in_hand ? Pose(Y * C.inverse() * X.inverse()) : Pose(X * C * Y.inverse());
    const Eigen::Vector3d t = B.translation();
    if ((t.array() < o.workspace_min.array()).any() || (t.array() > o.workspace_max.array()).any()) continue;
    PlannedPose pp;
    pp.T_base_gripper = B;
    pp.T_camera_board = C;
    out.push_back(pp);
  }
  return out;
}

std::vector<PlannedPose> suggestNextPoses(const std::vector<HandEyeView>& views, const HandEyeResult& result,
                                          const Intrinsics& K, const BoardDefinition& board, int n,
                                          const PosePlanOptions& o, const std::vector<PlannedPose>& given) {
  if (!result.ok) throw Error("suggestNextPoses: the hand-eye result is not solved (" + result.reason + ")");
  if (result.views.size() != views.size()) throw Error("suggestNextPoses: the result is not of these views");
  if (n < 0) throw Error("suggestNextPoses: n must be >= 0");
  const PlanNoise typical;
  PlanNoise noise;
  noise.robot_rotation_rad = std::max(result.noise.robot_rotation_rad, 0.1 * typical.robot_rotation_rad);
  noise.camera_rotation_rad = result.noise.camera_rotation_rad;
  noise.translation_m = std::max(result.noise.translation_m, 0.1 * typical.translation_m);
  noise.corner_px = std::max(result.noise.corner_px, 0.1 * typical.corner_px);
  const detail::ViewNoiseLevels levels = levelsOf(noise);
  Mat12 F = weakPrior();
  for (size_t v = 0; v < views.size(); ++v)
    if (result.views[v].used)
      F += viewInformation(result.mode, result.X, result.Y, views[v].T_base_gripper, views[v].T_camera_board, K,
                           views[v].board_points, levels);
  std::vector<PlannedPose> candidates = given.empty()
                                            ? candidatePoses(result.mode, result.X, result.Y, K, board,
                                                             o.workspace_from_views ? workspaceAround(views, o) : o)
                                            : given;
  return greedy(F, result.mode, result.X, result.Y, K, board, n, levels, o, std::move(candidates));
}

std::vector<PlannedPose> planPoses(HandEyeMode mode, const Pose& X, const Pose& Y, const Intrinsics& K,
                                   const BoardDefinition& board, int n, const PlanNoise& noise,
                                   const PosePlanOptions& o) {
  if (n < 3) throw Error("planPoses: a hand-eye set needs 3 or more poses (10 or more recommended)");
  if (!X.matrix().allFinite() || !Y.matrix().allFinite()) throw Error("planPoses: non-finite guess of X or Y");
  return greedy(weakPrior(), mode, X, Y, K, board, n, levelsOf(noise), o, candidatePoses(mode, X, Y, K, board, o));
}

void predictedSigmas(HandEyeMode mode, const Pose& X, const Pose& Y, const Intrinsics& K, const BoardDefinition& board,
                     const std::vector<Pose>& B, const PlanNoise& noise, Eigen::Vector3d* sigma_t,
                     Eigen::Vector3d* sigma_r) {
  const detail::ViewNoiseLevels levels = levelsOf(noise);
  const std::vector<Eigen::Vector3d> P = board.objectPoints();
  Mat12 F = weakPrior();
  for (const Pose& b : B) {
    const Pose C = X.inverse() * detail::gripperMotion(mode, b) * Y;
    F += viewInformation(mode, X, Y, b, C, K, P, levels);
  }
  Eigen::Matrix<double, 6, 6> cov;
  criterion(F, 0, &cov);
  if (sigma_r) *sigma_r = cov.diagonal().head<3>().cwiseMax(0).cwiseSqrt();
  if (sigma_t) *sigma_t = cov.diagonal().tail<3>().cwiseMax(0).cwiseSqrt();
}

}  // namespace pomona::calib
