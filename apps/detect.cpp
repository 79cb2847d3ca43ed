// pomona detect: apples in one image or every image of a directory -> detections JSON.
#include <algorithm>
#include <filesystem>
#include <iostream>

#include "commands.hpp"
#include "detector_args.hpp"
#include "pomona/error.hpp"
#include "pomona/io/json.hpp"
#include "pomona/io/rgbd_frame.hpp"

namespace pomona::app {

std::vector<std::string> listImages(const std::string& dir) {
  namespace fs = std::filesystem;
  if (!io::isInputDirectory(dir)) throw Error(dir + ": not a directory (expected a directory of images)");
  std::vector<std::string> files;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    std::string ext = it->path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
    std::error_code ec_file;
    if (it->is_regular_file(ec_file) && (ext == ".jpg" || ext == ".jpeg" || ext == ".png" || ext == ".bmp"))
      files.push_back(it->path().string());
  }
  if (ec) throw Error(dir + ": cannot list the directory (" + ec.message() + ")");
  std::sort(files.begin(), files.end());
  return files;
}

std::vector<io::NamedPath> imageInputs(const std::vector<std::string>& files) {
  std::vector<io::NamedPath> in;
  for (const auto& f : files) in.push_back({f, "input image"});
  return in;
}

void addDetect(CLI::App& app, Runner& run) {
  struct Args {
    std::string input, out;
    DetectorArgs det;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand("detect", "Detect apples in an image or a directory of images");
  cmd->add_option("input", a->input, "Image file, or a directory of .jpg/.png images")->required();
  cmd->add_option("--out", a->out, "Detections JSON to write (default: print a summary only)");
  addDetectorOptions(cmd, a->det);
  cmd->callback([a, &run] {
    run = [a] {
      namespace fs = std::filesystem;
      const bool dir = io::isInputDirectory(a->input);
      std::error_code ec;
      if (!dir && !fs::exists(a->input, ec)) throw Error(a->input + ": no such image or directory");
      const std::vector<std::string> files = dir ? listImages(a->input) : std::vector<std::string>{a->input};
      if (files.empty()) throw Error(a->input + ": no .jpg/.jpeg/.png/.bmp images in the directory");
      io::checkOutputPaths(imageInputs(files), {{a->out, "--out"}});
      const auto detector = makeDetectorFromFlags(a->det);
      std::vector<io::ImageDetections> all;
      size_t total = 0;
      for (const auto& f : files) {
        io::ImageDetections im;
        im.file = fs::path(f).filename().string();
        im.detections = detector->detect(io::readColorImage(f, inputLimits()));
        for (size_t i = 0; i < im.detections.size(); ++i) im.detections[i].id = "a" + std::to_string(i);
        total += im.detections.size();
        std::cout << im.file << ": " << im.detections.size() << " apples\n";
        all.push_back(std::move(im));
      }
      if (!a->out.empty()) {
        if (dir) io::writeDetectionsJson(a->out, all);
        else io::writeDetectionsJson(a->out, all.front().detections);
        std::cout << total << " detections in " << files.size() << " image(s) (" << detector->name() << "): " << a->out << "\n";
      }
      return 0;
    };
  });
}

}  // namespace pomona::app
