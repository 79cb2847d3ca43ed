#pragma once
// One apple seen from several arm poses is one fruit: fits from successive frames, in a fixed
// world frame (the arm base), are associated with the fruits already known and fused.
//
// Association is geometric first: two distinct apples cannot interpenetrate, so their centres
// are at least r1 + r2 > 2 r_min apart, and an observation whose centre lies within
// distinct_radii * r_min (1.5 < 2) of a known fruit can only be that fruit. Within a frame the
// pairing is one-to-one, nearest (in Mahalanobis distance) first; a second fit of the same
// frame within that distance of a fruit is the same apple (two boxes fitted one apple) and takes
// its id without being fused. So no two fruits are ever that close: fruits that fusion brings
// closer are merged into the one with more views.
// Fusion is information-weighted (the product of the Gaussians):
//   P = (P_f^-1 + R^-1)^-1,  c = P (P_f^-1 c_f + R^-1 c_o),
// with R the fit's covariance plus pose_sigma_m^2 per axis. An observation whose Mahalanobis
// distance^2 d^2 to the fruit exceeds gate_chi2 disagrees with it beyond both sigmas; its R is
// scaled by d^2 / gate_chi2 (a Huber-type weight), so a bad fit pulls little and a bad first
// view cannot lock the fruit out of later, better ones.
// A fruit the camera should have seen but that no observation joined takes a miss (the caller
// decides what "should have seen" means: Pipeline asks that its centre project into the image
// and nothing stand in front of at least half of its disc). A fruit with at least
// drop_after_misses misses, and more misses than views, is dropped: a bad fit that made a
// phantom fruit beside the real one is seen once and then missed, while a real fruit seen in
// most frames stays through an occasional miss.
#include <string>
#include <vector>

#include "pomona/types.hpp"

namespace pomona::fusion {

struct FusionOptions {
  bool enabled = true;          // false: each frame's fruits stand alone (no ids carried over)
  double gate_chi2 = 16.27;     // chi-square(3 dof) at 99.9 %: beyond, the observation is down-weighted
  double distinct_radii = 1.5;  // centres at least this many (smaller) radii apart are different apples
  // Error shared by all of one view's fruits that the fit's sigmas do not hold: the arm's pose
  // repeatability and the hand-eye error (1 sigma per axis, metres).
  double pose_sigma_m = 0.002;
  int drop_after_misses = 2;  // 0 = never drop
  bool IsValid(std::string* why) const;
};

struct FruitObservation {
  Eigen::Vector3d center_m = Eigen::Vector3d::Zero();                  // world frame
  Eigen::Matrix3d covariance_m2 = Eigen::Matrix3d::Identity() * 1e-6;  // of the centre, world frame
  double radius_m = 0;
  double radius_sigma_m = 0;
};

struct TrackedFruit {
  int id = -1;                                         // stable over frames, never reused
  Eigen::Vector3d center_m = Eigen::Vector3d::Zero();  // world frame
  Eigen::Matrix3d covariance_m2 = Eigen::Matrix3d::Zero();
  double radius_m = 0;
  double radius_sigma_m = 0;
  int n_views = 0;         // observations fused
  int n_downweighted = 0;  // of those, outside the gate
  int n_misses = 0;        // frames that should have seen it and did not
  int first_frame = 0, last_frame = 0;
  Eigen::Vector3d centerSigma() const { return covariance_m2.diagonal().cwiseMax(0).cwiseSqrt(); }
};

class FruitTracker {
 public:
  explicit FruitTracker(const FusionOptions& options = {});  // throws pomona::Error if invalid

  // The fruit id of each observation, in order (a new id where no fruit is near). Observations
  // with a non-finite centre, a radius <= 0 or a covariance that is not positive definite
  // throw pomona::Error naming the index.
  std::vector<int> update(const std::vector<FruitObservation>& observations, int frame);
  // A frame that should have seen these fruits did not (ids unknown are ignored); drops the
  // fruits that qualify (see above) and returns their ids.
  std::vector<int> miss(const std::vector<int>& ids);
  // Removes a picked fruit; false when no fruit has that id.
  bool markPicked(int id);
  const std::vector<TrackedFruit>& fruits() const { return fruits_; }
  const TrackedFruit* find(int id) const;
  void clear();

 private:
  const TrackedFruit* sameApple(const Eigen::Vector3d& center_m,
                                double radius_m) const;  // nearest within distinct_radii
  void mergeSameApples(std::vector<int>* ids);

  FusionOptions options_;
  std::vector<TrackedFruit> fruits_;
  int next_id_ = 0;
};

}  // namespace pomona::fusion
