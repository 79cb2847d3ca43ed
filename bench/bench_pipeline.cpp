// The controller's whole frame (issue 10): latency by stage of Pipeline::process on generated
// 640x480 and 1280x720 RealSense D415 frames with about 20 apples (detect with the built-in
// model, lift + fit, fusion, map update, clusters + corridors + order), on 1 and 2 threads;
// and fusion over frames on multi-view sequences of the same trees (fused centre error
// against the single-frame error of the same apples, duplicates, merged apples), including
// trees whose apples touch in pairs. Prints markdown.
//
//   bench_pipeline [--frames N] [--apples N] [--sequences N] [--views N] [--no-defences] [--no-size-prior]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include <CLI/CLI.hpp>

#include "multi_view_eval.hpp"
#include "pomona/pipeline.hpp"
#include "pomona/sim/render.hpp"

using namespace pomona;

namespace {

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

sim::CameraModel d415At(int width) {
  sim::CameraModel cam = sim::cameraModel("realsense-d415");
  if (width == 1280) {  // the D415 colour stream at 1280x720 (its factory intrinsics)
    cam.intrinsics.width = 1280, cam.intrinsics.height = 720;
    cam.intrinsics.fx = 923.1, cam.intrinsics.fy = 923.5, cam.intrinsics.cx = 641.8, cam.intrinsics.cy = 357.9;
  }
  return cam;
}

struct Latency {
  std::vector<double> detect, prepare, localize, fusion, map, plan, total, after_detection;
  double apples = 0, located = 0;
};

// Frame k of a row: a new tree each time (seeds 100, 101, ...; frame 0 is a warm-up: model
// load, first allocations). given_boxes: every apple with >= 50 visible pixels as a box (about
// all 20 of the tree) instead of the detector, for what "after detection" costs on a full
// 20-apple frame.
bool g_no_defences = false;  // --no-defences: real_frame_defences off (issue 12's plain fit)
bool g_no_size_prior = false;  // --no-size-prior: PipelineConfig::size_prior off

Latency runLatency(int width, int threads, int frames, int apples, bool given_boxes) {
  const sim::CameraModel cam = d415At(width);
  cv::setNumThreads(threads);  // the detector's (OpenCV DNN) pool, which the pipeline's tasks share
  PipelineConfig c;
  c.real_frame_defences = !g_no_defences;
  c.size_prior = !g_no_size_prior;
  c.threads = threads;
  c.fusion.enabled = false;                     // independent frames: every frame plans all of its apples
  if (given_boxes) c.detector.kind = "colour";  // not run: no model to load
  Pipeline p(c);
  Latency l;
  for (int k = 0; k < frames + 1; ++k) {
    sim::SceneOptions so;
    so.seed = 100 + static_cast<std::uint64_t>(k);
    so.n_apples = apples;
    sim::Rendered r = sim::render(sim::generateScene(so, cam), cam, so.seed);
    // A RealSense frame is colour and aligned depth: the pipeline builds its cloud (the renderer
    // made one, which a camera would not).
    r.frame.cloud.reset();
    const std::vector<Detection2D> boxes = given_boxes ? sim::truthDetections(r.truth) : std::vector<Detection2D>{};
    p.reset();  // the map holds this frame only
    const Scene s = given_boxes ? p.process(r.frame, boxes) : p.process(r.frame);
    if (k == 0) continue;
    l.detect.push_back(s.times_ms.detect);
    l.prepare.push_back(s.times_ms.prepare);
    l.localize.push_back(s.times_ms.localize);
    l.fusion.push_back(s.times_ms.fusion);
    l.map.push_back(s.times_ms.map);
    l.plan.push_back(s.times_ms.plan);
    l.total.push_back(s.times_ms.total);
    // After detection: what a controller waits for once the boxes are known (the noise
    // estimate is counted only where it does not overlap the detector).
    const bool overlapped = threads >= 2 && !given_boxes;
    l.after_detection.push_back((overlapped ? 0 : s.times_ms.prepare) + s.times_ms.localize + s.times_ms.fusion +
                                s.times_ms.plan);
    l.apples += static_cast<double>(s.fruits.size()) / frames;
    for (const Fruit& f : s.fruits) l.located += f.center_m ? 1.0 / frames : 0.0;
  }
  return l;
}

void latencySection(int frames, int apples) {
  std::printf("## Whole-frame latency by stage (median ms over %d frames, %d apples per tree)\n\n", frames, apples);
  std::printf(
      "| frame | threads | detections | located | detect | cloud + noise | lift + fit | fusion | map update | "
      "clusters + plan | after detection, no map (target <= 5 on 1 thread) | whole frame (target <= 33 on 2) |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (int width : {640, 1280})
    for (int threads : {1, 2}) {
      const Latency l = runLatency(width, threads, frames, apples, false);
      std::printf("| %s | %d | %.1f | %.1f | %.1f | %.1f%s | %.1f | %.2f | %.1f | %.1f | %.1f | %.1f |\n",
                  width == 640 ? "640x480" : "1280x720", threads, l.apples, l.located, median(l.detect),
                  median(l.prepare), threads >= 2 ? " (during detect)" : "", median(l.localize), median(l.fusion),
                  median(l.map), median(l.plan), median(l.after_detection), median(l.total));
    }
  std::printf(
      "\nThe same trees at 640x480 with every apple of >= 50 visible pixels as a given box (no detector):\n\n"
      "| threads | boxes | located | cloud + noise | lift + fit | clusters + plan | after detection, no map |\n"
      "|---|---|---|---|---|---|---|\n");
  for (int threads : {1, 2}) {
    const Latency l = runLatency(640, threads, frames, apples, true);
    std::printf("| %d | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f |\n", threads, l.apples, l.located, median(l.prepare),
                median(l.localize), median(l.plan), median(l.after_detection));
  }
  std::printf("\n");
}

void fusionSection(int sequences, int views) {
  std::printf("## Fusion over frames (%d sequences x %d views, eye-in-hand arm poses, truth boxes)\n\n", sequences,
              views);
  std::printf(
      "| trees | fused apples (>= 3 views) | single-frame error mm | fused error mm | ratio | fruits | duplicates | "
      "merged (correct fits) | merged (a misfit) | close pairs (< 2.5 r) "
      "|\n|---|---|---|---|---|---|---|---|---|---|\n");
  for (int dense = 0; dense < 2; ++dense) {
    test::FusionEval total;
    for (int k = 0; k < sequences; ++k) {
      sim::SceneOptions so;
      so.seed = 500 + static_cast<std::uint64_t>(k);
      so.n_apples = dense ? 60 : 20;
      if (dense) so.min_distance_m = 0.6, so.max_distance_m = 0.8;  // a crowded canopy: apples in contact
      sim::MultiViewOptions mv;
      mv.n_views = views;
      mv.seed = so.seed;
      PipelineConfig pc;
      pc.real_frame_defences = !g_no_defences;
      pc.size_prior = !g_no_size_prior;
      total.add(test::evaluateFusion(so, mv, "realsense-d415", pc));
    }
    std::printf("| %s | %d | %.2f | %.2f | %.2f | %d | %d (%.1f %%) | %d | %d | %d |\n",
                dense ? "crowded (60 apples)" : "20 apples", total.fused_n, total.singleMean() * 1000,
                total.fusedMean() * 1000, total.fusedMean() / total.singleMean(), total.known, total.duplicates,
                100.0 * total.duplicates / std::max(1, total.known), total.merged, total.merged_misfit,
                total.merge_risk_pairs);
  }
  std::printf("\n");
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app("Pipeline latency by stage and fusion over frames");
  int frames = 10, apples = 20, sequences = 10, views = 6;
  app.add_option("--frames", frames, "Frames per latency row")->capture_default_str()->check(CLI::Range(1, 1000));
  app.add_option("--apples", apples, "Apples per generated tree")->capture_default_str()->check(CLI::Range(1, 200));
  app.add_option("--sequences", sequences, "Multi-view sequences per fusion row")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  app.add_option("--views", views, "Views per sequence")->capture_default_str()->check(CLI::Range(2, 50));
  app.add_flag("--no-defences", g_no_defences, "real_frame_defences off (issue 12's plain fit), for comparison");
  app.add_flag("--no-size-prior", g_no_size_prior, "size_prior off (each fruit's own readings alone), for comparison");
  CLI11_PARSE(app, argc, argv);
  latencySection(frames, apples);
  fusionSection(sequences, views);
  return 0;
}
