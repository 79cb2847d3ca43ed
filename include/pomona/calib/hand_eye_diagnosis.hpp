#pragma once
// Is a hand-eye fit believable, and if not, which installer's mistake explains the data?
//
// A correct set leaves residuals that corner noise and an arm's accuracy explain: the noise the
// pose objective fits (HandEyeNoiseEstimate) is below a few milliradians and millimetres. The
// mistakes installers make leave residuals of centimetres and degrees (issue 14): the wrong
// --mode, poses given as T_gripper_base, a quaternion written w x y z in the x y z w columns,
// translations in millimetres, images paired one pose row off. diagnoseHandEye solves again
// under each of these readings of the same data and names the one that fits.
//
// The wrong mode and inverted poses are one and the same to the data: the solver sees
// A = T_base_gripper^-1 (eye-in-hand) or T_base_gripper (eye-to-hand), so reading the poses
// inverted is reading them in the other mode. The solution tells the two apart: the transform
// fixed to the gripper (the camera in eye-in-hand, the board in eye-to-hand) is the short one.
#include <string>
#include <vector>

#include "pomona/calib/hand_eye.hpp"

namespace pomona::calib {

// What counts as "explained by the sensors". Defaults: an industrial arm or cobot is accurate to
// about 1 mrad / 1-3 mm, a PnP board pose to a few mrad / mm; 10x that is no longer noise.
struct HandEyePlausibility {
  double max_robot_rotation_rad = 0.01;   // fitted robot rotation noise, per axis, 1 sigma
  double max_camera_rotation_rad = 0.02;  // fitted board-pose rotation noise
  double max_translation_m = 0.02;        // fitted translation noise (robot and camera together)
  double min_improvement = 0.5;           // an alternative must cut the reprojection RMS at least to this share
  bool IsValid(std::string* why) const;
};

// Empty when the result's fitted noise is within the limits, else what exceeds them.
std::string implausibility(const HandEyeResult& result, const HandEyePlausibility& limits = {});

// other_mode and inverted_poses are one trial (see above); the solution decides which it names.
enum class PoseMistake { none, other_mode, inverted_poses, quaternion_wxyz, millimetres, pairing_shift };

struct HandEyeAlternative {
  PoseMistake mistake = PoseMistake::none;
  int pairing_shift = 0;                        // pairing_shift: image k read with pose row k + shift
  HandEyeMode mode = HandEyeMode::eye_in_hand;  // the mode solved under
  bool ok = false;
  double rms_px = 0;  // reprojection RMS of the alternative's fit
  bool plausible = false;
  std::string description;  // "poses read as T_gripper_base", ...
};

struct HandEyeDiagnosis {
  bool plausible = true;                         // the fit as given is explained by the sensors
  std::string why;                               // when not: which fitted noise is too large
  std::vector<HandEyeAlternative> alternatives;  // all tried, lowest RMS first
  int best = -1;                                 // index of the alternative that explains the data, or -1
  std::string message;                           // for the user: the likely mistake and how to rerun
};

// The robot pose as read under a mistake: inverted, its quaternion re-read from w x y z, or its
// translation from millimetres (other_mode and pairing shifts leave the pose as it is).
Pose reinterpretRobotPose(const Pose& T_base_gripper_as_read, PoseMistake mistake);

// views: as solved (result = solveHandEye(views, K, options)); robot_poses: every pose row in
// file order, view_rows[i] the row views[i] was paired with (both empty: the views are
// consecutive rows). Alternatives are solved only when the given fit is implausible.
HandEyeDiagnosis diagnoseHandEye(const std::vector<HandEyeView>& views, const Intrinsics& K,
                                 const HandEyeOptions& options, const HandEyeResult& result,
                                 const std::vector<Pose>& robot_poses = {}, const std::vector<int>& view_rows = {},
                                 const HandEyePlausibility& limits = {});

}  // namespace pomona::calib
