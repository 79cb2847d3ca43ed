#include "cluster/kdtree.hpp"

#include <algorithm>
#include <queue>

namespace pomona::cluster {

namespace {
constexpr int kLeafSize = 12;
}

KdTree3::KdTree3(const std::vector<Eigen::Vector3d>& points) : pts_(points), order_(points.size()) {
  for (size_t i = 0; i < order_.size(); ++i) order_[i] = static_cast<int>(i);
  nodes_.reserve(2 * points.size() / kLeafSize + 2);
  if (!points.empty()) build(0, static_cast<int>(points.size()), 0);
}

int KdTree3::build(int begin, int end, int depth) {
  const int id = static_cast<int>(nodes_.size());
  nodes_.push_back({begin, end});
  if (end - begin <= kLeafSize) return id;
  // Split on the widest axis at the median.
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (int i = begin; i < end; ++i) lo = lo.cwiseMin(pts_[order_[i]]), hi = hi.cwiseMax(pts_[order_[i]]);
  int axis;
  (hi - lo).maxCoeff(&axis);
  const int mid = (begin + end) / 2;
  std::nth_element(order_.begin() + begin, order_.begin() + mid, order_.begin() + end,
                   [&](int a, int b) { return pts_[a][axis] < pts_[b][axis]; });
  nodes_[id].axis = axis;
  nodes_[id].split = pts_[order_[mid]][axis];
  (void)depth;
  const int l = build(begin, mid, depth + 1);
  const int r = build(mid, end, depth + 1);
  nodes_[id].left = l, nodes_[id].right = r;
  return id;
}

void KdTree3::radius(const Eigen::Vector3d& q, double rad, std::vector<int>* out) const {
  out->clear();
  if (nodes_.empty()) return;
  const double r2 = rad * rad;
  std::vector<int> stack{0};
  while (!stack.empty()) {
    const Node& n = nodes_[stack.back()];
    stack.pop_back();
    if (n.axis < 0) {
      for (int i = n.begin; i < n.end; ++i)
        if ((pts_[order_[i]] - q).squaredNorm() <= r2) out->push_back(order_[i]);
      continue;
    }
    const double d = q[n.axis] - n.split;
    if (d <= rad) stack.push_back(n.left);
    if (d >= -rad) stack.push_back(n.right);
  }
}

std::vector<double> KdTree3::knnSquaredDistances(const Eigen::Vector3d& q, int k) const {
  std::priority_queue<double> best;  // max-heap of the k smallest so far
  if (nodes_.empty() || k <= 0) return {};
  std::vector<std::pair<int, double>> stack{{0, 0.0}};
  while (!stack.empty()) {
    const auto [id, bound] = stack.back();
    stack.pop_back();
    if (static_cast<int>(best.size()) == k && bound > best.top()) continue;
    const Node& n = nodes_[id];
    if (n.axis < 0) {
      for (int i = n.begin; i < n.end; ++i) {
        const double d2 = (pts_[order_[i]] - q).squaredNorm();
        if (static_cast<int>(best.size()) < k)
          best.push(d2);
        else if (d2 < best.top())
          best.pop(), best.push(d2);
      }
      continue;
    }
    const double d = q[n.axis] - n.split;
    const int near = d <= 0 ? n.left : n.right, far = d <= 0 ? n.right : n.left;
    stack.push_back({far, std::max(bound, d * d)});
    stack.push_back({near, bound});
  }
  std::vector<double> out;
  while (!best.empty()) out.push_back(best.top()), best.pop();
  std::reverse(out.begin(), out.end());
  return out;
}

}  // namespace pomona::cluster
