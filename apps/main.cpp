// The `pomona` command line: synth, detect, analyze, calibrate, eval.
#include <filesystem>
#include <iostream>
#include <new>

#include <opencv2/core.hpp>

#include "commands.hpp"
#include "pomona/error.hpp"

namespace pomona::app {

io::InputLimits& inputLimits() {
  static io::InputLimits limits;
  return limits;
}

}  // namespace pomona::app

int main(int argc, char** argv) {
  CLI::App app{"Pomona: apple perception for harvesting robots"};
  app.require_subcommand(1);
  app.fallthrough();  // the limits may follow the subcommand too
  pomona::io::InputLimits& limits = pomona::app::inputLimits();
  app.add_option("--max-pixels", limits.max_image_pixels, "Largest image any input may have, pixels")
      ->capture_default_str();
  app.add_option("--max-points", limits.max_cloud_points, "Largest point cloud any input may have, points")
      ->capture_default_str();
  app.add_option("--max-pose-translation", limits.max_pose_translation_m,
                 "Largest robot pose translation a poses file may hold, metres")
      ->capture_default_str();
  pomona::app::Runner run;
  pomona::app::addSynth(app, run);
  pomona::app::addAnalyze(app, run);
  pomona::app::addDetect(app, run);
  pomona::app::addEval(app, run);
  pomona::app::addCalibrate(app, run);
  pomona::app::addConfig(app, run);
  pomona::app::addReport(app, run);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  std::string why;
  if (!limits.IsValid(&why)) {
    std::cerr << "pomona: error: " << why << "\n";
    return 2;
  }
  // Every failure a user can cause is a pomona::Error naming the file; the other branches turn
  // what a library may still throw into the same one-line form. Only a bug reaches the last.
  try {
    return run ? run() : 1;
  } catch (const pomona::Error& e) {
    std::cerr << "pomona: error: " << e.what() << "\n";
  } catch (const std::filesystem::filesystem_error& e) {
    std::cerr << "pomona: error: " << e.path1().string() << ": " << e.code().message() << "\n";
  } catch (const cv::Exception& e) {
    std::cerr << "pomona: error: OpenCV: " << e.err << " (in " << e.func << ")\n";
  } catch (const std::bad_alloc&) {
    std::cerr << "pomona: error: out of memory (an input larger than this machine can hold? see --max-pixels, "
                 "--max-points)\n";
  } catch (const std::exception& e) {
    std::cerr << "pomona: unexpected error: " << e.what() << "\n";
    return 3;
  }
  return 2;
}
