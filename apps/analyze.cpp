// pomona analyze: lift and fit every detected apple in RGB-D frame directories or organized
// PCDs, and write the results JSON and the fruits CSV (docs/formats.md). One input prints the
// full report; many print a line each, run on --jobs workers, and a bad input becomes an
// error entry (the others complete; the exit code is then 1).
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <mutex>
#include <sstream>
#include <thread>

#include <unistd.h>

#include <opencv2/core/utility.hpp>
#include <filesystem>
#include <iomanip>
#include <optional>
#include <iostream>

#include "commands.hpp"
#include "detector_args.hpp"
#include "pomona/cloud/noise_estimate.hpp"
#include "pomona/cloud/organized_cloud.hpp"
#include "pomona/depth_noise.hpp"
#include "pomona/error.hpp"
#include "pomona/io/fruits_csv.hpp"
#include "pomona/io/json.hpp"
#include "pomona/io/pcd.hpp"
#include "pomona/io/rgbd_frame.hpp"
#include "pomona/harvest.hpp"
#include "pomona/io/calib_io.hpp"
#include "pomona/io/frame_input.hpp"
#include "pomona/pose.hpp"
#include "pomona/localize.hpp"
#include "pomona/pipeline_config.hpp"

namespace pomona::app {

namespace {

struct AnalyzeArgs {
  std::vector<std::string> inputs;  // frame directories and organized PCDs
  std::string list;                 // --list: a file of inputs, one per line
  std::string csv;                  // --csv: one row per fruit
  int jobs = 1;
  bool quiet = false;
  std::string detections, out, intrinsics;
  double min_radius = 0.025, max_radius = 0.065;
  double map_resolution = 0.01, gripper_radius = 0.03;
  std::vector<double> depth_noise;  // sigma0_m per_m2
  std::string sensor;
  bool no_noise_estimate = false;
  std::string map_out, hand_eye;
  std::vector<double> gripper_pose;  // tx ty tz qx qy qz qw: T_base_gripper for eye-in-hand
  DetectorArgs det;
};

// --list FILE: one input per line; blank lines and lines starting with # are skipped.
std::vector<std::string> readInputList(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error(path + ": cannot read the --list file");
  std::vector<std::string> out;
  for (std::string line; std::getline(in, line);) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const size_t b = line.find_first_not_of(" \t");
    if (b == std::string::npos || line[b] == '#') continue;
    out.push_back(line.substr(b, line.find_last_not_of(" \t") - b + 1));
  }
  if (out.empty()) throw Error(path + ": the --list file names no input");
  return out;
}

// What this run reads, so that no output can replace it.
std::vector<io::NamedPath> inputsOf(const AnalyzeArgs& a) {
  std::vector<io::NamedPath> in;
  for (const std::string& input : a.inputs) {
    const auto files = io::frameInputFiles(input);
    in.insert(in.end(), files.begin(), files.end());
  }
  in.push_back({a.list, "--list file"});
  in.push_back({a.detections, "--detections file"});
  in.push_back({a.intrinsics, "--intrinsics file"});
  in.push_back({a.hand_eye, "--hand-eye file"});
  return in;
}

// One input: read, detect (or take --detections), lift, fit, plan. With `table` the whole
// report of today's single-input command goes to log, else one summary line.
struct OneResult {
  io::FrameResult fr;
  map::ObstacleMap map;
};

OneResult analyzeOne(const AnalyzeArgs& a, const std::string& input, const std::optional<Pose>& T_base_gripper,
                     const detect::Detector* detector, bool table, std::ostream& log) {
  Frame f = io::readFrameInput(input, a.intrinsics, inputLimits());
  for (const auto& w : cloud::depthWarnings(*f.cloud, f.depth.empty() ? f.source : f.source + "/depth.png"))
    log << "warning: " << w << "\n";
  std::vector<Detection2D> dets;
  std::string det_source = a.detections;
  if (!a.detections.empty()) {
    dets = io::readDetectionsJson(a.detections, inputLimits());
  } else {
    if (!detector) throw Error("analyze: no detector");  // the callers make one unless --detections
    dets = detector->detect(f.color, f.depth.empty() ? nullptr : &f.depth, &f.intrinsics);
    for (size_t i = 0; i < dets.size(); ++i) dets[i].id = "a" + std::to_string(i);
    det_source = detector->name();
  }
  // The settings every stage shares, once (PipelineConfig fills each stage's options).
  PipelineConfig config;
  config.radius = {a.min_radius, a.max_radius};
  config.map_resolution_m = a.map_resolution;
  config.gripper_radius_m = a.gripper_radius;
  LocalizeOptions o;
  // The depth model: --depth-noise, else --sensor, else what the input says, else the
  // D415 default; then tightened by the noise measured in this frame (never widened).
  std::string model_from;
  if (!a.depth_noise.empty()) {
    if (!a.sensor.empty()) throw Error("--depth-noise and --sensor both set the noise model: give one");
    o.fit.depth_noise = {a.depth_noise[0], 0.0, a.depth_noise[1]};
    std::string why;
    if (!o.fit.depth_noise.IsValid(&why)) throw Error("--depth-noise: " + why);
    model_from = "--depth-noise";
  } else {
    const std::string name = !a.sensor.empty() ? a.sensor : (!f.sensor.empty() ? f.sensor : "realsense-d415");
    o.fit.depth_noise = sensorPreset(name).noise;
    model_from = name + (!a.sensor.empty() ? " (--sensor)" : (!f.sensor.empty() ? " (named by the input)" : " (default; pass --sensor)"));
  }
  if (!a.no_noise_estimate) {
    const cloud::NoiseEstimate est = cloud::estimateDepthNoise(*f.cloud, o.fit.depth_noise);
    o.fit.depth_noise = est.noise;
    model_from += "; " + est.summary();
  }
  o = config.localizeOptions(o.fit.depth_noise);
  std::vector<Fruit> fruits = localizeFruits(*f.cloud, f.intrinsics, dets, o);
  std::optional<Pose> T_base_camera;
  if (!a.hand_eye.empty()) {
    const io::HandEyeFile he = io::readHandEyeYaml(a.hand_eye);
    T_base_camera = cameraInBase(he.mode, he.T, T_base_gripper, a.hand_eye, "--gripper-pose (T_base_gripper, tx ty tz qx qy qz qw)");
    for (auto& fruit : fruits)
      if (fruit.center_m) fruit.center_base_m = *T_base_camera * *fruit.center_m;
  }
  const HarvestOptions ho = config.harvestOptions(o.fit.depth_noise);
  map::ObstacleMap obstacle_map;
  const HarvestPlan hp = planHarvest(*f.cloud, f.intrinsics, fruits, ho, &obstacle_map);
  if (T_base_camera)
    for (auto& fruit : fruits)
      if (fruit.approach_dir_m) fruit.approach_dir_base = T_base_camera->linear() * *fruit.approach_dir_m;
  io::FrameResult fr = io::frameResult(f.source, f.intrinsics, std::move(fruits), hp.clusters, hp.plan.order);
  if (!table) {
    int ok = 0;
    for (const auto& fruit : fr.fruits) ok += fruit.status == "ok";
    log << f.source << ": " << dets.size() << " detections, " << ok << " apples located, " << fr.clusters.size()
        << " picking clusters\n";
    return {std::move(fr), std::move(obstacle_map)};
  }
  int ok = 0;
  for (const auto& fruit : fr.fruits) ok += fruit.status == "ok";
  log << f.source << ": " << f.intrinsics.width << "x" << f.intrinsics.height << ", " << dets.size()
            << " detections (" << det_source << "), " << ok << " apples located\n";
  log << "  depth model: " << model_from << "\n";
  log << "  " << fr.clusters.size() << " picking clusters, " << hp.plan.order.size() << " fruits planned ("
            << hp.plan.method << ", path " << std::fixed << std::setprecision(2) << hp.plan.path_length_m << " m, "
            << std::setprecision(1) << hp.plan.time_s << " s at " << ho.plan.speed_m_s * 1000 << " mm/s), "
            << hp.plan.skipped.size() << " skipped\n";
  for (const auto& s : hp.plan.skipped) log << "  skipped " << s.id << ": " << s.reason << "\n";
  log << "  id        status                 x_m     y_m     z_m    diam_mm  sigma_mm  visible  cluster  pick  clear  blocked_by\n";
  for (const auto& fruit : fr.fruits) {
    log << "  " << std::left << std::setw(9) << fruit.id << " " << std::setw(20) << fruit.status << std::right;
    if (fruit.center_m) {
      const Eigen::Vector3d& c = *fruit.center_m;
      log << std::fixed << std::setprecision(3) << std::setw(8) << c.x() << std::setw(8) << c.y()
                << std::setw(8) << c.z() << std::setprecision(1) << std::setw(9) << 2000 * fruit.radius_m
                << std::setw(9) << 1000 * fruit.center_sigma_m.norm() << std::setprecision(2) << std::setw(9)
                << fruit.visible_fraction << std::setw(9) << fruit.cluster << std::setw(6) << fruit.pick_rank
                << std::setw(7) << (fruit.approach_clear ? (*fruit.approach_clear ? "yes" : "no") : "-") << "  "
                << (fruit.blocked_by.empty() ? "-" : fruit.blocked_by);
    }
    log << "\n";
  }
  return {std::move(fr), std::move(obstacle_map)};
}

// Every input, in order, on --jobs workers (each with its own detector: a network is not
// shared between threads). A failed input becomes an error entry naming it; the others go on.
// Results are stored by input index, so they do not depend on the number of jobs.
int analyzeAll(const AnalyzeArgs& a, const std::optional<Pose>& T_base_gripper) {
  const bool single = a.inputs.size() == 1;
  if (single) {
    const auto detector = a.detections.empty() ? makeDetectorFromFlags(a.det) : nullptr;
    OneResult r = analyzeOne(a, a.inputs[0], T_base_gripper, detector.get(), true, std::cout);
    if (!a.map_out.empty()) r.map.save(a.map_out);
    if (!a.out.empty()) io::writeResultsJson(a.out, {r.fr});
    if (!a.csv.empty()) io::writeFruitsCsv(a.csv, {r.fr});
    if (!a.out.empty()) std::cout << "results: " << a.out << "\n";
    return 0;
  }
  const size_t n = a.inputs.size();
  // The jobs are the parallelism: each detector runs single-threaded, so that OpenCV's pool
  // does not put more threads than cores on the machine.
  if (a.jobs > 1) cv::setNumThreads(1);
  std::vector<io::FrameResult> results(n);
  std::vector<std::string> lines(n);
  std::atomic<size_t> next{0}, done{0};
  std::mutex progress_mutex;
  const bool progress = !a.quiet && isatty(fileno(stderr));
  const auto t0 = std::chrono::steady_clock::now();
  // The first detector is made here: a detector that cannot be built (a bad --model) is the
  // command's error, not every input's.
  const int jobs = std::min<int>(a.jobs, static_cast<int>(n));
  std::vector<std::unique_ptr<detect::Detector>> detectors(static_cast<size_t>(jobs));
  detectors[0] = makeDetectorFromFlags(a.det);
  auto worker = [&](int j) {
    std::unique_ptr<detect::Detector>& detector = detectors[static_cast<size_t>(j)];
    for (size_t i = next++; i < n; i = next++) {
      std::ostringstream log;
      try {
        if (!detector) detector = makeDetectorFromFlags(a.det);
        results[i] = analyzeOne(a, a.inputs[i], T_base_gripper, detector.get(), false, log).fr;
      } catch (const std::exception& e) {
        results[i] = io::FrameResult{};
        results[i].source = a.inputs[i];
        results[i].error = e.what();
        log << a.inputs[i] << ": ERROR " << e.what() << "\n";
      }
      lines[i] = log.str();
      const size_t k = ++done;
      if (progress) {
        const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        const std::lock_guard<std::mutex> lock(progress_mutex);
        std::fprintf(stderr, "\r[%zu/%zu] %.1f frames/s, ETA %.0f s   ", k, n, k / std::max(s, 1e-9),
                     (n - k) * s / static_cast<double>(k));
        std::fflush(stderr);
      }
    }
  };
  std::vector<std::thread> pool;
  for (int j = 0; j < jobs; ++j) pool.emplace_back(worker, j);
  for (auto& t : pool) t.join();
  if (progress) std::fprintf(stderr, "\n");
  int failed = 0;
  for (size_t i = 0; i < n; ++i) {
    if (!a.quiet) std::cout << lines[i];
    failed += !results[i].error.empty();
  }
  if (!a.out.empty()) io::writeResultsJson(a.out, results);
  if (!a.csv.empty()) io::writeFruitsCsv(a.csv, results);
  std::cout << n << " inputs, " << n - failed << " analysed, " << failed << " failed";
  if (!a.out.empty()) std::cout << "; results: " << a.out;
  if (!a.csv.empty()) std::cout << "; fruits: " << a.csv;
  std::cout << "\n";
  return failed ? 1 : 0;
}

}  // namespace

