// pomona detect: apples in one image or every image of a directory -> detections JSON.
#include <algorithm>
#include <filesystem>
#include <iostream>

#include "commands.hpp"
#include "pomona/io/frame_input.hpp"
#include "detector_args.hpp"
#include "pomona/error.hpp"
#include "pomona/io/json.hpp"
#include "pomona/io/rgbd_frame.hpp"

namespace pomona::app {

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
      const std::vector<std::string> files = dir ? io::listImageFiles(a->input) : std::vector<std::string>{a->input};
      if (files.empty()) throw Error(a->input + ": no .jpg/.jpeg/.png/.bmp images in the directory");
      io::checkOutputPaths(io::imageInputs(files), {{a->out, "--out"}});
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
        if (dir)
          io::writeDetectionsJson(a->out, all);
        else
          io::writeDetectionsJson(a->out, all.front().detections);
        std::cout << total << " detections in " << files.size() << " image(s) (" << detector->name() << "): " << a->out
                  << "\n";
      }
      return 0;
    };
  });
}

}  // namespace pomona::app
