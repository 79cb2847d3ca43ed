#include "pomona/io/frame_input.hpp"

#include <algorithm>
#include <cctype>
#include <filesystem>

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

std::vector<std::string> listImageFiles(const std::string& dir) {
  namespace fs = std::filesystem;
  if (!isInputDirectory(dir)) throw Error(dir + ": not a directory (expected a directory of images)");
  std::vector<std::string> files;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    std::string ext = it->path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    std::error_code ec_file;
    if (it->is_regular_file(ec_file) && (ext == ".jpg" || ext == ".jpeg" || ext == ".png" || ext == ".bmp"))
      files.push_back(it->path().string());
  }
  if (ec) throw Error(dir + ": cannot list the directory (" + ec.message() + ")");
  std::sort(files.begin(), files.end());
  return files;
}

std::vector<NamedPath> imageInputs(const std::vector<std::string>& files) {
  std::vector<NamedPath> in;
  for (const auto& f : files) in.push_back({f, "input image"});
  return in;
}

std::vector<NamedPath> frameInputFiles(const std::string& path) {
  if (isInputDirectory(path)) return frameDirInputs(path);
  return {{path, "input cloud"}};
}

}  // namespace pomona::io
