#include "pomona/calib/hand_eye_diagnosis.hpp"

#include <algorithm>
#include <cmath>

#include "pomona/error.hpp"
#include "util/format.hpp"

namespace pomona::calib {

namespace {

HandEyeMode otherMode(HandEyeMode m) {
  return m == HandEyeMode::eye_in_hand ? HandEyeMode::eye_to_hand : HandEyeMode::eye_in_hand;
}

std::string modeFlag(HandEyeMode m) { return m == HandEyeMode::eye_in_hand ? "eye-in-hand" : "eye-to-hand"; }

}  // namespace

bool HandEyePlausibility::IsValid(std::string* why) const {
  if (max_robot_rotation_rad > 0 && max_camera_rotation_rad > 0 && max_translation_m > 0 && min_improvement > 0 &&
      min_improvement < 1)
    return true;
  if (why) *why = "plausibility limits must be positive and min_improvement in (0, 1)";
  return false;
}

std::string implausibility(const HandEyeResult& r, const HandEyePlausibility& l) {
  std::string why;
  auto add = [&](const std::string& s) { why += (why.empty() ? "" : "; ") + s; };
  if (r.noise.robot_rotation_rad > l.max_robot_rotation_rad)
    add("the residuals need " + util::fixedDecimals(r.noise.robot_rotation_rad * 180 / M_PI, 2) +
        " deg of robot rotation error (limit " + util::fixedDecimals(l.max_robot_rotation_rad * 180 / M_PI, 2) + ")");
  if (r.noise.camera_rotation_rad > l.max_camera_rotation_rad)
    add(util::fixedDecimals(r.noise.camera_rotation_rad * 180 / M_PI, 2) + " deg of board-pose rotation error (limit " +
        util::fixedDecimals(l.max_camera_rotation_rad * 180 / M_PI, 2) + ")");
  if (r.noise.translation_m > l.max_translation_m)
    add(util::fixedDecimals(r.noise.translation_m * 1000, 1) + " mm of translation error (limit " +
        util::fixedDecimals(l.max_translation_m * 1000, 1) + ")");
  return why;
}

Pose reinterpretRobotPose(const Pose& B, PoseMistake mistake) {
  Pose out = B;
  switch (mistake) {
    case PoseMistake::inverted_poses: return B.inverse();
    case PoseMistake::quaternion_wxyz: {
      // Read as (x, y, z, w) = (a, b, c, d) from columns that held (w, x, y, z) = (a, b, c, d).
      // The sign of q is free: -q re-read is minus the re-read q, the same rotation.
      const Eigen::Quaterniond q(B.linear());
      out.linear() = Eigen::Quaterniond(q.x(), q.y(), q.z(), q.w()).normalized().toRotationMatrix();
      return out;
    }
    case PoseMistake::millimetres: out.translation() *= 1e-3; return out;
    case PoseMistake::none:
    case PoseMistake::other_mode:
    case PoseMistake::pairing_shift: return out;
  }
  return out;
}

HandEyeDiagnosis diagnoseHandEye(const std::vector<HandEyeView>& views, const Intrinsics& K, const HandEyeOptions& o,
                                 const HandEyeResult& result, const std::vector<Pose>& robot_poses_in,
                                 const std::vector<int>& view_rows_in, const HandEyePlausibility& limits) {
  std::string bad;
  if (!limits.IsValid(&bad)) throw Error("hand-eye plausibility: " + bad);
  if (robot_poses_in.empty() != view_rows_in.empty() || (!view_rows_in.empty() && view_rows_in.size() != views.size()))
    throw Error("diagnoseHandEye: robot_poses and view_rows go together, one row per view");
  std::vector<Pose> robot_poses = robot_poses_in;
  std::vector<int> view_rows = view_rows_in;
  if (robot_poses.empty())
    for (size_t i = 0; i < views.size(); ++i)
      robot_poses.push_back(views[i].T_base_gripper), view_rows.push_back(static_cast<int>(i));
  for (int row : view_rows)
    if (row < 0 || row >= static_cast<int>(robot_poses.size()))
      throw Error("diagnoseHandEye: a view row is outside the pose rows");

  HandEyeDiagnosis d;
  d.why = result.ok ? implausibility(result, limits) : "the solve failed: " + result.reason;
  d.plausible = d.why.empty();
  if (d.plausible) return d;

  // Quiet solves: an alternative is judged by its fit, not its warnings.
  auto trial = [&](std::vector<HandEyeView> vs, HandEyeMode mode, PoseMistake m, int shift, std::string description) {
    HandEyeAlternative a;
    a.mistake = m, a.pairing_shift = shift, a.mode = mode, a.description = std::move(description);
    HandEyeOptions ho = o;
    ho.mode = mode;
    if (static_cast<int>(vs.size()) >= ho.min_views) {
      try {
        const HandEyeResult r = solveHandEye(vs, K, ho);
        a.ok = r.ok;
        a.rms_px = r.rms_reprojection_px;
        a.plausible = r.ok && implausibility(r, limits).empty();
        if (m == PoseMistake::other_mode && r.ok) {
          // Which reading: the transform fixed to the gripper (X in eye-in-hand, Y in
          // eye-to-hand, under the user's mode) is the short one.
          const Pose& gripper_fixed = o.mode == HandEyeMode::eye_in_hand ? r.X : r.Y;
          const Pose& other = o.mode == HandEyeMode::eye_in_hand ? r.Y : r.X;
          if (gripper_fixed.translation().norm() < other.translation().norm()) {
            a.mistake = PoseMistake::inverted_poses;
            a.description = "poses read as T_gripper_base (inverted), --mode " + modeFlag(o.mode) + " kept";
          }
        }
      } catch (const Error&) {
        a.ok = false;
      }
    }
    d.alternatives.push_back(a);
  };
  trial(views, otherMode(o.mode), PoseMistake::other_mode, 0, "--mode " + modeFlag(otherMode(o.mode)));
  for (PoseMistake m : {PoseMistake::quaternion_wxyz, PoseMistake::millimetres}) {
    std::vector<HandEyeView> vs = views;
    for (auto& v : vs) v.T_base_gripper = reinterpretRobotPose(v.T_base_gripper, m);
    trial(vs, o.mode, m, 0,
          m == PoseMistake::quaternion_wxyz ? "quaternions read as w x y z" : "translations read as millimetres");
  }
  for (int shift : {1, -1, 2, -2}) {
    std::vector<HandEyeView> vs;
    for (size_t i = 0; i < views.size(); ++i) {
      const int row = view_rows[i] + shift;
      if (row < 0 || row >= static_cast<int>(robot_poses.size())) continue;
      vs.push_back(views[i]);
      vs.back().T_base_gripper = robot_poses[static_cast<size_t>(row)];
    }
    trial(vs, o.mode, PoseMistake::pairing_shift, shift,
          "each image paired with the pose " + std::to_string(std::abs(shift)) + " row" +
              (std::abs(shift) > 1 ? "s" : "") + (shift > 0 ? " below" : " above") + " its own");
  }
  std::stable_sort(d.alternatives.begin(), d.alternatives.end(),
                   [](const HandEyeAlternative& a, const HandEyeAlternative& b) {
                     if (a.ok != b.ok) return a.ok;
                     return a.rms_px < b.rms_px;
                   });
  const double given_rms = result.ok ? result.rms_reprojection_px : INFINITY;
  for (size_t i = 0; i < d.alternatives.size(); ++i) {
    const HandEyeAlternative& a = d.alternatives[i];
    if (a.ok && a.plausible && a.rms_px < limits.min_improvement * given_rms) {
      d.best = static_cast<int>(i);
      break;
    }
  }
  const std::string given =
      result.ok ? "RMS " + util::fixedDecimals(result.rms_reprojection_px, 2) + " px as given" : "no fit as given";
  if (d.best < 0) {
    d.message = "the data contradict a rigid hand-eye solution (" + d.why + "; " + given +
                "), and none of the usual mistakes (the other mode, inverted poses, w x y z quaternions, millimetres, "
                "images paired one or two rows off) explains them: check the board definition, the intrinsics and that "
                "each pose is the flange's at the moment its image was taken";
    return d;
  }
  HandEyeAlternative& b = d.alternatives[static_cast<size_t>(d.best)];
  const std::string fit = "RMS " + util::fixedDecimals(b.rms_px, 2) + " px if read so, " + given;  // for w x y z and mm
  switch (b.mistake) {
    case PoseMistake::inverted_poses:
      d.message = "poses look inverted (T_gripper_base given, T_base_gripper expected): RMS " +
                  util::fixedDecimals(b.rms_px, 2) + " px if read as T_gripper_base, " + given +
                  "; rerun with --poses-inverted";
      break;
    case PoseMistake::other_mode:
      d.message = "the setup looks " + modeFlag(b.mode) + ", not " + modeFlag(o.mode) + ": RMS " +
                  util::fixedDecimals(b.rms_px, 2) + " px with --mode " + modeFlag(b.mode) + ", " + given +
                  "; rerun with --mode " + modeFlag(b.mode);
      break;
    case PoseMistake::quaternion_wxyz:
      d.message = "quaternions look written w x y z (the columns expect x y z w): " + fit +
                  "; rerun with --quaternion-order wxyz (or fix the CSV header to image,tx,ty,tz,qw,qx,qy,qz)";
      break;
    case PoseMistake::millimetres:
      d.message = "pose translations look like millimetres: " + fit + "; rerun with --poses-unit mm";
      break;
    case PoseMistake::pairing_shift:
      d.message = "images and poses look paired " + std::to_string(std::abs(b.pairing_shift)) + " row" +
                  (std::abs(b.pairing_shift) > 1 ? "s" : "") + " off: RMS " + util::fixedDecimals(b.rms_px, 2) +
                  " px with " + b.description + ", " + given + "; fix the image column of the poses CSV";
      break;
    case PoseMistake::none: break;
  }
  return d;
}

}  // namespace pomona::calib
