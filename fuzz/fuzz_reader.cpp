// libFuzzer targets for the file readers: this file is built once per reader, with
// POMONA_FUZZ_READER naming which one (fuzz/CMakeLists.txt). Throwing pomona::Error is the
// contract for bad input; any other exception, a crash, a hang, a leak or a sanitizer report
// is a finding.
#include <cstdint>
#include <cstring>

#include "fuzz_util.hpp"
#include "pomona/calib/board.hpp"
#include "pomona/cloud/organized_cloud.hpp"
#include "pomona/error.hpp"
#include "pomona/io/arm_io.hpp"
#include "pomona/io/board_yaml.hpp"
#include "pomona/io/calib_io.hpp"
#include "pomona/io/json.hpp"
#include "pomona/io/pcd.hpp"
#include "pomona/io/pipeline_config_yaml.hpp"
#include "pomona/io/rgbd_frame.hpp"

using namespace pomona;

namespace {

// Small limits keep every execution fast; what the limits themselves guard is tested elsewhere.
io::InputLimits fuzzLimits() {
  io::InputLimits l;
  l.max_image_pixels = 1 << 20;
  l.max_cloud_points = 1 << 20;
  return l;
}

void readOne(const char* reader, const std::uint8_t* data, size_t size) {
  const io::InputLimits limits = fuzzLimits();
  if (!std::strcmp(reader, "pcd")) {
    io::readPcd(fuzz::writeInput("in.pcd", data, size), limits);
  } else if (!std::strcmp(reader, "frame_dir")) {
    // intrinsics.yaml, color.png, depth.png packed in one input (fuzz_util.hpp)
    const auto parts = fuzz::splitParts(data, size, 3);
    fuzz::writeText("intrinsics.yaml", parts[0]);
    fuzz::writeText("color.png", parts[1]);
    fuzz::writeText("depth.png", parts[2]);
    Frame f = io::readFrameDir(fuzz::scratchDir(), limits);
    cloud::depthWarnings(cloud::ensureCloud(f), f.source);
  } else if (!std::strcmp(reader, "detections_json")) {
    io::readDetectionsJson(fuzz::writeInput("d.json", data, size), limits);
  } else if (!std::strcmp(reader, "results_json")) {
    io::readResultsJson(fuzz::writeInput("r.json", data, size));
  } else if (!std::strcmp(reader, "poses_csv")) {
    io::readPosesCsv(fuzz::writeInput("poses.csv", data, size), limits);
  } else if (!std::strcmp(reader, "board_yaml")) {
    io::readBoardYaml(fuzz::writeInput("board.yaml", data, size), limits);
  } else if (!std::strcmp(reader, "handeye_yaml")) {
    io::readHandEyeYaml(fuzz::writeInput("handeye.yaml", data, size));
  } else if (!std::strcmp(reader, "pipeline_config")) {
    const PipelineConfig c = io::readPipelineConfig(fuzz::writeInput("config.yaml", data, size));
    io::pipelineConfigYaml(c);
  } else if (!std::strcmp(reader, "arm_pairs")) {
    io::readAxisPairsCsv(fuzz::writeInput("pairs.csv", data, size));
  } else if (!std::strcmp(reader, "arm_yaml")) {
    io::readCartesianArmYaml(fuzz::writeInput("arm.yaml", data, size)).toSteps(Eigen::Vector3d(0.3, 0.0, 0.3));
  } else {
    __builtin_trap();  // an unknown reader name is a build mistake
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, size_t size) {
  try {
    readOne(POMONA_FUZZ_READER, data, size);
  } catch (const Error&) {
  }
  return 0;
}
