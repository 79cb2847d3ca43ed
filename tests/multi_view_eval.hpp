#pragma once
// Fusion over frames on synthetic multi-view sequences (issue 10), shared by test_fusion and
// bench_pipeline: one tree rendered from several eye-in-hand arm poses, truth boxes as
// detections, every frame through one Pipeline; fused centres compared with the truth and with
// the single-frame fits of the same apples.
#include <cmath>
#include <map>
#include <string>
#include <vector>

#include "pomona/pipeline.hpp"
#include "pomona/sim/multi_view.hpp"
#include "pomona/sim/render.hpp"

namespace pomona::test {

struct FusionEval {
  double single_error_sum = 0;  // world-frame centre error of single-frame fits (apples fused >= 3 times)
  int single_n = 0;
  double fused_error_sum = 0;  // of the fused centres of the same apples
  int fused_n = 0;
  int known = 0;             // fused fruits at the end
  int duplicates = 0;        // fused fruits beyond the first of one truth apple
  int merged = 0;            // fused fruits that took correct fits (within a radius) of two truth apples
  int merged_misfit = 0;     // ... that took a fit of another apple that was off by more than its radius
  int merge_risk_pairs = 0;  // truth pairs closer than 2.5 radii (both observed): merge tests
  double singleMean() const { return single_n ? single_error_sum / single_n : 0; }
  double fusedMean() const { return fused_n ? fused_error_sum / fused_n : 0; }
  void add(const FusionEval& o) {
    single_error_sum += o.single_error_sum, single_n += o.single_n;
    fused_error_sum += o.fused_error_sum, fused_n += o.fused_n;
    known += o.known, duplicates += o.duplicates, merged += o.merged, merged_misfit += o.merged_misfit;
    merge_risk_pairs += o.merge_risk_pairs;
  }
};

// T_gripper_camera of the simulated arm: the camera 5 cm ahead of and 8 cm above the flange.
inline Pose simHandEye() {
  Pose T = Pose::Identity();
  T.linear() = Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitX()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(0.0, -0.08, 0.05);
  return T;
}

inline FusionEval evaluateFusion(const sim::SceneOptions& so, const sim::MultiViewOptions& mv,
                                 const std::string& camera, PipelineConfig config) {
  const sim::CameraModel cam = sim::cameraModel(camera);
  const sim::Scene world = sim::generateScene(so, cam);
  Eigen::Vector3d look = Eigen::Vector3d::Zero();
  for (const auto& a : world.apples) look += a.center_m / static_cast<double>(world.apples.size());
  const std::vector<Pose> views = sim::viewPoses(mv, look);
  Pipeline p(config);
  const Pose T_gripper_camera = simHandEye();
  p.setHandEye(calib::HandEyeMode::eye_in_hand, T_gripper_camera);
  // Base frame = world frame shifted, so that base and camera frames differ.
  Pose T_base_world = Pose::Identity();
  T_base_world.translation() = Eigen::Vector3d(0.4, 0.1, -0.2);
  std::map<std::string, size_t> truth_index;
  for (size_t i = 0; i < world.apples.size(); ++i) truth_index[world.apples[i].id] = i;
  std::map<int, std::map<std::string, bool>> truth_of;       // fused id -> truth ids observed (any fit correct?)
  std::map<std::string, std::vector<double>> single_errors;  // truth id -> single-frame errors
  Scene last;
  for (size_t v = 0; v < views.size(); ++v) {
    const sim::Rendered r = sim::render(sim::sceneInView(world, views[v]), cam, so.seed * 1000 + v);
    const std::vector<Detection2D> dets = sim::truthDetections(r.truth);
    const Pose T_base_gripper = T_base_world * views[v] * T_gripper_camera.inverse();
    last = p.process(r.frame, dets, T_base_gripper);
    for (size_t i = 0; i < last.fruits.size(); ++i) {
      const Fruit& f = last.fruits[i];
      if (!f.center_base_m) continue;
      const auto& a = world.apples[truth_index.at(f.id)];
      const double err = (*f.center_base_m - T_base_world * a.center_m).norm();
      single_errors[f.id].push_back(err);
      truth_of[last.fruit_ids[i]][f.id] |= err < a.radius_m;
    }
  }
  FusionEval e;
  e.known = static_cast<int>(last.known.size());
  std::map<std::string, int> fused_count;
  for (const KnownFruit& k : last.known) {
    const auto& ids = truth_of[k.id];
    int correct = 0;
    for (const auto& [tid, ok] : ids) correct += ok;
    e.merged += correct > 1;
    e.merged_misfit += ids.size() > 1 && correct <= 1;
    if (ids.empty()) continue;
    // The apple it stands for: the one with a correct fit, else the first.
    std::string id = ids.begin()->first;
    for (const auto& [tid, ok] : ids)
      if (ok) id = tid;
    if (++fused_count[id] > 1) {
      ++e.duplicates;
      continue;
    }
    if (k.n_views < 3 || ids.size() > 1) continue;
    const auto& a = world.apples[truth_index.at(id)];
    e.fused_error_sum += (k.center_m - T_base_world * a.center_m).norm();
    ++e.fused_n;
    for (double s : single_errors[id]) e.single_error_sum += s, ++e.single_n;
  }
  // Close pairs that fusion must keep apart.
  for (size_t i = 0; i < world.apples.size(); ++i)
    for (size_t j = i + 1; j < world.apples.size(); ++j) {
      const auto &a = world.apples[i], &b = world.apples[j];
      if (!single_errors.count(a.id) || !single_errors.count(b.id)) continue;
      e.merge_risk_pairs += (a.center_m - b.center_m).norm() < 2.5 * std::min(a.radius_m, b.radius_m);
    }
  return e;
}

}  // namespace pomona::test
