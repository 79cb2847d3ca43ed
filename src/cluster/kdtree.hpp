#pragma once
// A static 3D kd-tree over a point set (indices into it): k-nearest and radius queries.
// Private to the library (DBSCAN, the 3D apple finder); the tests reach it through src/.
// Built once in O(n log n); the points must outlive the tree.
#include <vector>

#include <Eigen/Core>

namespace pomona::cluster {

class KdTree3 {
 public:
  explicit KdTree3(const std::vector<Eigen::Vector3d>& points);
  // Indices of points within radius of q (inclusive), unordered.
  void radius(const Eigen::Vector3d& q, double radius, std::vector<int>* out) const;
  // Squared distances of the k nearest points to q (q itself included if it is in the set), ascending.
  std::vector<double> knnSquaredDistances(const Eigen::Vector3d& q, int k) const;

 private:
  struct Node {
    int begin, end;  // range in order_
    int left = -1, right = -1;
    int axis = -1;  // -1 = leaf
    double split = 0;
  };
  int build(int begin, int end, int depth);
  const std::vector<Eigen::Vector3d>& pts_;
  std::vector<int> order_;
  std::vector<Node> nodes_;
};

}  // namespace pomona::cluster
