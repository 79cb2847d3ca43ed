// pomona analyze: lift and fit every detected apple in an RGB-D frame directory or an
// organized PCD, and write the results JSON (docs/formats.md).
#include <cmath>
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
  std::string input, detections, out, intrinsics;
  double min_radius = 0.025, max_radius = 0.065;
  double map_resolution = 0.01, gripper_radius = 0.03;
  std::vector<double> depth_noise;  // sigma0_m per_m2
  std::string sensor;
  bool no_noise_estimate = false;
  std::string map_out, hand_eye;
  std::vector<double> gripper_pose;  // tx ty tz qx qy qz qw: T_base_gripper for eye-in-hand
  DetectorArgs det;
};

// What this run reads, so that no output can replace it.
std::vector<io::NamedPath> inputsOf(const AnalyzeArgs& a) {
  std::vector<io::NamedPath> in = io::frameInputFiles(a.input);
  in.push_back({a.detections, "--detections file"});
  in.push_back({a.intrinsics, "--intrinsics file"});
  in.push_back({a.hand_eye, "--hand-eye file"});
  return in;
}

}  // namespace

void addAnalyze(CLI::App& app, Runner& run) {
  auto a = std::make_shared<AnalyzeArgs>();
  CLI::App* cmd = app.add_subcommand("analyze", "Locate and size every detected apple in a frame directory or organized PCD");
  cmd->add_option("input", a->input, "RGB-D frame directory or organized .pcd")->required();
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
      io::checkOutputPaths(inputsOf(*a), {{a->out, "--out"}, {a->map_out, "--map-out"}});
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
      Frame f = io::readFrameInput(a->input, a->intrinsics, inputLimits());
      for (const auto& w : cloud::depthWarnings(*f.cloud, f.depth.empty() ? f.source : f.source + "/depth.png"))
        std::cerr << "warning: " << w << "\n";
      std::vector<Detection2D> dets;
      std::string det_source = a->detections;
      if (!a->detections.empty()) {
        dets = io::readDetectionsJson(a->detections, inputLimits());
      } else {
        const auto detector = makeDetectorFromFlags(a->det);
        dets = detector->detect(f.color, f.depth.empty() ? nullptr : &f.depth, &f.intrinsics);
        for (size_t i = 0; i < dets.size(); ++i) dets[i].id = "a" + std::to_string(i);
        det_source = detector->name();
      }
      // The settings every stage shares, once (PipelineConfig fills each stage's options).
      PipelineConfig config;
      config.radius = {a->min_radius, a->max_radius};
      config.map_resolution_m = a->map_resolution;
      config.gripper_radius_m = a->gripper_radius;
      LocalizeOptions o;
      // The depth model: --depth-noise, else --sensor, else what the input says, else the
      // D415 default; then tightened by the noise measured in this frame (never widened).
      std::string model_from;
      if (!a->depth_noise.empty()) {
        if (!a->sensor.empty()) throw Error("--depth-noise and --sensor both set the noise model: give one");
        o.fit.depth_noise = {a->depth_noise[0], 0.0, a->depth_noise[1]};
        std::string why;
        if (!o.fit.depth_noise.IsValid(&why)) throw Error("--depth-noise: " + why);
        model_from = "--depth-noise";
      } else {
        const std::string name = !a->sensor.empty() ? a->sensor : (!f.sensor.empty() ? f.sensor : "realsense-d415");
        o.fit.depth_noise = sensorPreset(name).noise;
        model_from = name + (!a->sensor.empty() ? " (--sensor)" : (!f.sensor.empty() ? " (named by the input)" : " (default; pass --sensor)"));
      }
      if (!a->no_noise_estimate) {
        const cloud::NoiseEstimate est = cloud::estimateDepthNoise(*f.cloud, o.fit.depth_noise);
        o.fit.depth_noise = est.noise;
        model_from += "; " + est.summary();
      }
      o = config.localizeOptions(o.fit.depth_noise);
      std::vector<Fruit> fruits = localizeFruits(*f.cloud, f.intrinsics, dets, o);
      std::optional<Pose> T_base_camera;
      if (!a->hand_eye.empty()) {
        const io::HandEyeFile he = io::readHandEyeYaml(a->hand_eye);
        if (he.mode == calib::HandEyeMode::eye_in_hand && !T_base_gripper)
          throw Error(a->hand_eye + " is eye-in-hand: --gripper-pose tx ty tz qx qy qz qw (T_base_gripper) is required");
        if (he.mode == calib::HandEyeMode::eye_to_hand && T_base_gripper)
          throw Error(a->hand_eye + " is eye-to-hand (a fixed camera): --gripper-pose does not apply");
        T_base_camera = cameraInBase(he.mode, he.T, T_base_gripper, a->hand_eye);
        for (auto& fruit : fruits)
          if (fruit.center_m) fruit.center_base_m = *T_base_camera * *fruit.center_m;
      }
      const HarvestOptions ho = config.harvestOptions(o.fit.depth_noise);
      map::ObstacleMap obstacle_map;
      const HarvestPlan hp = planHarvest(*f.cloud, f.intrinsics, fruits, ho, &obstacle_map);
      if (T_base_camera)
        for (auto& fruit : fruits)
          if (fruit.approach_dir_m) fruit.approach_dir_base = T_base_camera->linear() * *fruit.approach_dir_m;
      const io::FrameResult fr = io::frameResult(f.source, f.intrinsics, std::move(fruits), hp.clusters, hp.plan.order);
      if (!a->map_out.empty()) obstacle_map.save(a->map_out);
      if (!a->out.empty()) io::writeResultsJson(a->out, {fr});

      int ok = 0;
      for (const auto& fruit : fr.fruits) ok += fruit.status == "ok";
      std::cout << f.source << ": " << f.intrinsics.width << "x" << f.intrinsics.height << ", " << dets.size()
                << " detections (" << det_source << "), " << ok << " apples located\n";
      std::cout << "  depth model: " << model_from << "\n";
      std::cout << "  " << fr.clusters.size() << " picking clusters, " << hp.plan.order.size() << " fruits planned ("
                << hp.plan.method << ", path " << std::fixed << std::setprecision(2) << hp.plan.path_length_m << " m, "
                << std::setprecision(1) << hp.plan.time_s << " s at " << ho.plan.speed_m_s * 1000 << " mm/s), "
                << hp.plan.skipped.size() << " skipped\n";
      for (const auto& s : hp.plan.skipped) std::cout << "  skipped " << s.id << ": " << s.reason << "\n";
      std::cout << "  id        status                 x_m     y_m     z_m    diam_mm  sigma_mm  visible  cluster  pick  clear  blocked_by\n";
      for (const auto& fruit : fr.fruits) {
        std::cout << "  " << std::left << std::setw(9) << fruit.id << " " << std::setw(20) << fruit.status << std::right;
        if (fruit.center_m) {
          const Eigen::Vector3d& c = *fruit.center_m;
          std::cout << std::fixed << std::setprecision(3) << std::setw(8) << c.x() << std::setw(8) << c.y()
                    << std::setw(8) << c.z() << std::setprecision(1) << std::setw(9) << 2000 * fruit.radius_m
                    << std::setw(9) << 1000 * fruit.center_sigma_m.norm() << std::setprecision(2) << std::setw(9)
                    << fruit.visible_fraction << std::setw(9) << fruit.cluster << std::setw(6) << fruit.pick_rank
                    << std::setw(7) << (fruit.approach_clear ? (*fruit.approach_clear ? "yes" : "no") : "-") << "  "
                    << (fruit.blocked_by.empty() ? "-" : fruit.blocked_by);
        }
        std::cout << "\n";
      }
      if (!a->out.empty()) std::cout << "results: " << a->out << "\n";
      return 0;
    };
  });
}

}  // namespace pomona::app
