#include "pomona/cloud3d/find_apples.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <tuple>
#include <unordered_map>

#include <Eigen/Eigenvalues>

#include "pomona/cluster/dbscan.hpp"
#include "cluster/kdtree.hpp"
#include "pomona/error.hpp"
#include "util/index.hpp"

namespace pomona::cloud3d {

using util::item;

namespace {

struct Voxelized {
  std::vector<Eigen::Vector3d> p;
  std::vector<std::array<std::uint8_t, 3>> bgr;
};

// Mean point (and colour) per voxel, voxels in order of first appearance: deterministic.
Voxelized voxelGrid(const PointCloud& c, const std::vector<size_t>& finite, double voxel) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  for (size_t i : finite) lo = lo.cwiseMin(c.xyz[i].cast<double>());
  std::unordered_map<std::uint64_t, size_t> cell;
  std::vector<Eigen::Vector3d> sum;
  std::vector<Eigen::Vector3d> col;
  std::vector<int> count;
  for (size_t i : finite) {
    const Eigen::Vector3d q = (c.xyz[i].cast<double>() - lo) / voxel;
    const auto k = [&](int a) { return static_cast<std::uint64_t>(std::min(q[a], 2097151.0)); };
    const std::uint64_t key = k(0) | (k(1) << 21) | (k(2) << 42);
    auto [it, fresh] = cell.emplace(key, sum.size());
    if (fresh) sum.emplace_back(Eigen::Vector3d::Zero()), col.emplace_back(Eigen::Vector3d::Zero()), count.push_back(0);
    sum[it->second] += c.xyz[i].cast<double>();
    if (!c.bgr.empty()) col[it->second] += Eigen::Vector3d(c.bgr[i][0], c.bgr[i][1], c.bgr[i][2]);
    count[it->second]++;
  }
  Voxelized v;
  for (size_t k = 0; k < sum.size(); ++k) {
    v.p.push_back(sum[k] / count[k]);
    const Eigen::Vector3d m = col[k] / count[k];
    v.bgr.push_back(
        {static_cast<std::uint8_t>(m[0]), static_cast<std::uint8_t>(m[1]), static_cast<std::uint8_t>(m[2])});
  }
  return v;
}

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// Median nearest-neighbour spacing over an even subsample of at most 2,000 points.
double medianSpacing(const std::vector<Eigen::Vector3d>& p) {
  const cluster::KdTree3 tree(p);
  std::vector<double> d;
  const size_t step = std::max<size_t>(1, p.size() / 2000);
  for (size_t i = 0; i < p.size(); i += step) {
    const auto k = tree.knnSquaredDistances(p[i], 2);
    if (k.size() == 2) d.push_back(std::sqrt(k[1]));
  }
  return d.empty() ? 0 : median(std::move(d));
}

const std::vector<Eigen::Vector3d>& fibonacciDirections() {
  static const std::vector<Eigen::Vector3d> dirs = [] {
    std::vector<Eigen::Vector3d> d;
    const double golden = M_PI * (3 - std::sqrt(5.0));
    for (int i = 0; i < 256; ++i) {
      const double y = 1 - (i + 0.5) * 2 / 256.0, r = std::sqrt(1 - y * y);
      d.emplace_back(r * std::cos(golden * i), y, r * std::sin(golden * i));
    }
    return d;
  }();
  return dirs;
}

// A sphere fitted into a trunk or branch of its own radius touches it in a band around one
// great circle: the inliers' directions from the centre then lie near a plane, and the
// smallest eigenvalue of their second-moment matrix E[d d^T] is small (a band of half-width
// w about a cylinder of radius r gives ~ (w / r)^2 / 3, 0.07 at the 5 mm inlier threshold on
// r = 50 mm). An apple's cap keeps it above 0.1 down to 12 % coverage (a cap of half-angle a
// gives (1 - (1 + cos a + cos^2 a) / 3) / 2), a sphere seen all round 1/3.
bool coversMoreThanABand(const std::vector<Eigen::Vector3d>& pts, const std::vector<int>& idx,
                         const Eigen::Vector3d& c) {
  Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
  int n = 0;
  for (int i : idx) {
    const Eigen::Vector3d d = item(pts, i) - c;
    if (!(d.norm() > 0)) continue;
    m += d.normalized() * d.normalized().transpose();
    ++n;
  }
  if (n < 4) return false;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(m / n);
  return eig.eigenvalues()[0] > 0.085;
}

}  // namespace

