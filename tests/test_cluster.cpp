// cluster/: kd-tree queries against brute force, DBSCAN (manual and paper s002's automatic
// parameters), determinism under permutation, scale, bad input.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "pomona/cluster/dbscan.hpp"
#include "cluster/kdtree.hpp"
#include "pomona/error.hpp"

using namespace pomona;

namespace {

std::vector<Eigen::Vector3d> blobs(unsigned seed, int per_blob, const std::vector<Eigen::Vector3d>& centres,
                                   double spread) {
  std::mt19937 g(seed);
  std::normal_distribution<double> n(0, spread);
  std::vector<Eigen::Vector3d> p;
  for (const auto& c : centres)
    for (int i = 0; i < per_blob; ++i) p.push_back(c + Eigen::Vector3d(n(g), n(g), n(g)));
  return p;
}

}  // namespace

TEST(KdTree, MatchesBruteForce) {
  std::mt19937 g(3);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Eigen::Vector3d> p(2000);
  for (auto& x : p) x = {u(g), u(g), u(g)};
  const cluster::KdTree3 tree(p);
  for (int q = 0; q < 50; ++q) {
    const Eigen::Vector3d c(u(g), u(g), u(g));
    std::vector<int> got;
    tree.radius(c, 0.2, &got);
    std::sort(got.begin(), got.end());
    std::vector<int> want;
    std::vector<double> d2;
    for (size_t i = 0; i < p.size(); ++i) {
      if ((p[i] - c).norm() <= 0.2) want.push_back(static_cast<int>(i));
      d2.push_back((p[i] - c).squaredNorm());
    }
    EXPECT_EQ(got, want);
    std::sort(d2.begin(), d2.end());
    const auto knn = tree.knnSquaredDistances(c, 6);
    ASSERT_EQ(knn.size(), 6u);
    for (int k = 0; k < 6; ++k) EXPECT_DOUBLE_EQ(knn[static_cast<size_t>(k)], d2[static_cast<size_t>(k)]);
  }
}

TEST(Dbscan, AutomaticParametersFindTheClusters) {
  // Three picking clusters of fruit centres 40 cm apart, 3 cm spread, plus two lone fruits.
  auto p = blobs(1, 8, {{0, 0, 1}, {0.4, 0, 1}, {0, 0.4, 1.2}}, 0.03);
  p.push_back({1.5, 1.5, 2});
  p.push_back({-1.5, 1.0, 1.5});
  const cluster::DbscanResult r = cluster::dbscan(p);
  EXPECT_EQ(r.k, 5);        // 2 dim - 1 (eq. 5)
  EXPECT_EQ(r.min_pts, 6);  // k + 1 (eq. 6)
  EXPECT_EQ(r.n_clusters, 3) << r.eps_m;
  EXPECT_GT(r.eps_m, 0.03);
  EXPECT_LT(r.eps_m, 0.3);
  EXPECT_EQ(r.labels[24], -1);
  EXPECT_EQ(r.labels[25], -1);
  for (int b = 0; b < 3; ++b)
    for (int i = 1; i < 8; ++i)
      EXPECT_EQ(r.labels[static_cast<size_t>(8 * b + i)], r.labels[static_cast<size_t>(8 * b)]);
  EXPECT_FALSE(r.k_distances.empty());
  EXPECT_TRUE(std::is_sorted(r.k_distances.begin(), r.k_distances.end()));
}

TEST(Dbscan, ManualParametersAndKnee) {
  const std::vector<Eigen::Vector3d> p = {{0, 0, 0}, {0.01, 0, 0}, {0.02, 0, 0}, {1, 0, 0}, {1.01, 0, 0}, {5, 5, 5}};
  cluster::DbscanOptions o;
  o.eps_m = 0.015;
  o.min_pts = 2;
  const auto r = cluster::dbscan(p, o);
  EXPECT_EQ(r.n_clusters, 2);
  EXPECT_EQ(r.labels, (std::vector<int>{0, 0, 0, 1, 1, -1}));
  EXPECT_NEAR(cluster::kneeOfSortedCurve({1, 1, 1, 1, 1, 1, 1, 1, 5, 9}), 1, 1e-12);
  EXPECT_EQ(cluster::kneeOfSortedCurve({}), 0);
}

TEST(Dbscan, SameClustersInAnyOrder) {
  auto p = blobs(2, 30, {{0, 0, 1}, {0.12, 0, 1}, {0.5, 0.5, 1}}, 0.025);  // two blobs touch
  const auto a = cluster::dbscan(p);
  std::vector<size_t> perm(p.size());
  for (size_t i = 0; i < perm.size(); ++i) perm[i] = i;
  std::shuffle(perm.begin(), perm.end(), std::mt19937(9));
  std::vector<Eigen::Vector3d> q;
  for (size_t i : perm) q.push_back(p[i]);
  const auto b = cluster::dbscan(q);
  ASSERT_EQ(a.n_clusters, b.n_clusters);
  EXPECT_DOUBLE_EQ(a.eps_m, b.eps_m);
  for (size_t k = 0; k < perm.size(); ++k) EXPECT_EQ(b.labels[k], a.labels[perm[k]]) << k;
}

TEST(Dbscan, ScalesToAHundredThousandPoints) {
  std::vector<Eigen::Vector3d> centres;
  for (int i = 0; i < 20; ++i) centres.emplace_back(0.5 * (i % 5), 0.5 * (i / 5), 1.0);
  // Uniform balls of 5 cm radius (no sparse tails), 5000 points each.
  std::mt19937 g(4);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Eigen::Vector3d> p;
  for (const auto& c : centres)
    for (int i = 0; i < 5000;) {
      const Eigen::Vector3d d(u(g), u(g), u(g));
      if (d.norm() <= 1) p.push_back(c + 0.05 * d), ++i;
    }
  cluster::DbscanOptions o;
  o.eps_m = 0.01;
  o.min_pts = 10;
  const auto r = cluster::dbscan(p, o);
  EXPECT_EQ(r.n_clusters, 20);
  // Automatic parameters (meant for tens of fruit centres) still never join two balls.
  const auto automatic = cluster::dbscan(p);
  EXPECT_GE(automatic.n_clusters, 20);
  std::vector<int> ball_of_cluster(static_cast<size_t>(automatic.n_clusters), -1);
  for (size_t i = 0; i < p.size(); ++i) {
    const int c = automatic.labels[i];
    if (c < 0) continue;
    const int ball = static_cast<int>(i / 5000);
    if (ball_of_cluster[static_cast<size_t>(c)] < 0) ball_of_cluster[static_cast<size_t>(c)] = ball;
    EXPECT_EQ(ball_of_cluster[static_cast<size_t>(c)], ball);
  }
}

TEST(Dbscan, EdgeCasesAndBadInput) {
  EXPECT_EQ(cluster::dbscan({}).n_clusters, 0);
  const auto one = cluster::dbscan({{0, 0, 1}});
  EXPECT_EQ(one.labels, std::vector<int>{-1});
  std::vector<Eigen::Vector3d> same(10, Eigen::Vector3d(0, 0, 1));  // duplicates
  EXPECT_EQ(cluster::dbscan(same).n_clusters, 1);
  EXPECT_THROW(cluster::dbscan({{0, 0, std::nan("")}}), Error);
  cluster::DbscanOptions bad;
  bad.eps_m = -1;
  EXPECT_THROW(cluster::dbscan({{0, 0, 1}}, bad), Error);
}
