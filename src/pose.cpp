#include "pomona/pose.hpp"

#include <cmath>

#include "pomona/error.hpp"

namespace pomona {

Pose poseFromXyzQuaternion(const std::vector<double>& v, const std::string& field, double max_translation_m) {
  if (v.size() != 7) throw Error(field + ": expected 7 values tx ty tz qx qy qz qw, got " + std::to_string(v.size()));
  for (size_t i = 0; i < v.size(); ++i)
    if (!std::isfinite(v[i])) throw Error(field + ": value " + std::to_string(i + 1) + " is not finite");
  const Eigen::Quaterniond q(v[6], v[3], v[4], v[5]);  // Eigen's constructor takes w first
  if (std::abs(q.norm() - 1) > 1e-3)
    throw Error(field + ": quaternion (x y z w) has norm " + std::to_string(q.norm()) + ", expected 1");
  const Eigen::Vector3d t(v[0], v[1], v[2]);
  if (t.norm() > max_translation_m)
    throw Error(field + ": translation " + std::to_string(t.norm()) + " m is beyond the limit of " +
                std::to_string(max_translation_m) + " m (metres expected)");
  Pose T = Pose::Identity();
  T.linear() = q.normalized().toRotationMatrix();
  T.translation() = t;
  return T;
}

bool isRigid(const Pose& T, std::string* why, double tolerance) {
  auto fail = [&](const std::string& w) {
    if (why) *why = w;
    return false;
  };
  if (!T.matrix().allFinite()) return fail("has a non-finite entry");
  if ((T.matrix().row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-9)
    return fail("last row is not 0 0 0 1");
  const Eigen::Matrix3d R = T.linear();
  const double orth = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (orth > tolerance) return fail("rotation is not orthonormal (|R^T R - I| = " + std::to_string(orth) + ")");
  if (R.determinant() < 0) return fail("rotation is a reflection (determinant -1)");
  return true;
}

void checkPose(const Pose& T, const std::string& field) {
  std::string why;
  if (!isRigid(T, &why)) throw Error(field + ": not a rigid transform: " + why);
}

Pose cameraInBase(calib::HandEyeMode mode, const Pose& T_handeye, const std::optional<Pose>& T_base_gripper,
                  const std::string& name, const std::string& pose_name) {
  if (mode == calib::HandEyeMode::eye_in_hand) {
    if (!T_base_gripper) throw Error(name + " is eye-in-hand: " + pose_name + " is required");
    checkPose(*T_base_gripper, "T_base_gripper");
    return *T_base_gripper * T_handeye;
  }
  if (T_base_gripper) throw Error(name + " is eye-to-hand (a fixed camera): " + pose_name + " does not apply");
  return T_handeye;
}

}  // namespace pomona
