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
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(dir)) {
    std::string ext = e.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
    if (e.is_regular_file() && (ext == ".jpg" || ext == ".jpeg" || ext == ".png" || ext == ".bmp"))
      files.push_back(e.path().string());
  }
  std::sort(files.begin(), files.end());
  return files;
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
      if (!fs::exists(a->input)) throw Error(a->input + ": no such image or directory");
      const auto detector = makeDetector(a->det);
      const bool dir = fs::is_directory(a->input);
      const std::vector<std::string> files = dir ? listImages(a->input) : std::vector<std::string>{a->input};
      if (files.empty()) throw Error(a->input + ": no .jpg/.jpeg/.png/.bmp images in the directory");
      std::vector<io::ImageDetections> all;
      size_t total = 0;
      for (const auto& f : files) {
        io::ImageDetections im;
        im.file = fs::path(f).filename().string();
        im.detections = detector->detect(io::readColorImage(f));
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
