#include "pomona/fusion/fruit_tracker.hpp"

#include <Eigen/Cholesky>

#include <algorithm>
#include <cmath>
#include <tuple>

#include "pomona/error.hpp"

namespace pomona::fusion {

bool FusionOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& w) {
    if (why) *why = w;
    return false;
  };
  if (!(std::isfinite(gate_chi2) && gate_chi2 > 0)) return fail("gate_chi2: must be > 0");
  if (!(std::isfinite(distinct_radii) && distinct_radii > 0 && distinct_radii <= 2))
    return fail("distinct_radii: must be in (0, 2] (two apples' centres are at least 2 radii apart)");
  if (!(std::isfinite(pose_sigma_m) && pose_sigma_m >= 0 && pose_sigma_m < 1))
    return fail("pose_sigma_m: must be in [0, 1) metres");
  if (drop_after_misses < 0) return fail("drop_after_misses: must be >= 0");
  return true;
}

FruitTracker::FruitTracker(const FusionOptions& options) : options_(options) {
  std::string why;
  if (!options_.IsValid(&why)) throw Error("fusion options: " + why);
}

const TrackedFruit* FruitTracker::find(int id) const {
  for (const TrackedFruit& f : fruits_)
    if (f.id == id) return &f;
  return nullptr;
}

bool FruitTracker::markPicked(int id) {
  const auto it = std::find_if(fruits_.begin(), fruits_.end(), [id](const TrackedFruit& f) { return f.id == id; });
  if (it == fruits_.end()) return false;
  fruits_.erase(it);
  return true;
}

void FruitTracker::clear() { fruits_.clear(); }

std::vector<int> FruitTracker::miss(const std::vector<int>& ids) {
  std::vector<int> dropped;
  for (int id : ids)
    for (TrackedFruit& f : fruits_)
      if (f.id == id) ++f.n_misses;
  if (options_.drop_after_misses == 0) return dropped;
  const auto gone = [&](const TrackedFruit& f) {
    return f.n_misses >= options_.drop_after_misses && f.n_misses > f.n_views;
  };
  for (const TrackedFruit& f : fruits_)
    if (gone(f)) dropped.push_back(f.id);
  fruits_.erase(std::remove_if(fruits_.begin(), fruits_.end(), gone), fruits_.end());
  return dropped;
}

namespace {

void checkObservation(const FruitObservation& o, size_t i) {
  const std::string where = "fruit observation " + std::to_string(i) + ": ";
  if (!o.center_m.allFinite()) throw Error(where + "centre is not finite");
  if (!(std::isfinite(o.radius_m) && o.radius_m > 0)) throw Error(where + "radius must be > 0");
  if (!(std::isfinite(o.radius_sigma_m) && o.radius_sigma_m >= 0)) throw Error(where + "radius sigma must be >= 0");
  if (!o.covariance_m2.allFinite() || (o.covariance_m2 - o.covariance_m2.transpose()).cwiseAbs().maxCoeff() > 1e-12 ||
      o.covariance_m2.llt().info() != Eigen::Success)
    throw Error(where + "covariance must be symmetric positive definite");
}

// Information-weighted product of two Gaussians (scalar: the radius).
void fuseScalar(double& x, double& sigma, double xo, double sigma_o) {
  const double a = sigma > 0 ? 1 / (sigma * sigma) : 0, b = sigma_o > 0 ? 1 / (sigma_o * sigma_o) : 0;
  if (a + b <= 0) {
    x = (x + xo) / 2;
    return;
  }
  x = (a * x + b * xo) / (a + b);
  sigma = std::sqrt(1 / (a + b));
}

}  // namespace

std::vector<int> FruitTracker::update(const std::vector<FruitObservation>& obs, int frame) {
  for (size_t i = 0; i < obs.size(); ++i) checkObservation(obs[i], i);
  std::vector<int> ids(obs.size(), -1);
  const Eigen::Matrix3d pose_cov = Eigen::Matrix3d::Identity() * options_.pose_sigma_m * options_.pose_sigma_m;
  // Candidate pairs: geometrically the same apple; nearest in Mahalanobis distance first.
  std::vector<std::tuple<double, size_t, size_t>> pairs;  // d^2, observation, fruit
  if (options_.enabled)
    for (size_t i = 0; i < obs.size(); ++i)
      for (size_t k = 0; k < fruits_.size(); ++k) {
        const TrackedFruit& f = fruits_[k];
        const Eigen::Vector3d d = obs[i].center_m - f.center_m;
        if (d.norm() >= options_.distinct_radii * std::min(obs[i].radius_m, f.radius_m)) continue;
        const Eigen::Matrix3d S = f.covariance_m2 + obs[i].covariance_m2 + pose_cov;
        pairs.emplace_back(d.dot(S.ldlt().solve(d)), i, k);
      }
  std::sort(pairs.begin(), pairs.end());
  std::vector<bool> fruit_taken(fruits_.size(), false);
  for (const auto& [d2, i, k] : pairs) {
    if (ids[i] >= 0 || fruit_taken[k]) continue;
    fruit_taken[k] = true;
    TrackedFruit& f = fruits_[k];
    ids[i] = f.id;
    Eigen::Matrix3d R = obs[i].covariance_m2 + pose_cov;
    double radius_sigma = obs[i].radius_sigma_m;
    if (d2 > options_.gate_chi2) {
      R *= d2 / options_.gate_chi2;
      radius_sigma *= std::sqrt(d2 / options_.gate_chi2);
      ++f.n_downweighted;
    }
    const Eigen::Matrix3d Pi = f.covariance_m2.inverse(), Ri = R.inverse();
    const Eigen::Matrix3d P = (Pi + Ri).inverse();
    f.center_m = P * (Pi * f.center_m + Ri * obs[i].center_m);
    f.covariance_m2 = (P + P.transpose()) / 2;
    fuseScalar(f.radius_m, f.radius_sigma_m, obs[i].radius_m, radius_sigma);
    ++f.n_views;
    f.last_frame = frame;
  }
  if (!options_.enabled) fruits_.clear();
  for (size_t i = 0; i < obs.size(); ++i) {
    if (ids[i] >= 0) continue;
    TrackedFruit f;
    f.id = next_id_++;
    f.center_m = obs[i].center_m;
    f.covariance_m2 = obs[i].covariance_m2 + pose_cov;
    f.radius_m = obs[i].radius_m;
    f.radius_sigma_m = obs[i].radius_sigma_m;
    f.n_views = 1;
    f.first_frame = f.last_frame = frame;
    fruits_.push_back(f);
    ids[i] = f.id;
  }
  return ids;
}

}  // namespace pomona::fusion
