#include "pomona/plan/approach.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "pomona/error.hpp"

namespace pomona::plan {

bool ApproachOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (!(gripper_radius_m > 0) || !(standoff_m > 0)) return fail("gripper_radius_m and standoff_m must be positive");
  if (!(cone_half_angle_rad >= 0 && cone_half_angle_rad < M_PI / 2))
    return fail("cone_half_angle_rad must be in [0, pi/2)");
  if (rings < 0 || per_ring < 1) return fail("rings >= 0 and per_ring >= 1");
  if (axis && !(axis->allFinite() && axis->norm() > 1e-9)) return fail("axis must be a finite non-zero vector");
  if (!(voxel_inflation >= 0)) return fail("voxel_inflation must be >= 0");
  if (leaf_budget_voxels < 0) return fail("leaf_budget_voxels must be >= 0");
  return true;
}

std::string toString(Blocker b) {
  switch (b) {
    case Blocker::none: return "none";
    case Blocker::leaves: return "leaves";
    case Blocker::branch: return "branch";
    case Blocker::fruit: return "fruit";
  }
  return "none";
}

namespace {

double segmentDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double t = std::clamp((p - a).dot(ab) / std::max(ab.squaredNorm(), 1e-18), 0.0, 1.0);
  return (a + t * ab - p).norm();
}

Eigen::Vector3d coneAxis(const FruitSphere& f, const Eigen::Vector3d& cam, const ApproachOptions& o) {
  if (o.axis) return o.axis->normalized();
  const Eigen::Vector3d d = f.center_m - cam;
  return d.norm() > 1e-9 ? d.normalized() : Eigen::Vector3d::UnitZ();
}

std::vector<Eigen::Vector3d> directions(const Eigen::Vector3d& axis, const ApproachOptions& o) {
  std::vector<Eigen::Vector3d> out{axis};
  const Eigen::Vector3d u = axis.unitOrthogonal(), v = axis.cross(u);
  for (int r = 1; r <= o.rings; ++r) {
    const double th = o.cone_half_angle_rad * r / o.rings;
    for (int k = 0; k < o.per_ring; ++k) {
      const double ph = 2 * M_PI * (k + 0.5 * (r % 2)) / o.per_ring;
      out.push_back((std::cos(th) * axis + std::sin(th) * (std::cos(ph) * u + std::sin(ph) * v)).normalized());
    }
  }
  return out;
}

// The corridor test of every voxel q (relative to the fruit centre) against every direction
// (components ex, ey, ez): near2[j] takes the least squared distance from a voxel to direction
// j's segment -d * [a_lo, a_hi], count[j] the voxels closer than sqrt(reach2). Built for AVX2
// as well where the CPU has it (the same IEEE operations, no FMA: identical results).
#if defined(__has_feature)
#if __has_feature(address_sanitizer)
#define POMONA_SANITIZED 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__)
#define POMONA_SANITIZED 1
#endif
#if defined(__GNUC__) && defined(__x86_64__) && defined(__linux__) && !defined(POMONA_SANITIZED)
__attribute__((target_clones("avx2", "default")))
#endif
void accumulateCorridors(const std::vector<Eigen::Vector3d>& voxels, const std::vector<size_t>& which,
                         const Eigen::Vector3d& center, const double* ex, const double* ey, const double* ez,
                         size_t n_dir, double a_lo, double a_hi, double reach2, double* near2, double* count) {
  for (size_t i : which) {
    const Eigen::Vector3d q = voxels[i] - center;
    const double qx = q.x(), qy = q.y(), qz = q.z(), q2 = q.squaredNorm();
    for (size_t j = 0; j < n_dir; ++j) {
      const double qd = qx * ex[j] + qy * ey[j] + qz * ez[j];
      const double a = std::min(std::max(-qd, a_lo), a_hi);
      const double dist2 = std::max(0.0, q2 + 2 * a * qd + a * a);
      near2[j] = std::min(near2[j], dist2);
      count[j] += dist2 < reach2 ? 1.0 : 0.0;
    }
  }
}

}  // namespace

void approachBounds(const FruitSphere& f, const Eigen::Vector3d& cam, const ApproachOptions& o, Eigen::Vector3d* lo,
                    Eigen::Vector3d* hi) {
  const double reach = f.radius_m + o.standoff_m + o.gripper_radius_m + 0.05;
  *lo = f.center_m - Eigen::Vector3d::Constant(reach);
  *hi = f.center_m + Eigen::Vector3d::Constant(reach);
  (void)cam;
}

