#include "pomona/calib/hand_eye_check.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>

#include "pomona/error.hpp"
#include "view_noise.hpp"

namespace pomona::calib {

namespace {

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// Mean of rigid transforms: translation mean, rotation the chordal mean (the nearest rotation
// to the sum of the matrices).
Pose meanPose(const std::vector<Pose>& poses) {
  Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  for (const Pose& p : poses) sum += p.linear(), t += p.translation();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(sum, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1 : 1;
  Pose out = Pose::Identity();
  out.linear() = svd.matrixU() * D * svd.matrixV().transpose();
  out.translation() = t / static_cast<double>(poses.size());
  return out;
}

}  // namespace

HandEyeCheck checkHandEye(const std::vector<HandEyeView>& views, const Intrinsics& K, HandEyeMode mode, const Pose& X,
                          const Pose* Y_stored) {
  std::string why;
  if (!K.IsValid(&why)) throw Error("hand-eye check intrinsics: " + why);
  if (views.size() < 2)
    throw Error("hand-eye check: " + std::to_string(views.size()) + " views with the board (need 2 or more)");
  if (!X.matrix().allFinite()) throw Error("hand-eye check: the stored calibration is not finite");
  for (const auto& v : views)
    if (v.corners_px.size() != v.board_points.size() || v.corners_px.empty() ||
        !v.T_base_gripper.matrix().allFinite() || !v.T_camera_board.matrix().allFinite())
      throw Error("hand-eye check: view '" + v.name + "' has mismatched corners or non-finite poses");
  HandEyeCheck out;
  if (Y_stored) {
    out.Y = *Y_stored;
    out.board_refit = false;
  } else {
    std::vector<Pose> ys;
    for (const auto& v : views)
      ys.push_back(detail::gripperMotion(mode, v.T_base_gripper).inverse() * X * v.T_camera_board);
    out.Y = meanPose(ys);
  }
  const Pose Xi = X.inverse();
  std::vector<double> rms, mm;
  for (const auto& v : views) {
    const Pose C = Xi * detail::gripperMotion(mode, v.T_base_gripper) * out.Y;
    double sq = 0, d = 0;
    for (size_t i = 0; i < v.corners_px.size(); ++i) {
      const Eigen::Vector3d p = C * v.board_points[i];
      sq += (K.project(p) - v.corners_px[i]).squaredNorm();
      d += (p - v.T_camera_board * v.board_points[i]).norm();
    }
    HandEyeCheckView cv;
    cv.name = v.name;
    cv.rms_px = std::sqrt(sq / static_cast<double>(v.corners_px.size()));
    cv.mean_mm = 1000 * d / static_cast<double>(v.corners_px.size());
    out.max_rms_px = std::max(out.max_rms_px, cv.rms_px);
    rms.push_back(cv.rms_px), mm.push_back(cv.mean_mm);
    out.views.push_back(cv);
  }
  out.median_rms_px = median(rms);
  out.median_mm = median(mm);
  return out;
}

}  // namespace pomona::calib