bool FindApplesOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (!(min_radius_m > 0 && max_radius_m > min_radius_m && max_radius_m < 1))
    return fail("radius bounds: need 0 < min < max < 1 metres");
  if (!(voxel_m >= 0 && voxel_m < min_radius_m)) return fail("voxel_m: need 0 (automatic) or (0, min radius)");
  if (!(neighbourhood_fraction >= 0.3 && neighbourhood_fraction <= 2))
    return fail("neighbourhood_fraction: need [0.3, 2]");
  if (!(vote_eps_fraction > 0 && vote_eps_fraction <= 1)) return fail("vote_eps_fraction: need (0, 1]");
  if (min_votes < 3) return fail("min_votes: need >= 3");
  if (!(min_coverage >= 0 && min_coverage <= 1)) return fail("min_coverage: need [0, 1]");
  if (max_points < 100) return fail("max_points: need >= 100");
  if (!(max_outside_ratio > 0)) return fail("max_outside_ratio: need > 0");
  return true;
}

std::string FindApplesResult::summary() const {
  char b[200];
  std::snprintf(b, sizeof b, "%zu points -> %zu on a %.1f mm grid, point noise %.2f mm, %d candidates, %zu apples",
                points_in, points_used, voxel_m * 1000, point_noise_m * 1000, candidates, fruits.size());
  return b;
}

double sphereCoverage(const std::vector<Eigen::Vector3d>& points, const std::vector<int>& idx,
                      const Eigen::Vector3d& c) {
  const auto& dirs = fibonacciDirections();
  std::vector<char> hit(dirs.size(), 0);
  for (int i : idx) {
    const Eigen::Vector3d d = item(points, i) - c;
    if (!(d.norm() > 0)) continue;
    size_t best = 0;
    double best_dot = -2;
    for (size_t k = 0; k < dirs.size(); ++k)
      if (const double t = dirs[k].dot(d); t > best_dot) best_dot = t, best = k;
    hit[best] = 1;
  }
  return static_cast<double>(std::count(hit.begin(), hit.end(), 1)) / static_cast<double>(dirs.size());
}

PointCloud voxelGrid(const PointCloud& cloud, double voxel_m) {
  if (!(voxel_m > 0)) throw Error("voxel grid: the voxel edge must be positive");
  std::vector<size_t> finite;
  for (size_t i = 0; i < cloud.xyz.size(); ++i)
    if (cloud.xyz[i].allFinite()) finite.push_back(i);
  PointCloud out;
  if (finite.empty()) return out;
  const Voxelized v = voxelGrid(cloud, finite, voxel_m);
  for (size_t k = 0; k < v.p.size(); ++k) {
    out.xyz.push_back(v.p[k].cast<float>());
    if (!cloud.bgr.empty()) out.bgr.push_back(v.bgr[k]);
  }
  return out;
}

PointCloud toPointCloud(const OrganizedCloud& c) {
  PointCloud out;
  for (size_t i = 0; i < c.xyz.size(); ++i)
    if (c.xyz[i].allFinite()) {
      out.xyz.push_back(c.xyz[i]);
      if (!c.bgr.empty()) out.bgr.push_back(c.bgr[i]);
    }
  return out;
}

