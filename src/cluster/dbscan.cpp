#include "pomona/cluster/dbscan.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "cluster/kdtree.hpp"
#include "pomona/error.hpp"

namespace pomona::cluster {

bool DbscanOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (!(eps_m >= 0) || !std::isfinite(eps_m)) return fail("eps_m must be >= 0 (0 = automatic)");
  if (min_pts < 0) return fail("min_pts must be >= 0 (0 = automatic)");
  if (dim < 1) return fail("dim must be >= 1");
  if (!(min_eps_m > 0)) return fail("min_eps_m must be positive");
  return true;
}

double kneeOfSortedCurve(const std::vector<double>& y) {
  if (y.empty()) return 0;
  const size_t n = y.size();
  const double y0 = y.front(), y1 = y.back();
  if (n < 3 || !(y1 > y0)) return y1;
  std::vector<double> diff(n);
  for (size_t i = 0; i < n; ++i) diff[i] = double(i) / double(n - 1) - (y[i] - y0) / (y1 - y0);
  const double top = *std::max_element(diff.begin(), diff.end());
  if (!(top > 0)) return y1;
  for (size_t i = 1; i + 1 < n; ++i)
    if (diff[i] >= 0.9 * top && diff[i] >= diff[i + 1]) return y[i];
  return y[static_cast<size_t>(std::max_element(diff.begin(), diff.end()) - diff.begin())];
}

DbscanResult dbscan(const std::vector<Eigen::Vector3d>& pts, const DbscanOptions& o) {
  std::string why;
  if (!o.IsValid(&why)) throw Error("DBSCAN options: " + why);
  for (size_t i = 0; i < pts.size(); ++i)
    if (!pts[i].allFinite()) throw Error("DBSCAN: point " + std::to_string(i) + " is not finite");
  DbscanResult r;
  const int n = static_cast<int>(pts.size());
  r.labels.assign(pts.size(), -1);
  r.k = 2 * o.dim - 1;
  r.min_pts = o.min_pts > 0 ? o.min_pts : r.k + 1;
  if (n == 0) {
    r.note = "no points";
    return r;
  }
  const KdTree3 tree(pts);
  if (o.eps_m > 0) {
    r.eps_m = o.eps_m;
    r.note = "manual Eps";
  } else if (n <= r.k) {
    // Too few points for a k-distance curve: no density structure to find.
    r.eps_m = o.min_eps_m;
    r.note = "automatic Eps: " + std::to_string(n) + " points, fewer than k + 1 = " + std::to_string(r.k + 1);
  } else {
    r.k_distances.reserve(pts.size());
    for (const auto& p : pts) r.k_distances.push_back(std::sqrt(tree.knnSquaredDistances(p, r.k + 1).back()));
    std::sort(r.k_distances.begin(), r.k_distances.end());
    r.eps_m = std::max(o.min_eps_m, kneeOfSortedCurve(r.k_distances));
    r.note = "automatic Eps at the first knee of the sorted " + std::to_string(r.k) + "-distance curve";
  }

  // Canonical visiting order: lexicographic by coordinates (then by index for exact duplicates,
  // which are interchangeable), so any permutation of the input gives the same clusters.
  std::vector<int> order(pts.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    const auto &p = pts[a], &q = pts[b];
    if (p.x() != q.x()) return p.x() < q.x();
    if (p.y() != q.y()) return p.y() < q.y();
    return p.z() < q.z();
  });
  std::vector<std::vector<int>> nbr(pts.size());
  std::vector<bool> core(pts.size(), false);
  for (int i = 0; i < n; ++i) {
    tree.radius(pts[i], r.eps_m, &nbr[i]);
    core[i] = static_cast<int>(nbr[i].size()) >= r.min_pts;
  }
  // Clusters grow over core points only; border points are assigned afterwards.
  std::vector<int> core_label(pts.size(), -1);
  for (int s : order) {
    if (!core[s] || core_label[s] >= 0) continue;
    const int id = r.n_clusters++;
    std::vector<int> queue{s};
    core_label[s] = id;
    while (!queue.empty()) {
      const int p = queue.back();
      queue.pop_back();
      for (int q : nbr[p])
        if (core[q] && core_label[q] < 0) core_label[q] = id, queue.push_back(q);
    }
  }
  for (int i = 0; i < n; ++i) {
    if (core[i]) {
      r.labels[i] = core_label[i];
      continue;
    }
    double best = 1e300;
    for (int q : nbr[i]) {
      if (!core[q]) continue;
      const double d = (pts[q] - pts[i]).squaredNorm();
      if (d < best || (d == best && core_label[q] < r.labels[i])) best = d, r.labels[i] = core_label[q];
    }
  }
  return r;
}

}  // namespace pomona::cluster
