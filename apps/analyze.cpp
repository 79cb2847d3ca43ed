// pomona analyze: lift and fit every detected apple in RGB-D frame directories or organized
// PCDs, and write the results JSON, the fruits CSV, annotated images, the HTML report and a PLY
// (docs/formats.md). One input prints the full report; many (sorted, optionally one --shard
// of them) print a line each, run on --jobs workers, and a bad input becomes an error entry
// (the others complete; the exit code is then 1).
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <exception>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>
#include <thread>

#include <opencv2/core/utility.hpp>

#include "batch_outputs.hpp"
#include "commands.hpp"
#include "detector_args.hpp"
#include "pomona/cloud/noise_estimate.hpp"
#include "pomona/io/obstacle_map_file.hpp"
#include "pomona/cloud/organized_cloud.hpp"
#include "pomona/cloud3d/find_apples.hpp"
#include "pomona/depth_noise.hpp"
#include "pomona/error.hpp"
#include "pomona/harvest.hpp"
#include "pomona/io/batch_inputs.hpp"
#include "pomona/io/calib_io.hpp"
#include "pomona/io/frame_input.hpp"
#include "pomona/io/image_file.hpp"
#include "pomona/io/json.hpp"
#include "pomona/io/pcd.hpp"
#include "pomona/localize.hpp"
#include "pomona/pipeline_config.hpp"
#include "pomona/pose.hpp"
#include "pomona/report/annotate.hpp"

