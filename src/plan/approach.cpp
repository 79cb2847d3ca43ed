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
  if (!(cone_half_angle_rad >= 0 && cone_half_angle_rad < M_PI / 2)) return fail("cone_half_angle_rad must be in [0, pi/2)");
  if (rings < 0 || per_ring < 1) return fail("rings >= 0 and per_ring >= 1");
  if (axis && !(axis->allFinite() && axis->norm() > 1e-9)) return fail("axis must be a finite non-zero vector");
  if (!(voxel_inflation >= 0)) return fail("voxel_inflation must be >= 0");
  return true;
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

}  // namespace

void approachBounds(const FruitSphere& f, const Eigen::Vector3d& cam, const ApproachOptions& o, Eigen::Vector3d* lo,
                    Eigen::Vector3d* hi) {
  const double reach = f.radius_m + o.standoff_m + o.gripper_radius_m + 0.05;
  *lo = f.center_m - Eigen::Vector3d::Constant(reach);
  *hi = f.center_m + Eigen::Vector3d::Constant(reach);
  (void)cam;
}

ApproachResult checkApproach(const FruitSphere& f, const std::vector<FruitSphere>& others,
                             const std::vector<Eigen::Vector3d>& voxels, double voxel, const Eigen::Vector3d& cam,
                             const ApproachOptions& o) {
  std::string why;
  if (!o.IsValid(&why)) throw Error("approach options: " + why);
  if (!f.center_m.allFinite() || !(f.radius_m > 0)) throw Error("approach: fruit '" + f.id + "' has no finite centre and radius");
  const double vr = o.voxel_inflation * voxel;
  ApproachResult best;
  best.clearance_m = -std::numeric_limits<double>::infinity();
  size_t fewest_fruit_blockers = std::numeric_limits<size_t>::max();
  for (const Eigen::Vector3d& d : directions(coneAxis(f, cam, o), o)) {
    const Eigen::Vector3d surface = f.center_m - d * f.radius_m, pre = surface - d * o.standoff_m;
    double clearance = std::numeric_limits<double>::infinity();
    int n_vox = 0;
    std::vector<std::string> fruits;
    for (const auto& p : voxels) {
      if ((p - f.center_m).norm() < f.radius_m + vr) continue;  // the fruit's own surface voxels
      const double c = segmentDistance(p, pre, surface) - vr - o.gripper_radius_m;
      clearance = std::min(clearance, c);
      n_vox += c < 0;
    }
    for (const auto& g : others) {
      if (g.id == f.id || !g.center_m.allFinite()) continue;
      const double c = segmentDistance(g.center_m, pre, surface) - g.radius_m - o.gripper_radius_m;
      clearance = std::min(clearance, c);
      if (c < 0) fruits.push_back(g.id);
    }
    const bool clear = n_vox == 0 && fruits.empty();
    if (n_vox == 0 && !fruits.empty() && fruits.size() < fewest_fruit_blockers) {
      fewest_fruit_blockers = fruits.size();
      best.blocked_by_fruits_only = true;
      best.fruit_only_blockers = fruits;
    }
    // Prefer clear, then larger clearance; the axis comes first, so ties keep it.
    const bool better = (clear && !best.clear) || (clear == best.clear && clearance > best.clearance_m);
    if (better) {
      best.clear = clear;
      best.direction = d;
      best.pregrasp_m = pre;
      best.clearance_m = clearance;
      best.blocking_voxels = n_vox;
      best.blocking_fruits = fruits;
    }
  }
  if (best.clear) best.blocked_by_fruits_only = false, best.fruit_only_blockers.clear();
  best.clearance_m = std::min(best.clearance_m, 1.0);  // nothing within reach: report 1 m
  return best;
}

}  // namespace pomona::plan
