#pragma once
// Apples in a cloud with no image grid and no detections (issue 11: LiDAR, photogrammetry,
// views merged in one frame), found by their geometry alone, so that green fruit on green
// leaves is found as well as red:
//  1. a voxel grid evens the density (voxel from the data's own point spacing);
//  2. every point fits a sphere to its neighbourhood (Kasa, a ball of 0.8 r_min): on an apple
//     the fits agree on one centre, on leaves (flat), ground and wood (a cylinder) they do not
//     (radius out of range or centres strewn along a line);
//  3. the centre votes are clustered with DBSCAN; each dense cluster is an apple candidate;
//  4. the candidate's points (a shell around the voted sphere) get the same robust fit as the
//     camera path (fit/sphere_fit.hpp: RANSAC, Ceres, sigmas) with orthogonal residuals and
//     the point noise measured from the local fits;
//  5. accepted when the fit is ok, its inliers cover enough of the sphere and not only a band
//     round it (a fit into a branch's side), and the surface does not go on past the sphere
//     (a knot of wood); of two spheres that would interpenetrate, the more supported stays.
#include <string>
#include <vector>

#include "pomona/fit/sphere_fit.hpp"
#include "pomona/types.hpp"

namespace pomona::cloud3d {

struct FindApplesOptions {
  double min_radius_m = 0.025;
  double max_radius_m = 0.065;
  double voxel_m = 0;                   // 0 = from the data: the median point spacing, >= min radius / 10
  double neighbourhood_fraction = 0.8;  // local fit ball radius, in min radii
  double vote_eps_fraction = 0.25;      // DBSCAN eps on centre votes, in min radii
  int min_votes = 12;                   // votes that make an apple candidate
  double min_coverage = 0.12;           // share of the sphere's surface its inliers must cover
  // Points just outside the sphere (2 inlier thresholds to 1.35 r) per inlier, at most: a
  // surface that goes on past the sphere is wood (a knot, a branch end), not fruit.
  double max_outside_ratio = 0.15;
  size_t max_points = 4000000;  // after the voxel grid; more is an error (pick a larger voxel)
  bool IsValid(std::string* why = nullptr) const;
};

struct FindApplesResult {
  std::vector<Fruit> fruits;  // status "ok", centre and sigmas in the cloud's frame, visible_fraction = coverage
  double voxel_m = 0;         // used
  double point_noise_m = 0;   // measured (median local-fit RMS), the fit's sigma
  size_t points_in = 0, points_used = 0;
  int candidates = 0;  // vote clusters tried
  std::string summary() const;
};

// Throws pomona::Error on invalid options, a cloud of fewer than 10 finite points, colours not
// matching the points, or more points than max_points after the voxel grid.
FindApplesResult findApples(const PointCloud& cloud, const FindApplesOptions& options = {});

// Share of a sphere's surface that points[idx] cover: their directions from centre binned to
// the nearest of 256 evenly spread directions (a Fibonacci sphere), as hit cells / 256. Cells
// cut by the edge of the covered part count as hit: a hemisphere scores about 0.56.
double sphereCoverage(const std::vector<Eigen::Vector3d>& points, const std::vector<int>& idx,
                      const Eigen::Vector3d& centre);

// The mean point (and colour) of every occupied voxel of edge voxel_m, voxels in the order
// their first point comes: what findApples works on. Throws pomona::Error for voxel_m <= 0.
PointCloud voxelGrid(const PointCloud& cloud, double voxel_m);

// The finite points of an organized cloud (a 1-row cloud from an unorganized PCD included).
PointCloud toPointCloud(const OrganizedCloud& cloud);

}  // namespace pomona::cloud3d