namespace pomona::app {

namespace {

struct AnalyzeArgs {
  std::vector<std::string> inputs;  // frame directories, organized PCDs, directories of them, globs
  std::string list;                 // --list: a file of inputs, one per line
  std::string shard;                // --shard K/N
  std::string images;               // --images: a directory for the annotated PNGs
  BatchOutputs outputs;             // --out --csv --report --ply --size-classes
  int jobs = 1;
  bool quiet = false;
  std::string detections, intrinsics;
  double min_radius = 0.025, max_radius = 0.065;
  double map_resolution = 0.01, gripper_radius = 0.03;
  std::vector<double> depth_noise;  // sigma0_m per_m2
  std::string sensor;
  bool no_noise_estimate = false;
  bool real_frame_defences = true;
  bool box_radius = true;
  bool size_prior = true;
  bool spheroid = false;
  double flattening_rms = PipelineConfig{}.fruit_flattening_rms;
  // --align-warmup: inputs the batch learns its box alignment over (0 = none). Off by default: the
  // warm-up runs before the batch splits over its jobs, and at 8 it took the 2-job batch of 20
  // frames from 1.82x to 1.53x one job's rate (issue 11 asks 1.7x).
  int align_warmup = 0;
  std::string map_out, hand_eye;
  std::vector<double> gripper_pose;  // tx ty tz qx qy qz qw: T_base_gripper for eye-in-hand
  DetectorArgs det;
};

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

// The annotated image of an input (analyze --images), named by the input alone so that every
// run and shard names it alike; "" without --images.
std::string annotatedPath(const AnalyzeArgs& a, const std::string& input) {
  if (a.images.empty()) return "";
  return (std::filesystem::path(a.images) / report::annotatedImageName(input)).string();
}

// The depth model: --depth-noise, else --sensor, else what the input says, else the D415
// default; then tightened by the noise measured in this frame (never widened). `from` says
// where it came from, for the report.
DepthNoise depthModel(const AnalyzeArgs& a, const Frame& f, std::string& from) {
  DepthNoise noise;
  if (!a.depth_noise.empty()) {
    if (!a.sensor.empty()) throw Error("--depth-noise and --sensor both set the noise model: give one");
    noise = {a.depth_noise[0], 0.0, a.depth_noise[1]};
    std::string why;
    if (!noise.IsValid(&why)) throw Error("--depth-noise: " + why);
    from = "--depth-noise";
  } else {
    const std::string name = !a.sensor.empty() ? a.sensor : (!f.sensor.empty() ? f.sensor : "realsense-d415");
    noise = sensorPreset(name).noise;
    from = name + (!a.sensor.empty() ? " (--sensor)"
                                     : (!f.sensor.empty() ? " (named by the input)" : " (default; pass --sensor)"));
  }
  if (!a.no_noise_estimate) {
    const cloud::NoiseEstimate est = cloud::estimateDepthNoise(*f.cloud, noise);
    noise = est.noise;
    from += "; " + est.summary();
  }
  return noise;
}

// One input: read, detect (or take --detections), lift, fit, plan; with --images also its
// annotated picture. With `table` the whole report of the single-input command goes to log,
// else one summary line. keep_cloud keeps the frame's cloud (a one-input PLY).
struct OneResult {
  io::FrameResult fr;
  map::ObstacleMap map;
  std::optional<OrganizedCloud> cloud;
};

void logTable(const io::FrameResult& fr, const Frame& f, size_t n_dets, const std::string& det_source,
              const std::string& model_from, const HarvestPlan& hp, const HarvestOptions& ho, std::ostream& log) {
  int ok = 0;
  for (const auto& fruit : fr.fruits) ok += fruit.status == FruitStatus::ok;
  log << f.source << ": " << f.intrinsics.width << "x" << f.intrinsics.height << ", " << n_dets << " detections ("
      << det_source << "), " << ok << " apples located\n";
  log << "  depth model: " << model_from << "\n";
  log << "  " << fr.clusters.size() << " picking clusters, " << hp.plan.order.size() << " fruits planned ("
      << hp.plan.method << ", path " << std::fixed << std::setprecision(2) << hp.plan.path_length_m << " m, "
      << std::setprecision(1) << hp.plan.time_s << " s at " << ho.plan.speed_m_s * 1000 << " mm/s), "
      << hp.plan.skipped.size() << " skipped\n";
  for (const auto& s : hp.plan.skipped) log << "  skipped " << s.id << ": " << s.reason << "\n";
  log << "  id        status                 x_m     y_m     z_m    diam_mm  sigma_mm  visible  cluster  pick  clear  "
         "blocked_by\n";
  for (const auto& fruit : fr.fruits) {
    log << "  " << std::left << std::setw(9) << fruit.id << " " << std::setw(20) << toString(fruit.status)
        << std::right;
    if (fruit.center_m) {
      const Eigen::Vector3d& c = *fruit.center_m;
      log << std::fixed << std::setprecision(3) << std::setw(8) << c.x() << std::setw(8) << c.y() << std::setw(8)
          << c.z() << std::setprecision(1) << std::setw(9) << 2000 * fruit.radius_m << std::setw(9)
          << 1000 * fruit.center_sigma_m.norm() << std::setprecision(2) << std::setw(9) << fruit.visible_fraction
          << std::setw(9) << fruit.cluster << std::setw(6) << fruit.pick_rank << std::setw(7)
          << (fruit.approach_clear ? (*fruit.approach_clear ? "yes" : "no") : "-") << "  "
          << (fruit.blocked_by.empty() ? "-" : fruit.blocked_by);
    }
    log << "\n";
  }
}

// The settings every stage shares, once (PipelineConfig fills each stage's options).
PipelineConfig sharedSettings(const AnalyzeArgs& a) {
  PipelineConfig config;
  config.radius = {a.min_radius, a.max_radius};
  config.map_resolution_m = a.map_resolution;
  config.gripper_radius_m = a.gripper_radius;
  config.real_frame_defences = a.real_frame_defences;
  config.box_radius = a.box_radius;
  config.size_prior = a.size_prior;
  config.fruit_spheroid = a.spheroid;
  config.fruit_flattening_rms = a.flattening_rms;
  return config;
}

// With a hand-eye result: each fruit's centre and approach direction in the arm base frame too.
void addBaseFrame(std::vector<Fruit>& fruits, const std::optional<Pose>& T_base_camera) {
  if (!T_base_camera) return;
  for (auto& fruit : fruits) {
    if (fruit.center_m) fruit.center_base_m = *T_base_camera * *fruit.center_m;
    if (fruit.approach_dir_m) fruit.approach_dir_base = T_base_camera->linear() * *fruit.approach_dir_m;
  }
}

// An unorganized PCD (LiDAR, photogrammetry, merged views: no image grid, so no detector):
// apples found in 3D by their geometry (cloud3d/find_apples.hpp), then the same clusters,
// obstacle map and picking order as a camera frame's, all in the cloud's own frame; the map's
// rays and the approach side come from the cloud's origin.
OneResult analyzeUnorganized(const AnalyzeArgs& a, const std::string& input, const std::optional<Pose>& T_base_camera,
                             bool keep_cloud, std::ostream& log) {
  if (!a.detections.empty() || !a.intrinsics.empty())
    throw Error(input + ": an unorganized cloud has no image, so --detections and --intrinsics do not apply");
  const OrganizedCloud row = io::readPcd(input, inputLimits());
  cloud3d::FindApplesOptions fo;
  fo.min_radius_m = a.min_radius;
  fo.max_radius_m = a.max_radius;
  const cloud3d::FindApplesResult found = cloud3d::findApples(cloud3d::toPointCloud(row), fo);
  std::vector<Fruit> fruits = found.fruits;
  const PipelineConfig config = sharedSettings(a);
  const HarvestOptions ho = config.harvestOptions(sensorPreset("realsense-d415").noise);
  OneResult r{io::FrameResult{}, map::ObstacleMap(ho.map), std::nullopt};
  std::vector<Sphere> spheres;
  for (const auto& f : fruits) spheres.push_back({*f.center_m, f.radius_m});
  r.map.insertPlain(row, Pose::Identity(), spheres);
  const HarvestPlan hp = planOnMap(fruits, r.map, Eigen::Vector3d::Zero(), ho);
  addBaseFrame(fruits, T_base_camera);
  r.fr = io::frameResult(input, Intrinsics{}, std::move(fruits), hp.clusters, hp.plan.order);
  log << input << ": unorganized cloud, " << r.fr.fruits.size() << " apples located in 3D, " << r.fr.clusters.size()
      << " picking clusters (" << found.summary() << ")\n";
  if (keep_cloud) r.cloud = row;
  return r;
}

// Which camera a frame is from, as far as the box alignment goes: its image grid, intrinsics and
// depth sensor.
std::string cameraKey(const Frame& f) {
  const Intrinsics& K = f.intrinsics;
  char buf[160];
  std::snprintf(buf, sizeof buf, "%dx%d fx %.3f fy %.3f cx %.3f cy %.3f", K.width, K.height, K.fx, K.fy, K.cx, K.cy);
  return std::string(buf) + (f.sensor.empty() ? "" : " " + f.sensor);
}

// A batch's box alignment (--align-warmup N): the colour-to-depth offset and box sizes
// (box_alignment.hpp) learnt over the first N inputs of the whole sorted batch, each frame
// starting from the last one's, as Pipeline carries it; every input of that camera then starts
// from it. One frame's estimate comes from its own fits, which lean towards misplaced boxes
// (on issue 12's simulated frames it read no offset at all in half of them); carried over
// frames the estimates compose towards the camera's. Learnt before any shard or job splits the
// inputs, so results do not depend on either.
struct WarmAlignment {
  int frames = 0;      // inputs it was learnt over (0: none; every input starts unaligned)
  std::string camera;  // cameraKey of those inputs
  BoxAlignment alignment;
  const BoxAlignment* startFor(const Frame& f) const {
    return frames > 0 && cameraKey(f) == camera ? &alignment : nullptr;
  }
};

// An input read, its boxes detected (or --detections read) and localized: the boxes aligned
// from the batch's alignment where it holds for this input's camera, else from none.
struct LocalizedInput {
  Frame frame;
  std::vector<Detection2D> dets;
  std::string det_source, model_from;
  DepthNoise noise;
  std::vector<Fruit> fruits;
  BoxAlignment alignment;  // what the last pass aligned the boxes by
  bool warm = false;       // started from the batch's alignment
};

LocalizedInput localizeInput(const AnalyzeArgs& a, const std::string& input, const detect::Detector* detector,
                             const WarmAlignment& warm, std::ostream& log) {
  LocalizedInput in;
  Frame& f = in.frame;
  f = io::readFrameInput(input, a.intrinsics, inputLimits());
  for (const auto& w : cloud::depthWarnings(*f.cloud, f.depth.empty() ? f.source : f.source + "/depth.png"))
    log << "warning: " << w << "\n";
  in.det_source = a.detections;
  if (!a.detections.empty()) {
    in.dets = io::readDetectionsJson(a.detections, inputLimits());
  } else {
    if (!detector) throw Error("analyze: no detector");  // the callers make one unless --detections
    in.dets = detector->detect(f.color, f.depth.empty() ? nullptr : &f.depth, &f.intrinsics);
    for (size_t i = 0; i < in.dets.size(); ++i) in.dets[i].id = "a" + std::to_string(i);
    in.det_source = detector->name();
  }
  const PipelineConfig config = sharedSettings(a);
  in.noise = depthModel(a, f, in.model_from);
  LocalizeOptions lo = config.localizeOptions(in.noise);
  if (const BoxAlignment* start = warm.startFor(f)) lo.box_alignment = *start, in.warm = true;
  in.fruits = localizeFruits(*f.cloud, f.intrinsics, in.dets, lo, &in.alignment);
  return in;
}

// The warm-up: the first a.align_warmup inputs of the whole batch that are camera frames of the
// first one's camera, in order, each from the last one's alignment. An input that cannot be
// read or analysed is passed over here (the batch reports it).
WarmAlignment warmUpAlignment(const AnalyzeArgs& a, const std::vector<std::string>& inputs,
                              const detect::Detector* detector) {
  WarmAlignment carried;
  if (a.align_warmup <= 0 || inputs.size() < 2) return carried;
  for (const std::string& input : inputs) {
    if (carried.frames >= a.align_warmup) break;
    try {
      if (!io::isInputDirectory(input) && !io::isOrganizedPcd(input, inputLimits())) continue;
      std::ostringstream ignored;
      const LocalizedInput in = localizeInput(a, input, detector, carried, ignored);
      if (carried.frames > 0 && !in.warm) continue;  // another camera
      carried.camera = cameraKey(in.frame);
      carried.alignment = in.alignment;
      ++carried.frames;
    } catch (const std::exception&) {
    }
  }
  return carried;
}

OneResult analyzeOne(const AnalyzeArgs& a, const std::string& input, const std::optional<Pose>& T_base_camera,
                     const detect::Detector* detector, const WarmAlignment& warm, bool table, bool keep_cloud,
                     std::ostream& log) {
  if (!io::isInputDirectory(input) && !io::isOrganizedPcd(input, inputLimits()))
    return analyzeUnorganized(a, input, T_base_camera, keep_cloud, log);
  LocalizedInput in = localizeInput(a, input, detector, warm, log);
  Frame& f = in.frame;
  const std::vector<Detection2D>& dets = in.dets;
  const std::string& det_source = in.det_source;
  const std::string& model_from = in.model_from;
  std::vector<Fruit> fruits = std::move(in.fruits);
  const PipelineConfig config = sharedSettings(a);
  const HarvestOptions ho = config.harvestOptions(in.noise);
  OneResult r;
  const HarvestPlan hp = planHarvest(*f.cloud, f.intrinsics, fruits, ho, &r.map);
  addBaseFrame(fruits, T_base_camera);
  r.fr = io::frameResult(f.source, f.intrinsics, std::move(fruits), hp.clusters, hp.plan.order);
  if (const std::string png = annotatedPath(a, input); !png.empty()) {
    io::writeColorImage(png, report::annotateFrame(f.color, r.fr));
    r.fr.annotated_png = png;
  }
  if (table) {
    logTable(r.fr, f, dets.size(), det_source, model_from, hp, ho, log);
  } else {
    int ok = 0;
    for (const auto& fruit : r.fr.fruits) ok += fruit.status == FruitStatus::ok;
    log << f.source << ": " << dets.size() << " detections, " << ok << " apples located, " << r.fr.clusters.size()
        << " picking clusters\n";
  }
  if (keep_cloud) r.cloud = std::move(f.cloud);
  return r;
}

// Today's one-input command: the full table, the map, and any output asked for.
int analyzeSingle(const AnalyzeArgs& a, const std::optional<Pose>& T_base_camera) {
  const auto detector = a.detections.empty() ? makeDetectorFromFlags(a.det) : nullptr;
  OneResult r = analyzeOne(a, a.inputs[0], T_base_camera, detector.get(), WarmAlignment{}, true, !a.outputs.ply.empty(),
                           std::cout);
  if (!a.map_out.empty()) io::writeObstacleMap(a.map_out, r.map);
  writeBatchOutputs(a.outputs, {r.fr}, {}, r.cloud ? &*r.cloud : nullptr, std::cout);
  if (!a.outputs.out.empty()) std::cout << "results: " << a.outputs.out << "\n";
  return 0;
}

// "[#######-------]  12/20  3.1 frames/s  ETA 3 s" on stderr, redrawn in place.
void drawProgress(size_t k, size_t n, double seconds) {
  constexpr int kWidth = 28;
  const int filled = static_cast<int>(kWidth * k / std::max<size_t>(n, 1));
  const double rate = k / std::max(seconds, 1e-9);
  std::fprintf(stderr, "\r[%s%s] %zu/%zu  %.1f frames/s  ETA %.0f s   ",
               std::string(static_cast<size_t>(filled), '#').c_str(),
               std::string(static_cast<size_t>(kWidth - filled), '-').c_str(), k, n, rate,
               static_cast<double>(n - k) / std::max(rate, 1e-9));
  std::fflush(stderr);
}

// Every input on --jobs workers (each with its own detector: a network is not shared between
// threads). A failed input becomes an error entry naming it; the others go on. Each finished
// frame goes to the sink in input order (a reorder buffer holds those that finish before an
// earlier one), so the outputs do not depend on the number of jobs and memory holds only the
// frames in flight. Returns the number of failed inputs; seconds: the batch's own time
// (detectors made, every input analysed), for the rate it reports.
size_t analyzeBatch(const AnalyzeArgs& a, const std::vector<std::string>& all_inputs,
                    const std::optional<Pose>& T_base_camera, BatchSink& sink, double& seconds) {
  const size_t n = a.inputs.size();
  // The jobs are the parallelism: each detector runs single-threaded, so that OpenCV's pool
  // does not put more threads than cores on the machine.
  if (a.jobs > 1) cv::setNumThreads(1);
  std::atomic<size_t> next{0};
  std::mutex commit_mutex;  // guards everything below it
  std::map<size_t, std::pair<io::FrameResult, std::string>> pending;
  size_t committed = 0, failed = 0;
  std::exception_ptr sink_error;  // an output that cannot be written stops the batch
  const bool progress = !a.quiet && isatty(fileno(stderr));
  const auto t0 = std::chrono::steady_clock::now();
  auto commit = [&](size_t i, io::FrameResult fr, std::string line) {
    const std::lock_guard<std::mutex> lock(commit_mutex);
    if (sink_error) return;
    pending.emplace(i, std::make_pair(std::move(fr), std::move(line)));
    try {
      for (auto it = pending.begin(); it != pending.end() && it->first == committed;
           it = pending.erase(it), ++committed) {
        failed += !it->second.first.error.empty();
        sink.add(it->second.first);
        if (!a.quiet) {
          if (progress) std::fprintf(stderr, "\r\033[K");
          std::cout << it->second.second << std::flush;
        }
      }
    } catch (...) {
      sink_error = std::current_exception();
      next = n;  // the workers stop
      return;
    }
    if (progress)
      drawProgress(committed, n, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  };
  // The first detector is made here: a detector that cannot be built (a bad --model) is the
  // command's error, not every input's.
  const int jobs = std::max(1, std::min<int>(a.jobs, static_cast<int>(n)));
  std::vector<std::unique_ptr<detect::Detector>> detectors(static_cast<size_t>(jobs));
  if (a.detections.empty() && n > 0) detectors[0] = makeDetectorFromFlags(a.det);
  const WarmAlignment warm = n > 0 ? warmUpAlignment(a, all_inputs, detectors[0].get()) : WarmAlignment{};
  if (warm.frames > 0 && !a.quiet) {
    const BoxAlignment& w = warm.alignment;
    std::ostringstream line;
    line << "box alignment over the first " << (warm.frames > 1 ? std::to_string(warm.frames) + " inputs" : "input")
         << " (" << warm.camera << "): ";
    if (w.offset_px.isZero() && w.width_ratio == 1 && w.height_ratio == 1)
      line << "none found (too few fits their boxes did not cut short); each input aligns its own boxes\n";
    else
      line << "offset " << std::fixed << std::setprecision(1) << w.offset_px.x() << " " << w.offset_px.y()
           << " px, box size / fruit " << std::setprecision(3) << w.width_ratio << " x " << w.height_ratio
           << "; each input of that camera starts from it\n";
    std::cout << line.str();
  }
  auto worker = [&](int j) {
    std::unique_ptr<detect::Detector>& detector = detectors[static_cast<size_t>(j)];
    for (size_t i = next++; i < n; i = next++) {
      std::ostringstream log;
      io::FrameResult fr;
      try {
        if (!detector && a.detections.empty()) detector = makeDetectorFromFlags(a.det);
        fr = analyzeOne(a, a.inputs[i], T_base_camera, detector.get(), warm, false, false, log).fr;
      } catch (const std::exception& e) {
        fr = io::FrameResult{};
        fr.source = a.inputs[i];
        fr.error = e.what();
        log << a.inputs[i] << ": ERROR " << e.what() << "\n";
      }
      commit(i, std::move(fr), log.str());
    }
  };
  std::vector<std::thread> pool;
  for (int j = 0; j < jobs; ++j) pool.emplace_back(worker, j);
  for (auto& t : pool) t.join();
  seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (progress) std::fprintf(stderr, "\n");
  if (sink_error) std::rethrow_exception(sink_error);
  return failed;
}

// Checks what can be checked before any work (so a typo costs no hours of analysis), then runs
// the one-input command or the batch.
int runAnalyze(AnalyzeArgs& a) {
  std::vector<std::string> named = a.inputs;
  if (!a.list.empty()) {
    const std::vector<std::string> listed = io::readInputList(a.list);
    named.insert(named.end(), listed.begin(), listed.end());
  }
  if (named.empty()) throw Error("analyze: give an input (frame directory or .pcd), or --list FILE");
  const io::BatchInputs expanded = io::expandBatchInputs(named);
  for (const auto& note : expanded.notes) std::cerr << "pomona: note: " << note << "\n";
  const bool single = named.size() == 1 && a.list.empty() && a.shard.empty() && expanded.inputs.size() == 1 &&
                      expanded.inputs[0] == named[0];
  io::ShardInfo shard_info;
  a.inputs = expanded.inputs;
  const std::vector<std::string> all_inputs = a.inputs;  // the warm-up's, whatever the shard
  if (!a.shard.empty()) {
    const io::Shard shard = io::parseShard(a.shard);
    shard_info = {shard.index, shard.count, a.inputs.size()};
    a.inputs = io::shardInputs(a.inputs, shard);
  }
  if (!single && !a.detections.empty())
    throw Error("--detections applies to one input (it holds one frame's boxes); " + std::to_string(a.inputs.size()) +
                " inputs given");
  if (!single && !a.map_out.empty())
    throw Error("--map-out applies to one input (each frame's map is in its camera frame)");
  std::vector<io::NamedPath> outputs = batchOutputPaths(a.outputs);
  outputs.push_back({a.map_out, "--map-out"});
  io::checkOutputPaths(inputsOf(a), outputs);
  reportOptions(a.outputs);  // --size-classes and --histogram-bin checked before the work
  if (!a.images.empty()) {
    std::error_code ec;
    if (std::filesystem::exists(a.images, ec) && !std::filesystem::is_directory(a.images, ec))
      throw Error("--images " + a.images + ": exists and is not a directory");
    std::filesystem::create_directories(a.images, ec);
    if (ec) throw Error("--images " + a.images + ": cannot create the directory (" + ec.message() + ")");
    std::set<std::string> names;
    for (const auto& input : a.inputs)
      if (!names.insert(report::annotatedImageName(input)).second)
        throw Error("--images: two inputs map to one image name (" + report::annotatedImageName(input) +
                    "); rename one");
  }
  if (!a.gripper_pose.empty() && a.hand_eye.empty())
    throw Error("--gripper-pose needs --hand-eye FILE (the pose maps the camera into the base frame through it)");
  if (!(a.min_radius > 0 && a.min_radius < a.max_radius && a.max_radius < 1))
    throw Error("--min-radius and --max-radius: need 0 < min < max < 1 (metres)");
  if (!(a.map_resolution >= 0.001 && a.map_resolution <= 0.5))
    throw Error("--map-resolution: must be in [0.001, 0.5] metres");
  if (!(a.gripper_radius > 0 && a.gripper_radius < 1)) throw Error("--gripper-radius: must be in (0, 1) metres");
  std::optional<Pose> T_base_camera;
  if (!a.hand_eye.empty()) {
    const std::optional<Pose> T_base_gripper =
        a.gripper_pose.empty() ? std::nullopt
                               : std::optional<Pose>(poseFromXyzQuaternion(a.gripper_pose, "--gripper-pose",
                                                                           inputLimits().max_pose_translation_m));
    const io::HandEyeFile he = io::readHandEyeYaml(a.hand_eye);
    T_base_camera = cameraInBase(he.mode, he.T, T_base_gripper, a.hand_eye,
                                 "--gripper-pose (T_base_gripper, tx ty tz qx qy qz qw)");
  }
  if (single) return analyzeSingle(a, T_base_camera);
  double seconds = 0;
  BatchSink sink(a.outputs);
  const size_t failed = analyzeBatch(a, all_inputs, T_base_camera, sink, seconds);
  sink.finish(shard_info, std::cout);
  const size_t n = a.inputs.size();
  std::cout << n << " inputs";
  if (shard_info.index > 0)
    std::cout << " (shard " << shard_info.index << "/" << shard_info.count << " of " << shard_info.inputs_total << ")";
  std::cout << ", " << n - failed << " analysed, " << failed << " failed in " << std::fixed << std::setprecision(2)
            << seconds << " s (" << std::setprecision(1) << static_cast<double>(n) / std::max(seconds, 1e-9)
            << " frames/s on " << a.jobs << " job" << (a.jobs > 1 ? "s" : "") << ")";
  if (!a.outputs.out.empty()) std::cout << "; results: " << a.outputs.out;
  if (!a.outputs.csv.empty()) std::cout << "; fruits: " << a.outputs.csv;
  std::cout << "\n";
  return failed ? 1 : 0;
}

}  // namespace

void addAnalyze(CLI::App& app, Runner& run) {
  auto a = std::make_shared<AnalyzeArgs>();
  CLI::App* cmd =
      app.add_subcommand("analyze", "Locate and size every detected apple in frame directories or organized PCDs");
  cmd->add_option("inputs", a->inputs,
                  "RGB-D frame directories, organized .pcd files, directories of them, or quoted globs (one keeps the "
                  "full report)");
  cmd->add_option("--list", a->list, "A file of inputs, one per line (blank lines and # comments skipped)");
  addBatchOutputOptions(cmd, a->outputs);
  cmd->add_option("--images", a->images, "Directory for an annotated PNG per frame (created when missing)");
  cmd->add_option("--shard", a->shard,
                  "Analyse shard K of N of the sorted inputs (K/N); merge with `pomona report merge`");
  cmd->add_option("--jobs", a->jobs, "Inputs analysed in parallel")->capture_default_str()->check(CLI::Range(1, 256));
  cmd->add_flag("--quiet", a->quiet, "No per-input lines and no progress (the summary line stays)");
  cmd->add_option("--detections", a->detections, "Detections JSON (box_xyxy_px per apple); default: run --detector");
  cmd->add_option("--intrinsics", a->intrinsics, "Intrinsics YAML for a PCD input (default: recovered from the grid)");
  cmd->add_option("--min-radius", a->min_radius, "Smallest plausible apple radius, metres")->capture_default_str();
  cmd->add_option("--max-radius", a->max_radius, "Largest plausible apple radius, metres")->capture_default_str();
  cmd->add_option(
      "--sensor", a->sensor,
      "Depth sensor preset for the noise model (" + sensorPresetNames() +
          "); default: the input's own (intrinsics.yaml 'sensor', a PCD '# sensor:' comment), else realsense-d415");
  cmd->add_option("--depth-noise", a->depth_noise,
                  "Depth noise sigma(z) = A + B z^2 (metres): A B, instead of a sensor preset")
      ->expected(2);
  cmd->add_flag("--no-noise-estimate", a->no_noise_estimate,
                "Use the noise model as given (default: tightened by the noise measured in the frame)");
  cmd->add_flag("--real-frame-defences,!--no-real-frame-defences", a->real_frame_defences,
                "Issue 12's fit defences against real-frame artefacts (no-depth bands, box outline, box seeds), "
                "on by default; --no-real-frame-defences gives the plain fit (docs/benchmarks.md)");
  cmd->add_flag("--box-radius,!--no-box-radius", a->box_radius,
                "Combine each fit's radius with the box's angular size where the fruit's outline touches both box "
                "sides of an axis (on by default, with the defences); --no-box-radius: the depth's radius alone");
  cmd->add_flag("--size-prior,!--no-size-prior", a->size_prior,
                "Combine each fit's radius with the mean and spread of the frame's other fruit whose box read their "
                "size (on by default, with --box-radius); --no-size-prior: each fruit's own readings alone");
  cmd->add_flag("--spheroid", a->spheroid,
                "Fit each apple as a spheroid about the camera's up axis where its points show one: the equatorial "
                "diameter and polar_ratio (opt-in; docs/benchmarks.md)");
  cmd->add_option("--flattening-rms", a->flattening_rms,
                  "How far the fruit may be from a sphere: the rms of 1 - polar / equatorial radius, which the "
                  "sigmas allow for (default 0.087: apples 0.85-1 as tall as wide; 0: spheres)")
      ->check(CLI::Range(0.0, 0.5));
  cmd->add_option(
         "--align-warmup", a->align_warmup,
         "Several inputs: learn the box alignment (colour-to-depth offset, box sizes) over the first N of "
         "them, frame to frame, and start every input of that camera from it (8 is a good N; it runs before the "
         "jobs split the batch); 0 = each input on its own")
      ->capture_default_str()
      ->check(CLI::Range(0, 1000));
  cmd->add_option("--map-resolution", a->map_resolution, "Obstacle octree voxel edge, metres")->capture_default_str();
  cmd->add_option("--gripper-radius", a->gripper_radius, "Approach corridor radius, metres")->capture_default_str();
  cmd->add_option("--map-out", a->map_out, "Write the obstacle octree (.ot)");
  cmd->add_option("--hand-eye", a->hand_eye, "Hand-eye result YAML: fruits also in the arm base frame (center_base_m)");
  cmd->add_option("--gripper-pose", a->gripper_pose, "T_base_gripper at capture, tx ty tz qx qy qz qw (eye-in-hand)")
      ->expected(7);
  addDetectorOptions(cmd, a->det);
  cmd->callback([a, &run] { run = [a] { return runAnalyze(*a); }; });
}

}  // namespace pomona::app
