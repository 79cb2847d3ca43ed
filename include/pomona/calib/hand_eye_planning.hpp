#pragma once
// Which robot pose to add next to a hand-eye set, and a full set of poses for a new
// installation, chosen by how much each view shrinks the uncertainty of X.
//
// A view at gripper pose B adds J^T S^-1 J to the information of (X, Y): J the Jacobian of its
// pose residual (view_noise.hpp) with respect to X and Y, S its noise covariance from the
// fitted noise levels (robot rotation through the lever arm, translation, board-pose rotation,
// PnP of its corners). Candidates are viewpoints that see the whole board (distance, tilt and
// roll ranges, corners inside the image) whose gripper pose lies inside the workspace; a greedy
// pick takes, one at a time, the candidate that most lowers
//     tr(Cov t_X) + lever_m^2 tr(Cov r_X),
// the translation variance of X plus its rotation variance seen at the lever arm.
#include <cstdint>
#include <string>
#include <vector>

#include "pomona/calib/board.hpp"
#include "pomona/calib/hand_eye.hpp"

namespace pomona::calib {

struct PosePlanOptions {
  Eigen::Vector3d workspace_min{-1.0, -1.0, -0.2};  // gripper position box, base frame, metres
  Eigen::Vector3d workspace_max{1.0, 1.0, 1.2};
  // suggestNextPoses: the box is instead the one around the views' gripper positions, grown by
  // workspace_margin_m: where this robot has already been is where it can go.
  bool workspace_from_views = true;
  double workspace_margin_m = 0.1;
  double min_distance_m = 0.35, max_distance_m = 0.8;  // camera to board centre
  double max_tilt_rad = 0.7;                           // board normal against the optical axis (40 deg)
  double max_roll_rad = 1.6;                           // about the optical axis
  double margin_px = 20;                               // every corner this far inside the image
  double lever_m = 0.25;                               // weight of X's rotation variance in the criterion
  int candidates = 1500;                               // viewpoints sampled
  std::uint64_t seed = 1;
  bool IsValid(std::string* why) const;
};

// The noise a new view is expected to carry: per axis, 1 sigma (as HandEyeNoiseEstimate).
// A planner without data uses typical values: 1 mrad / 1 mm robot, PnP from 0.3 px corners.
struct PlanNoise {
  double robot_rotation_rad = 0.001, camera_rotation_rad = 0, translation_m = 0.001, corner_px = 0.3;
};

struct PlannedPose {
  Pose T_base_gripper = Pose::Identity();
  Pose T_camera_board = Pose::Identity();                         // what the camera should then see
  Eigen::Vector3d sigma_translation_m = Eigen::Vector3d::Zero();  // of X, with this and all earlier poses added
  Eigen::Vector3d sigma_rotation_rad = Eigen::Vector3d::Zero();
};

// options with the workspace box around the views' gripper positions, grown by the margin.
PosePlanOptions workspaceAround(const std::vector<HandEyeView>& views, PosePlanOptions options);

// Feasible viewpoints for the given X, Y (the current estimate or the installer's guess).
std::vector<PlannedPose> candidatePoses(HandEyeMode mode, const Pose& X, const Pose& Y, const Intrinsics& K,
                                        const BoardDefinition& board, const PosePlanOptions& options);

// n poses to add to `views` (solved as `result`, ok), greedily, from `candidates` (empty:
// candidatePoses at the result's X and Y, in the workspace around the views when
// options.workspace_from_views). Noise: the result's fitted levels, floored at a tenth
// of PlanNoise's so that a lucky set does not plan on zero noise. Throws on an unsolved result.
std::vector<PlannedPose> suggestNextPoses(const std::vector<HandEyeView>& views, const HandEyeResult& result,
                                          const Intrinsics& K, const BoardDefinition& board, int n,
                                          const PosePlanOptions& options = {},
                                          const std::vector<PlannedPose>& candidates = {});

// A full set of n poses for a new installation from guesses of X and Y (a few centimetres and
// degrees off is fine: the plan needs the geometry, not the answer).
std::vector<PlannedPose> planPoses(HandEyeMode mode, const Pose& X_guess, const Pose& Y_guess, const Intrinsics& K,
                                   const BoardDefinition& board, int n, const PlanNoise& noise = {},
                                   const PosePlanOptions& options = {});

// 1-sigma of X's translation and rotation (right perturbation, as the Cramér–Rao bound) that a
// set of gripper poses gives, with the noise model above: for comparing sets of poses.
void predictedSigmas(HandEyeMode mode, const Pose& X, const Pose& Y, const Intrinsics& K, const BoardDefinition& board,
                     const std::vector<Pose>& T_base_gripper, const PlanNoise& noise,
                     Eigen::Vector3d* sigma_translation_m, Eigen::Vector3d* sigma_rotation_rad);

}  // namespace pomona::calib
