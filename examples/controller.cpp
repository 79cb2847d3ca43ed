// A robot controller's loop with Pomona: one Pipeline, frames in, the next target out.
//   pomona_controller_example [--config FILE.yaml] [--hand-eye FILE --gripper-pose tx ty tz qx qy qz qw] FRAME_DIR...
// Prints per frame the next target as "id x y z" in metres: the arm's base frame when a
// hand-eye result is given, else the camera frame ("none" when nothing is reachable).
// The picked fruit is marked so that the next frame offers the one after it.
#include <cstdio>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include <pomona/error.hpp>
#include <pomona/io/frame_input.hpp>
#include <pomona/io/pipeline_config_yaml.hpp>
#include <pomona/pipeline.hpp>
#include <pomona/pose.hpp>

namespace {

struct Args {
  std::string config, hand_eye;
  std::vector<double> gripper_pose;  // T_base_gripper, tx ty tz qx qy qz qw
  std::vector<std::string> frames;
};

Args parse(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string s = argv[i];
    auto value = [&](const char* flag) {
      if (i + 1 >= argc) throw pomona::Error(std::string(flag) + " needs a value");
      return std::string(argv[++i]);
    };
    if (s == "--config") {
      a.config = value("--config");
    } else if (s == "--hand-eye") {
      a.hand_eye = value("--hand-eye");
    } else if (s == "--gripper-pose") {
      for (int k = 0; k < 7; ++k) a.gripper_pose.push_back(std::stod(value("--gripper-pose (7 numbers)")));
    } else if (s.rfind("--", 0) == 0) {
      throw pomona::Error("unknown option " + s);
    } else {
      a.frames.push_back(s);
    }
  }
  if (a.frames.empty())
    throw pomona::Error("usage: pomona_controller_example [--config F] [--hand-eye F --gripper-pose ...] FRAME_DIR...");
  return a;
}

}  // namespace

int main(int argc, char** argv) try {
  const Args a = parse(argc, argv);
  pomona::PipelineConfig config =
      a.config.empty() ? pomona::PipelineConfig{} : pomona::io::readPipelineConfig(a.config);
  if (!a.hand_eye.empty()) config.hand_eye_file = a.hand_eye;
  pomona::Pipeline pipeline(config);
  std::optional<pomona::Pose> T_base_gripper;
  if (!a.gripper_pose.empty()) T_base_gripper = pomona::poseFromXyzQuaternion(a.gripper_pose, "--gripper-pose");

  for (const std::string& dir : a.frames) {
    const pomona::Frame frame = pomona::io::readFrameInput(dir);
    const pomona::Scene scene = pipeline.process(frame, T_base_gripper);
    if (scene.targets.empty()) {
      std::printf("%s: none\n", dir.c_str());
      continue;
    }
    const pomona::GripperTarget& next = scene.targets.front();
    const Eigen::Vector3d p = next.T_world_target.translation();
    std::printf("%s: %d %.4f %.4f %.4f\n", dir.c_str(), next.fruit_id, p.x(), p.y(), p.z());
    pipeline.markPicked(next.fruit_id);  // the arm picks it; a real controller waits for the gripper
  }
  return 0;
} catch (const std::exception& e) {
  std::cerr << "error: " << e.what() << "\n";
  return 2;
}
