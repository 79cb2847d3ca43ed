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

// Information-weighted product of two Gaussians (the centre): P = (P^-1 + R^-1)^-1,
// c = P (P^-1 c + R^-1 c_o).
void fuseCentre(Eigen::Vector3d& c, Eigen::Matrix3d& P, const Eigen::Vector3d& co, const Eigen::Matrix3d& R) {
  const Eigen::Matrix3d Pi = P.inverse(), Ri = R.inverse();
  const Eigen::Matrix3d F = (Pi + Ri).inverse();
  c = F * (Pi * c + Ri * co);
  P = (F + F.transpose()) / 2;
}

}  // namespace

const TrackedFruit* FruitTracker::sameApple(const Eigen::Vector3d& c, double r) const {
  const TrackedFruit* best = nullptr;
  double best_d = 0;
  for (const TrackedFruit& f : fruits_) {
    const double d = (c - f.center_m).norm();
    if (d < options_.distinct_radii * std::min(r, f.radius_m) && (!best || d < best_d)) best = &f, best_d = d;
  }
  return best;
}

// Fusion moves centres, so two fruits can end up closer than two apples can be: they are one
// apple (seen through two fits that did not agree at first). The one with fewer views (the
// later on a tie) joins the other: information-weighted, views and misses added.
void FruitTracker::mergeSameApples(std::vector<int>* ids) {
  for (bool merged = true; merged;) {
    merged = false;
    for (size_t a = 0; a < fruits_.size() && !merged; ++a)
      for (size_t b = a + 1; b < fruits_.size() && !merged; ++b) {
        TrackedFruit &fa = fruits_[a], &fb = fruits_[b];
        if ((fa.center_m - fb.center_m).norm() >= options_.distinct_radii * std::min(fa.radius_m, fb.radius_m))
          continue;
        const bool a_stays = fa.n_views >= fb.n_views;
        TrackedFruit &keep = a_stays ? fa : fb, &gone = a_stays ? fb : fa;
        fuseCentre(keep.center_m, keep.covariance_m2, gone.center_m, gone.covariance_m2);
        fuseScalar(keep.radius_m, keep.radius_sigma_m, gone.radius_m, gone.radius_sigma_m);
        keep.n_views += gone.n_views, keep.n_downweighted += gone.n_downweighted, keep.n_misses += gone.n_misses;
        keep.first_frame = std::min(keep.first_frame, gone.first_frame);
        keep.last_frame = std::max(keep.last_frame, gone.last_frame);
        for (int& id : *ids)
          if (id == gone.id) id = keep.id;
        fruits_.erase(fruits_.begin() + static_cast<std::ptrdiff_t>(a_stays ? b : a));
        merged = true;
      }
  }
}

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
    fuseCentre(f.center_m, f.covariance_m2, obs[i].center_m, R);
    fuseScalar(f.radius_m, f.radius_sigma_m, obs[i].radius_m, radius_sigma);
    ++f.n_views;
    f.last_frame = frame;
  }
  if (!options_.enabled) fruits_.clear();
  // The rest: a fit within distinct_radii of a fruit is that apple even when the fruit already
  // took another of this frame's fits (in a crowded canopy a neighbour's box can fit the same
  // apple); it gets that fruit's id and is not fused a second time (it shares the frame's
  // points and errors). Only a fit with no fruit near founds one, the most certain first.
  std::vector<size_t> rest;
  for (size_t i = 0; i < obs.size(); ++i)
    if (ids[i] < 0) rest.push_back(i);
  std::stable_sort(rest.begin(), rest.end(),
                   [&](size_t a, size_t b) { return obs[a].covariance_m2.trace() < obs[b].covariance_m2.trace(); });
  for (size_t i : rest) {
    if (const TrackedFruit* same = options_.enabled ? sameApple(obs[i].center_m, obs[i].radius_m) : nullptr) {
      ids[i] = same->id;
      continue;
    }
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
  if (options_.enabled) mergeSameApples(&ids);
  return ids;
}

}  // namespace pomona::fusion
