// pomona analyze: summary of an RGB-D frame directory or an organized PCD.
#include <filesystem>
#include <iomanip>
#include <iostream>

#include "commands.hpp"
#include "pomona/cloud/organized_cloud.hpp"
#include "pomona/error.hpp"
#include "pomona/io/pcd.hpp"
#include "pomona/io/rgbd_frame.hpp"

namespace pomona::app {

void addAnalyze(CLI::App& app, Runner& run) {
  auto input = std::make_shared<std::string>();
  CLI::App* cmd = app.add_subcommand("analyze", "Analyse an RGB-D frame directory or an organized PCD");
  cmd->add_option("input", *input, "Frame directory or organized .pcd")->required();
  cmd->callback([input, &run] {
    run = [input] {
      Frame f;
      if (std::filesystem::is_directory(*input)) {
        f = io::readFrameDir(*input);
        cloud::ensureCloud(f);
      } else {
        f.source = *input;
        f.cloud = io::readOrganizedPcd(*input);
        const auto rec = cloud::recoverIntrinsics(*f.cloud);
        if (!rec.ok) throw Error(*input + ": cannot recover intrinsics: " + rec.reason);
        f.intrinsics = rec.intrinsics;
      }
      const OrganizedCloud& c = *f.cloud;
      const size_t valid = c.countValid();
      std::cout << std::fixed << std::setprecision(2) << f.source << ": " << c.width << "x" << c.height << ", fx "
                << f.intrinsics.fx << " fy " << f.intrinsics.fy << " cx " << f.intrinsics.cx << " cy "
                << f.intrinsics.cy << ", valid depth " << 100.0 * valid / c.xyz.size() << " %\n";
      return 0;
    };
  });
}

}  // namespace pomona::app