CorridorVoxels corridorVoxels(const FruitSphere& f, const std::vector<Eigen::Vector3d>& voxels, double voxel,
                              const Eigen::Vector3d& cam, const ApproachOptions& o, const std::vector<bool>& soft) {
  std::string why;
  if (!o.IsValid(&why)) throw Error("approach options: " + why);
  if (!f.center_m.allFinite() || !(f.radius_m > 0))
    throw Error("approach: fruit '" + f.id + "' has no finite centre and radius");
  if (!soft.empty() && soft.size() != voxels.size())
    throw Error("approach: " + std::to_string(soft.size()) + " voxel kinds for " + std::to_string(voxels.size()) +
                " voxels");
  const double vr = o.voxel_inflation * voxel;
  const double reach = vr + o.gripper_radius_m;  // a voxel closer than this to the segment blocks it
  // Voxels relative to the fruit centre, its own surface voxels dropped. With q = p - c, the
  // corridor of direction d is the segment -d * [r, r + standoff]; its closest point to q is
  // at a = clamp(-q.d, r, r + standoff), and |q + a d|^2 = |q|^2 + 2 a (q.d) + a^2: one dot
  // product per voxel and direction, a square root only for the nearest. Each voxel meets every
  // direction in one pass over a few per-direction accumulators (the directions' components
  // side by side, so the compiler vectorises across them): no voxels-by-directions matrix.
  // Rigid and soft (leaf) voxels apart, so that the loops below carry no branch on the kind.
  //
  // Every corridor lies in the shell sector S of directions within cone_half_angle_rad of -axis
  // between radii r and r + standoff, so a voxel's distance to S bounds its distance to each
  // from below. A leaf voxel counts only within reach; a rigid one also gives each direction's
  // clearance, its nearest. So the voxels near S go first, and a voxel farther from S than
  // reach and than every direction's nearest found among them can change nothing: it is left
  // out (the least and the count do not depend on the order: the same results).
  CorridorVoxels c;
  c.fruit = f;
  const Eigen::Vector3d axis = coneAxis(f, cam, o);
  c.directions = directions(axis, o);
  const double a_lo = f.radius_m, a_hi = f.radius_m + o.standoff_m, reach2 = reach * reach;
  const double cos_t = std::cos(o.cone_half_angle_rad), sin_t = std::sin(o.cone_half_angle_rad);
  auto boundSquared = [&](const Eigen::Vector3d& q, double rho2) {  // squared distance from q to S
    const double rho = std::sqrt(rho2);
    if (!(rho > 0)) return a_lo * a_lo;
    const double cos_a = -q.dot(axis) / rho;
    if (cos_a >= cos_t) {  // inside the cone: the radial gap
      const double gap = std::max({0.0, rho - a_hi, a_lo - rho});
      return gap * gap;
    }
    // Beyond it: the nearest point lies on the cone's edge in the plane of q and the axis.
    const double sin_a = std::sqrt(std::max(0.0, 1 - cos_a * cos_a));
    const double cos_off = cos_a * cos_t + sin_a * sin_t;  // cos(angle from the edge)
    const double t = std::clamp(rho * cos_off, a_lo, a_hi);
    return std::max(0.0, rho2 + t * t - 2 * rho * t * cos_off);
  };
  std::vector<size_t> kept[2];                     // [0] rigid, [1] soft: near S
  std::vector<std::pair<double, size_t>> farther;  // rigid voxels beyond reach of S, with their bound
  for (size_t i = 0; i < voxels.size(); ++i) {
    const Eigen::Vector3d q = voxels[i] - f.center_m;
    const double q2 = q.squaredNorm();
    if (q2 < (f.radius_m + vr) * (f.radius_m + vr)) continue;
    const bool is_soft = !soft.empty() && soft[i];
    const double b2 = boundSquared(q, q2);
    if (b2 < reach2)
      kept[is_soft].push_back(i);
    else if (!is_soft)
      farther.emplace_back(b2, i);
  }
  const size_t n_dir = c.directions.size();
  std::vector<double> dx(n_dir), dy(n_dir), dz(n_dir), nearest2(n_dir), n_near(n_dir);
  for (size_t j = 0; j < n_dir; ++j)
    dx[j] = c.directions[j].x(), dy[j] = c.directions[j].y(), dz[j] = c.directions[j].z();
  c.n_rigid.assign(n_dir, 0);
  c.n_leaf.assign(n_dir, 0);
  c.rigid_clearance_m.assign(n_dir, 0.0);
  for (int kind = 0; kind < 2; ++kind) {
    std::fill(nearest2.begin(), nearest2.end(), std::numeric_limits<double>::infinity());
    std::fill(n_near.begin(), n_near.end(), 0.0);
    accumulateCorridors(voxels, kept[kind], f.center_m, dx.data(), dy.data(), dz.data(), n_dir, a_lo, a_hi, reach2,
                        nearest2.data(), n_near.data());
    if (kind == 0 && !farther.empty()) {
      // Nearest first, in rounds: each round's voxels may lower the nearest, which the next
      // round's bound is tested against (a margin keeps rounding on the safe side).
      std::sort(farther.begin(), farther.end());
      std::vector<size_t> round;
      for (size_t k = 0; k < farther.size();) {
        const double worst = *std::max_element(nearest2.begin(), nearest2.end());
        if (farther[k].first > worst * (1 + 1e-9) + 1e-12) break;
        round.clear();
        for (const size_t end = std::min(farther.size(), k + 64); k < end; ++k) round.push_back(farther[k].second);
        accumulateCorridors(voxels, round, f.center_m, dx.data(), dy.data(), dz.data(), n_dir, a_lo, a_hi, reach2,
                            nearest2.data(), n_near.data());
      }
    }
    for (size_t j = 0; j < n_dir; ++j) {
      if (kind == 0) {
        c.n_rigid[j] = static_cast<int>(n_near[j]);
        c.rigid_clearance_m[j] = std::sqrt(nearest2[j]) - reach;
      } else {
        c.n_leaf[j] = static_cast<int>(n_near[j]);
      }
    }
  }
  return c;
}