namespace {

// Step 1's grid: the data's median point spacing (on a subsample of <= 200,000 points, scaled
// back by the subsample's density), clamped to [r_min / 10, r_min / 4].
double chooseVoxel(const PointCloud& cloud, const std::vector<size_t>& finite, const FindApplesOptions& o) {
  if (o.voxel_m > 0) return o.voxel_m;
  std::vector<Eigen::Vector3d> sample;
  const size_t step = std::max<size_t>(1, finite.size() / 200000);
  for (size_t k = 0; k < finite.size(); k += step) sample.push_back(cloud.xyz[finite[k]].cast<double>());
  return std::clamp(medianSpacing(sample) * std::sqrt(static_cast<double>(step)), o.min_radius_m / 10,
                    o.min_radius_m / 4);
}

// Step 2: each point's neighbourhood sphere (Kasa), kept when its radius is plausible.
struct Votes {
  std::vector<Eigen::Vector3d> centre;
  std::vector<double> radius, rms;
};

Votes localVotes(const std::vector<Eigen::Vector3d>& p, const cluster::KdTree3& tree, const FindApplesOptions& o) {
  Votes v;
  std::vector<int> nb;
  const double ball = o.neighbourhood_fraction * o.min_radius_m;
  for (const Eigen::Vector3d& q : p) {
    tree.radius(q, ball, &nb);
    if (nb.size() < 10) continue;
    Sphere s;
    if (!fit::fitSphereAlgebraic(p, nb, &s)) continue;
    if (s.radius < 0.7 * o.min_radius_m || s.radius > 1.3 * o.max_radius_m) continue;
    double sq = 0;
    for (int k : nb) sq += std::pow((item(p, k) - s.center).norm() - s.radius, 2);
    v.centre.push_back(s.center);
    v.radius.push_back(s.radius);
    v.rms.push_back(std::sqrt(sq / static_cast<double>(nb.size())));
  }
  return v;
}

struct Found {
  fit::SphereFitResult fit;
  double coverage;
};

// Step 4 for one vote cluster: the robust fit on the shell of points around its median vote.
std::optional<Found> fitCandidate(const std::vector<Eigen::Vector3d>& p, const cluster::KdTree3& tree,
                                  const Votes& votes, const std::vector<int>& members, const fit::SphereFitOptions& fo,
                                  const FindApplesOptions& o) {
  std::vector<double> cx, cy, cz, rr;
  for (int k : members) {
    const Eigen::Vector3d& c = item(votes.centre, k);
    cx.push_back(c.x()), cy.push_back(c.y()), cz.push_back(c.z()), rr.push_back(item(votes.radius, k));
  }
  const Eigen::Vector3d c0(median(cx), median(cy), median(cz));
  const double r0 = median(rr);
  // Kasa on a small noisy patch fits too small a sphere (its algebraic bias: r0 comes out
  // 20-30 % short on 1.5 mm noise), so the shell reaches from half to one and a half r0;
  // the robust fit then picks the apple's surface out of it.
  const double outer = std::min(1.5 * r0 + 4 * fo.point_noise_m, 1.2 * o.max_radius_m);
  std::vector<int> nb;
  tree.radius(c0, outer, &nb);
  std::vector<Eigen::Vector3d> pts;
  for (int k : nb)
    if ((item(p, k) - c0).norm() > 0.5 * r0) pts.push_back(item(p, k));
  fit::SphereFitResult f = fit::fitSphere(pts, fo);
  if (f.status != fit::SphereFitStatus::ok) return std::nullopt;
  const double cov = sphereCoverage(pts, f.inliers, f.sphere.center);
  if (cov < o.min_coverage || !coversMoreThanABand(pts, f.inliers, f.sphere.center)) return std::nullopt;
  // Wood goes on past the sphere a knot of it fits; an apple's surface stops at its sphere.
  // Points just outside (from 2 inlier thresholds to 1.35 r) against the inliers: on the
  // simulator's trees at most 0.02 for apples, 0.19-1.9 for the knots that fit (a wide gap).
  const double r = f.sphere.radius, t = fo.inlier_sigmas * fo.point_noise_m + fo.inlier_floor_m;
  tree.radius(f.sphere.center, 1.35 * r, &nb);
  size_t outside = 0;
  for (int k : nb) outside += (item(p, k) - f.sphere.center).norm() > r + 2 * t;
  if (static_cast<double>(outside) > o.max_outside_ratio * f.n_inliers) return std::nullopt;
  return Found{std::move(f), cov};
}

// Step 5: apples do not interpenetrate; of two spheres overlapping by more than 30 % of their
// radii the better supported stays. The survivors in a deterministic order: by x, y, z.
std::vector<const Found*> keepApart(std::vector<Found>& found) {
  std::stable_sort(found.begin(), found.end(),
                   [](const Found& a, const Found& b) { return a.fit.n_inliers > b.fit.n_inliers; });
  std::vector<const Found*> kept;
  for (const Found& f : found) {
    bool clash = false;
    for (const Found* k : kept)
      clash |= (f.fit.sphere.center - k->fit.sphere.center).norm() < 0.7 * (f.fit.sphere.radius + k->fit.sphere.radius);
    if (!clash) kept.push_back(&f);
  }
  std::sort(kept.begin(), kept.end(), [](const Found* a, const Found* b) {
    const auto &p = a->fit.sphere.center, &q = b->fit.sphere.center;
    return std::tie(p.x(), p.y(), p.z()) < std::tie(q.x(), q.y(), q.z());
  });
  return kept;
}

Fruit toFruit(const Found& f, size_t k) {
  Fruit fr;
  fr.id = "c" + std::to_string(k);
  fr.detection.id = fr.id;
  fr.detection.score = f.coverage;
  fr.status = FruitStatus::ok;
  fr.center_m = f.fit.sphere.center;
  fr.radius_m = f.fit.sphere.radius;
  fr.center_sigma_m = f.fit.center_sigma_m;
  fr.radius_sigma_m = f.fit.radius_sigma_m;
  fr.visible_fraction = f.coverage;
  fr.n_points = f.fit.n_inliers;
  return fr;
}

}  // namespace

