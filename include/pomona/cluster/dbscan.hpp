#pragma once
// DBSCAN on 3D points (Ester et al. 1996) with kd-tree neighbourhoods, and paper s002's
// automatic parameters: k = 2 dim - 1 (eq. 5), MinPts = k + 1 (eq. 6), Eps at the first knee
// of the sorted k-distance curve.
//
// Deterministic: the result does not depend on the order of the input points. Points are
// visited in lexicographic (x, y, z) order, clusters are numbered in that order, and a border
// point reachable from several clusters joins the one of its nearest core point.
#include <string>
#include <vector>

#include <Eigen/Core>

namespace pomona::cluster {

struct DbscanOptions {
  double eps_m = 0;         // neighbourhood radius, metres; 0 = automatic (k-distance knee)
  int min_pts = 0;          // neighbours (the point included) that make a core point; 0 = k + 1
  int dim = 3;              // for the automatic k = 2 dim - 1
  double min_eps_m = 1e-4;  // automatic Eps is clamped to at least this (duplicate points)
  bool IsValid(std::string* why) const;
};

struct DbscanResult {
  std::vector<int> labels;  // per input point: cluster id 0.., or -1 = noise
  int n_clusters = 0;
  double eps_m = 0;                 // used
  int min_pts = 0;                  // used
  int k = 0;                        // k of the k-distance curve (automatic mode)
  std::vector<double> k_distances;  // sorted ascending (automatic mode)
  std::string note;                 // how the parameters were chosen
};

// Throws pomona::Error on invalid options or non-finite points.
DbscanResult dbscan(const std::vector<Eigen::Vector3d>& points, const DbscanOptions& options = {});

// Eps from a sorted (ascending) k-distance curve: the first knee, the first point where the
// curve's distance below the chord from its first to its last value comes within 10 % of its
// largest (Kneedle-style). Returns the last value for curves without a knee.
double kneeOfSortedCurve(const std::vector<double>& sorted);

}  // namespace pomona::cluster
