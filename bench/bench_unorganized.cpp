// Apples in merged, unorganized clouds (issue 11): pomona's geometric finder
// (cloud3d/find_apples.hpp) against PCL's region growing + SACMODEL_SPHERE RANSAC per region, on
// the same clouds: the simulator's trees seen from all round, merged into one cloud with truth.
//
//   bench_unorganized [--scenes 10] [--first-seed 1] [--views 6] [--apples 12] [--max-outside-ratio 0.15]
//
// Recall counts the apples whose merged points cover >= 50 % of their sphere (the issue's
// "visible"); an estimate matches the nearest unmatched truth apple within half its radius.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>

#include <CLI/CLI.hpp>
#include <pcl/features/normal_3d.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/region_growing.h>
#include <pcl/segmentation/sac_segmentation.h>

#include "pomona/cloud3d/find_apples.hpp"
#include "pomona/sim/camera_model.hpp"
#include "pomona/sim/merged_cloud.hpp"
#include "pomona/sim/scene.hpp"

using namespace pomona;

namespace {

struct Estimate {
  Eigen::Vector3d c;
  double r;
};

// PCL's pipeline on the same voxel grid as ours (PCL's VoxelGrid overflows its indices on a
// cloud that reaches the far ground at this leaf size): normals (k = 20), region growing on
// smoothness, then a sphere RANSAC (SACMODEL_SPHERE, radius bounds, 3 mm threshold) on each
// region of >= 50 points.
std::vector<Estimate> pclBaseline(const PointCloud& cloud, double voxel, double rmin, double rmax) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr pc(new pcl::PointCloud<pcl::PointXYZ>);
  for (const auto& p : cloud3d::voxelGrid(cloud, voxel).xyz) pc->push_back({p.x(), p.y(), p.z()});
  pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
  pcl::PointCloud<pcl::Normal>::Ptr normals(new pcl::PointCloud<pcl::Normal>);
  pcl::NormalEstimation<pcl::PointXYZ, pcl::Normal> ne;
  ne.setSearchMethod(tree);
  ne.setInputCloud(pc);
  ne.setKSearch(20);
  ne.compute(*normals);
  pcl::RegionGrowing<pcl::PointXYZ, pcl::Normal> rg;
  rg.setMinClusterSize(50);
  rg.setMaxClusterSize(100000);
  rg.setSearchMethod(tree);
  rg.setNumberOfNeighbours(20);
  rg.setInputCloud(pc);
  rg.setInputNormals(normals);
  rg.setSmoothnessThreshold(static_cast<float>(10.0 / 180.0 * M_PI));
  rg.setCurvatureThreshold(1.0);
  std::vector<pcl::PointIndices> regions;
  rg.extract(regions);
  std::vector<Estimate> out;
  for (const auto& reg : regions) {
    pcl::PointCloud<pcl::PointXYZ>::Ptr part(new pcl::PointCloud<pcl::PointXYZ>);
    for (int i : reg.indices) part->push_back((*pc)[static_cast<size_t>(i)]);
    pcl::SACSegmentation<pcl::PointXYZ> seg;
    seg.setModelType(pcl::SACMODEL_SPHERE);
    seg.setMethodType(pcl::SAC_RANSAC);
    seg.setDistanceThreshold(0.003);
    seg.setRadiusLimits(rmin, rmax);
    seg.setMaxIterations(500);
    seg.setInputCloud(part);
    pcl::PointIndices inl;
    pcl::ModelCoefficients coef;
    seg.segment(inl, coef);
    if (coef.values.size() == 4 && inl.indices.size() >= 30)
      out.push_back({{coef.values[0], coef.values[1], coef.values[2]}, coef.values[3]});
  }
  return out;
}

struct Score {
  int truth_visible = 0, found_visible = 0, estimates = 0, correct = 0;
  double abs_diam_mm = 0, centre_mm = 0;
  int sized = 0;
  double ms = 0;
};

