// Soak: many frames through the controller's per-frame pipeline (built-in detector, lift + fit,
// clusters, obstacle map, plan), cycling over a few rendered scenes, with the process's peak and
// current resident memory at checkpoints. A leak or an unbounded cache shows as growth between
// the early and the late checkpoint. Prints markdown.
//
//   bench_soak [--frames 10000] [--scenes 8] [--camera realsense-d415]
#include <chrono>
#include <cstdio>
#include <fstream>
#include <set>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "pomona/detect/onnx_yolo.hpp"
#include "pomona/harvest.hpp"
#include "pomona/localize.hpp"
#include "pomona/sim/render.hpp"

using namespace pomona;

namespace {

// VmHWM (peak) and VmRSS (now) of this process, kB.
void residentMemoryKb(long* peak, long* now) {
  std::ifstream in("/proc/self/status");
  for (std::string key; in >> key;) {
    if (key == "VmHWM:")
      in >> *peak;
    else if (key == "VmRSS:")
      in >> *now;
    else
      in.ignore(1 << 12, '\n');
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Soak: frames through the per-frame pipeline with resident memory at checkpoints"};
  int frames = 10000, scenes = 8;
  std::string camera_name = "realsense-d415";
  app.add_option("--frames", frames, "Frames to process")->check(CLI::Range(1, 10000000))->capture_default_str();
  app.add_option("--scenes", scenes, "Distinct rendered scenes to cycle over")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  app.add_option("--camera", camera_name, "Camera model")->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  const sim::CameraModel camera = sim::cameraModel(camera_name);
  std::vector<sim::Rendered> rendered;
  for (int s = 0; s < scenes; ++s) {
    sim::SceneOptions o;
    o.seed = 100 + static_cast<std::uint64_t>(s);
    o.n_apples = 20;
    rendered.push_back(sim::render(sim::generateScene(o, camera), camera, o.seed));
  }
  detect::OnnxYoloDetector detector(detect::builtinModelOptions());
  std::set<int> checkpoints{1, 10, 100, 1000, 2000, 5000, 10000, frames};
  long peak0 = 0, now0 = 0;
  residentMemoryKb(&peak0, &now0);
  std::printf(
      "# Soak\n\n%d frames, %d scenes of 20 apples cycled (%s %dx%d): built-in detector, localizeFruits, planHarvest "
      "(fresh obstacle map per frame), OpenCV and Ceres at their default threads.\nAfter setup: peak %.1f MB, resident "
      "%.1f MB.\n\n"
      "| frames | peak RSS (MB) | resident (MB) | apples located (total) | ms per frame (since last row) "
      "|\n|---|---|---|---|---|\n",
      frames, scenes, camera.name.c_str(), camera.intrinsics.width, camera.intrinsics.height, peak0 / 1024.0,
      now0 / 1024.0);
  std::size_t located = 0;
  auto t_last = std::chrono::steady_clock::now();
  int f_last = 0;
  for (int f = 1; f <= frames; ++f) {
    const sim::Rendered& r = rendered[static_cast<size_t>(f % scenes)];
    const Frame& frame = r.frame;
    std::vector<Detection2D> dets = detector.detect(frame.color);
    for (size_t i = 0; i < dets.size(); ++i) dets[i].id = "a" + std::to_string(i);
    std::vector<Fruit> fruits = localizeFruits(*frame.cloud, frame.intrinsics, dets);
    planHarvest(*frame.cloud, frame.intrinsics, fruits);
    for (const auto& fruit : fruits) located += fruit.status == FruitStatus::ok;
    if (checkpoints.count(f)) {
      long peak = 0, now = 0;
      residentMemoryKb(&peak, &now);
      const auto t = std::chrono::steady_clock::now();
      const double ms = std::chrono::duration<double, std::milli>(t - t_last).count() / (f - f_last);
      std::printf("| %d | %.1f | %.1f | %zu | %.1f |\n", f, peak / 1024.0, now / 1024.0, located, ms);
      std::fflush(stdout);
      t_last = t, f_last = f;
    }
  }
  return 0;
}
