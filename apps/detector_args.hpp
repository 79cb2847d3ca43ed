#pragma once
// Detector choice shared by `pomona detect`, `pomona analyze` and `pomona eval detect`: the
// library's DetectorConfig (pomona/detect/detector_config.hpp) as command-line options.
#include <memory>

#include <CLI/CLI.hpp>

#include "pomona/detect/detector_config.hpp"

namespace pomona::app {

using DetectorArgs = detect::DetectorConfig;

void addDetectorOptions(CLI::App* cmd, DetectorArgs& a);
// Errors name the command-line flags (--score, --model, ...).
inline std::unique_ptr<detect::Detector> makeDetectorFromFlags(const DetectorArgs& a) {
  return detect::makeDetector(a, "--");
}
using detect::defaultScoreThreshold;

}  // namespace pomona::app