void addAnalyze(CLI::App& app, Runner& run) {
  auto a = std::make_shared<AnalyzeArgs>();
  CLI::App* cmd = app.add_subcommand("analyze", "Locate and size every detected apple in a frame directory or organized PCD");
  cmd->add_option("inputs", a->inputs, "RGB-D frame directories and organized .pcd files (one keeps the full report)");
  cmd->add_option("--list", a->list, "A file of inputs, one per line (blank lines and # comments skipped)");
  cmd->add_option("--csv", a->csv, "Fruits CSV to write: one row per fruit of every input");
  cmd->add_option("--jobs", a->jobs, "Inputs analysed in parallel")->capture_default_str()->check(CLI::Range(1, 256));
  cmd->add_flag("--quiet", a->quiet, "No per-input lines and no progress (the summary line stays)");
  cmd->add_option("--detections", a->detections, "Detections JSON (box_xyxy_px per apple); default: run --detector");
  cmd->add_option("--out", a->out, "Results JSON to write");
  cmd->add_option("--intrinsics", a->intrinsics, "Intrinsics YAML for a PCD input (default: recovered from the grid)");
  cmd->add_option("--min-radius", a->min_radius, "Smallest plausible apple radius, metres")->capture_default_str();
  cmd->add_option("--max-radius", a->max_radius, "Largest plausible apple radius, metres")->capture_default_str();
  cmd->add_option("--sensor", a->sensor,
                  "Depth sensor preset for the noise model (" + sensorPresetNames() +
                      "); default: the input's own (intrinsics.yaml 'sensor', a PCD '# sensor:' comment), else realsense-d415");
  cmd->add_option("--depth-noise", a->depth_noise,
                  "Depth noise sigma(z) = A + B z^2 (metres): A B, instead of a sensor preset")
      ->expected(2);
  cmd->add_flag("--no-noise-estimate", a->no_noise_estimate,
                "Use the noise model as given (default: tightened by the noise measured in the frame)");
  cmd->add_option("--map-resolution", a->map_resolution, "Obstacle octree voxel edge, metres")->capture_default_str();
  cmd->add_option("--gripper-radius", a->gripper_radius, "Approach corridor radius, metres")->capture_default_str();
  cmd->add_option("--map-out", a->map_out, "Write the obstacle octree (.ot)");
  cmd->add_option("--hand-eye", a->hand_eye, "Hand-eye result YAML: fruits also in the arm base frame (center_base_m)");
  cmd->add_option("--gripper-pose", a->gripper_pose, "T_base_gripper at capture, tx ty tz qx qy qz qw (eye-in-hand)")->expected(7);
  addDetectorOptions(cmd, a->det);
  cmd->callback([a, &run] {
    run = [a] {
      if (!a->list.empty()) {
        const std::vector<std::string> listed = readInputList(a->list);
        a->inputs.insert(a->inputs.end(), listed.begin(), listed.end());
      }
      if (a->inputs.empty()) throw Error("analyze: give an input (frame directory or .pcd), or --list FILE");
      if (a->inputs.size() > 1 && !a->detections.empty())
        throw Error("--detections applies to one input (it holds one frame's boxes); " + std::to_string(a->inputs.size()) +
                    " inputs given");
      if (a->inputs.size() > 1 && !a->map_out.empty())
        throw Error("--map-out applies to one input (each frame's map is in its camera frame)");
      io::checkOutputPaths(inputsOf(*a), {{a->out, "--out"}, {a->map_out, "--map-out"}, {a->csv, "--csv"}});
      if (!a->gripper_pose.empty() && a->hand_eye.empty())
        throw Error("--gripper-pose needs --hand-eye FILE (the pose maps the camera into the base frame through it)");
      if (!(a->min_radius > 0 && a->min_radius < a->max_radius && a->max_radius < 1))
        throw Error("--min-radius and --max-radius: need 0 < min < max < 1 (metres)");
      if (!(a->map_resolution >= 0.001 && a->map_resolution <= 0.5)) throw Error("--map-resolution: must be in [0.001, 0.5] metres");
      if (!(a->gripper_radius > 0 && a->gripper_radius < 1)) throw Error("--gripper-radius: must be in (0, 1) metres");
      const std::optional<Pose> T_base_gripper =
          a->gripper_pose.empty() ? std::nullopt
                                  : std::optional<Pose>(poseFromXyzQuaternion(a->gripper_pose, "--gripper-pose",
                                                                              inputLimits().max_pose_translation_m));
      return analyzeAll(*a, T_base_gripper);
    };
  });
}

}  // namespace pomona::app