void score(const std::vector<Estimate>& est, const std::vector<sim::SimApple>& apples,
           const std::vector<double>& coverage, Score& s) {
  std::vector<bool> used(apples.size(), false);
  s.estimates += static_cast<int>(est.size());
  for (const Estimate& e : est) {
    int best = -1;
    double bd = 1e9;
    for (size_t t = 0; t < apples.size(); ++t) {
      const double d = (e.c - apples[t].center_m).norm();
      if (!used[t] && d < 0.5 * apples[t].radius_m && d < bd) bd = d, best = static_cast<int>(t);
    }
    if (best < 0) continue;
    used[static_cast<size_t>(best)] = true;
    s.correct++;
    if (coverage[static_cast<size_t>(best)] >= 0.5) {
      s.found_visible++;
      s.abs_diam_mm += 2000 * std::abs(e.r - apples[static_cast<size_t>(best)].radius_m);
      s.centre_mm += 1000 * bd;
      s.sized++;
    }
  }
  for (double c : coverage) s.truth_visible += c >= 0.5;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Apples in merged unorganized clouds: pomona vs PCL region growing + sphere RANSAC"};
  int scenes = 10, views = 6, apples = 12, first_seed = 1;
  cloud3d::FindApplesOptions fo;
  app.add_option("--scenes", scenes)->capture_default_str();
  app.add_option("--first-seed", first_seed, "Scene seeds first_seed .. first_seed + scenes - 1")
      ->capture_default_str();
  app.add_option("--max-outside-ratio", fo.max_outside_ratio, "findApples' wood test (large = off)")
      ->capture_default_str();
  app.add_option("--views", views)->capture_default_str();
  app.add_option("--apples", apples)->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  const sim::CameraModel cam = sim::cameraModel("realsense-d415");
  Score ours, pcl_s;
  size_t points = 0;
  for (int s = first_seed; s < first_seed + scenes; ++s) {
    sim::SceneOptions so;
    so.seed = static_cast<std::uint64_t>(s);
    so.n_apples = apples;
    const sim::Scene world = sim::generateScene(so, cam);
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    for (const auto& a : world.apples) centre += a.center_m / static_cast<double>(world.apples.size());
    const sim::MergedCloud m =
        sim::renderMergedCloud(world, cam, sim::aroundPoses(centre, centre.z(), views), 1000 * so.seed);
    points += m.cloud.size();
    std::vector<Eigen::Vector3d> pts;
    for (const auto& p : m.cloud.xyz) pts.push_back(p.cast<double>());
    std::vector<double> coverage;
    for (size_t t = 0; t < world.apples.size(); ++t) {
      std::vector<int> idx;
      for (size_t i = 0; i < m.apple.size(); ++i)
        if (m.apple[i] == static_cast<int>(t)) idx.push_back(static_cast<int>(i));
      coverage.push_back(cloud3d::sphereCoverage(pts, idx, world.apples[t].center_m));
    }
    auto t0 = std::chrono::steady_clock::now();
    const cloud3d::FindApplesResult r = cloud3d::findApples(m.cloud, fo);
    ours.ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    std::vector<Estimate> e;
    for (const auto& f : r.fruits) e.push_back({*f.center_m, f.radius_m});
    score(e, world.apples, coverage, ours);
    t0 = std::chrono::steady_clock::now();
    const std::vector<Estimate> b = pclBaseline(m.cloud, r.voxel_m, 0.025, 0.065);
    pcl_s.ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    score(b, world.apples, coverage, pcl_s);
    std::printf("scene %d: %zu points, %s\n", s, m.cloud.size(), r.summary().c_str());
  }
  std::printf("\n%d scenes, %d views each, %d apples per tree, %.0f k points per merged cloud on average\n\n", scenes,
              views, apples, points / 1000.0 / scenes);
  std::printf(
      "| method | recall (>= 50 %% covered) | precision | diameter MAE, mm | centre error, mm | ms per cloud |\n");
  std::printf("| --- | --- | --- | --- | --- | --- |\n");
  for (const auto& [name, s] :
       std::map<std::string, Score>{{"pomona findApples", ours}, {"PCL region growing + SACMODEL_SPHERE", pcl_s}})
    std::printf("| %s | %.3f (%d/%d) | %.3f (%d/%d) | %.2f | %.2f | %.0f |\n", name.c_str(),
                static_cast<double>(s.found_visible) / std::max(1, s.truth_visible), s.found_visible, s.truth_visible,
                static_cast<double>(s.correct) / std::max(1, s.estimates), s.correct, s.estimates,
                s.abs_diam_mm / std::max(1, s.sized), s.centre_mm / std::max(1, s.sized), s.ms / scenes);
  return 0;
}
