#include "pomona/io/frame_input.hpp"

#include "pomona/cloud/organized_cloud.hpp"
#include "pomona/error.hpp"
#include "pomona/io/pcd.hpp"
#include "pomona/io/rgbd_frame.hpp"

namespace pomona::io {

Frame readFrameInput(const std::string& path, const std::string& intrinsics_path, const InputLimits& limits) {
  Frame f;
  if (isInputDirectory(path)) {
    if (!intrinsics_path.empty())
      throw Error(intrinsics_path + ": intrinsics apply to a PCD input only (the frame directory " + path +
                  " has its own intrinsics.yaml)");
    f = readFrameDir(path, limits);
    cloud::ensureCloud(f);
    return f;
  }
  f.source = path;
  f.cloud = readOrganizedPcd(path, limits);
  f.sensor = readPcdSensor(path);
  if (!intrinsics_path.empty()) {
    f.intrinsics = readIntrinsicsYaml(intrinsics_path).intrinsics;
    if (f.intrinsics.width != f.cloud->width || f.intrinsics.height != f.cloud->height)
      throw Error(intrinsics_path + ": intrinsics are " + std::to_string(f.intrinsics.width) + "x" +
                  std::to_string(f.intrinsics.height) + " but " + path + " is " + std::to_string(f.cloud->width) + "x" +
                  std::to_string(f.cloud->height));
  } else {
    const auto rec = cloud::recoverIntrinsics(*f.cloud);
    if (!rec.ok)
      throw Error(path + ": cannot recover intrinsics from the organized grid (" + rec.reason +
                  "); give an intrinsics file");
    f.intrinsics = rec.intrinsics;
  }
  f.color = cloud::colorFromCloud(*f.cloud);
  return f;
}

std::vector<NamedPath> frameInputFiles(const std::string& path) {
  if (isInputDirectory(path)) return frameDirInputs(path);
  return {{path, "input cloud"}};
}

}  // namespace pomona::io