FindApplesResult findApples(const PointCloud& cloud, const FindApplesOptions& o) {
  std::string why;
  if (!o.IsValid(&why)) throw Error("find apples in 3D: " + why);
  if (!cloud.bgr.empty() && cloud.bgr.size() != cloud.xyz.size())
    throw Error("find apples in 3D: " + std::to_string(cloud.bgr.size()) + " colours for " +
                std::to_string(cloud.xyz.size()) + " points");
  FindApplesResult res;
  res.points_in = cloud.size();
  std::vector<size_t> finite;
  for (size_t i = 0; i < cloud.xyz.size(); ++i)
    if (cloud.xyz[i].allFinite() && cloud.xyz[i].cwiseAbs().maxCoeff() < 1e4f) finite.push_back(i);
  if (finite.size() < 10)
    throw Error("find apples in 3D: " + std::to_string(finite.size()) + " finite points (need 10)");
  res.voxel_m = chooseVoxel(cloud, finite, o);
  const Voxelized v = voxelGrid(cloud, finite, res.voxel_m);
  if (v.p.size() > o.max_points)
    throw Error("find apples in 3D: " + std::to_string(v.p.size()) + " points on a " +
                std::to_string(res.voxel_m * 1000) + " mm grid, more than max_points " + std::to_string(o.max_points) +
                " (give a larger voxel)");
  res.points_used = v.p.size();
  const cluster::KdTree3 tree(v.p);
  const Votes votes = localVotes(v.p, tree, o);
  if (votes.centre.size() < static_cast<size_t>(o.min_votes)) return res;
  res.point_noise_m = std::clamp(median(votes.rms), 2e-4, 0.02);
  // 3. Dense clusters of votes are the candidates.
  cluster::DbscanOptions dopt;
  dopt.eps_m = o.vote_eps_fraction * o.min_radius_m;
  dopt.min_pts = o.min_votes;
  const cluster::DbscanResult groups = cluster::dbscan(votes.centre, dopt);
  res.candidates = groups.n_clusters;
  std::vector<std::vector<int>> members(static_cast<size_t>(groups.n_clusters));
  for (size_t k = 0; k < votes.centre.size(); ++k)
    if (groups.labels[k] >= 0) item(members, groups.labels[k]).push_back(static_cast<int>(k));
  fit::SphereFitOptions fo;
  fo.residual = fit::SphereResidual::kOrthogonal;
  fo.point_noise_m = res.point_noise_m;
  fo.min_radius_m = o.min_radius_m;
  fo.max_radius_m = o.max_radius_m;
  fo.prior_sigma_m = 0;  // a cloud that covers more than a cap needs no radius prior
  if (!fo.IsValid(&why)) throw Error("find apples in 3D: fit options from the cloud: " + why);
  std::vector<Found> found;
  for (const auto& m : members)
    if (auto f = fitCandidate(v.p, tree, votes, m, fo, o)) found.push_back(std::move(*f));
  const std::vector<const Found*> kept = keepApart(found);
  for (size_t k = 0; k < kept.size(); ++k) res.fruits.push_back(toFruit(*kept[k], k));
  return res;
}

}  // namespace pomona::cloud3d