ApproachResult checkApproach(const CorridorVoxels& c, const std::vector<FruitSphere>& others,
                             const ApproachOptions& o) {
  const FruitSphere& f = c.fruit;
  ApproachResult best;
  best.clearance_m = -std::numeric_limits<double>::infinity();
  size_t fewest_fruit_blockers = std::numeric_limits<size_t>::max();
  bool some_rigid_free = false;  // a direction no rigid voxel blocks (leaves or fruits may)
  // The fruits that may block, their ids compared once rather than once per direction.
  std::vector<const FruitSphere*> candidates;
  for (const auto& g : others)
    if (g.id != f.id && g.center_m.allFinite()) candidates.push_back(&g);
  auto names = [&](const std::vector<size_t>& which) {
    std::vector<std::string> out;
    for (size_t k : which) out.push_back(candidates[k]->id);
    return out;
  };
  std::vector<size_t> fruits;  // this direction's blocking fruits (indices into candidates)
  for (size_t j = 0; j < c.directions.size(); ++j) {
    const Eigen::Vector3d& d = c.directions[j];
    const Eigen::Vector3d surface = f.center_m - d * f.radius_m, pre = surface - d * o.standoff_m;
    double clearance = c.rigid_clearance_m[j];  // from rigid voxels and fruits
    const int n_rigid = c.n_rigid[j], n_leaf = c.n_leaf[j];
    fruits.clear();
    for (size_t k = 0; k < candidates.size(); ++k) {
      const FruitSphere& g = *candidates[k];
      const double cl = segmentDistance(g.center_m, pre, surface) - g.radius_m - o.gripper_radius_m;
      clearance = std::min(clearance, cl);
      if (cl < 0) fruits.push_back(k);
    }
    const bool leaves_ok = n_leaf <= o.leaf_budget_voxels;
    const int n_vox = n_rigid + (leaves_ok ? 0 : n_leaf);
    const bool clear = n_vox == 0 && fruits.empty();
    some_rigid_free |= n_rigid == 0;
    if (n_vox == 0 && !fruits.empty() && fruits.size() < fewest_fruit_blockers) {
      fewest_fruit_blockers = fruits.size();
      best.blocked_by_fruits_only = true;
      best.fruit_only_blockers = names(fruits);
    }
    // Prefer clear; among clear the fewest leaves, then more clearance; among blocked the most
    // clearance. The axis comes first, so ties keep it.
    bool better;
    if (clear != best.clear)
      better = clear;
    else if (clear && n_leaf != best.leaf_voxels)
      better = n_leaf < best.leaf_voxels;
    else
      better = clearance > best.clearance_m;
    if (better) {
      best.clear = clear;
      best.direction = d;
      best.pregrasp_m = pre;
      best.clearance_m = clearance;
      best.blocking_voxels = n_vox;
      best.leaf_voxels = n_leaf;
      best.blocking_fruits = names(fruits);
    }
  }
  if (best.clear) best.blocked_by_fruits_only = false, best.fruit_only_blockers.clear();
  best.blocked_by = best.clear                    ? Blocker::none
                    : best.blocked_by_fruits_only ? Blocker::fruit
                    : some_rigid_free             ? Blocker::leaves
                                                  : Blocker::branch;
  best.clearance_m = std::min(best.clearance_m, 1.0);  // nothing within reach: report 1 m
  return best;
}

ApproachResult checkApproach(const FruitSphere& f, const std::vector<FruitSphere>& others,
                             const std::vector<Eigen::Vector3d>& voxels, double voxel, const Eigen::Vector3d& cam,
                             const ApproachOptions& o, const std::vector<bool>& soft) {
  return checkApproach(corridorVoxels(f, voxels, voxel, cam, o, soft), others, o);
}

}  // namespace pomona::plan
