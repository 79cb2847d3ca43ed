// pomona calibrate arm: the Cartesian arm's per-axis (metres -> steps) models from measured pairs.
#include <iomanip>
#include <iostream>

#include "commands.hpp"
#include "pomona/error.hpp"
#include "pomona/io/arm_io.hpp"

namespace pomona::app {

void addCalibrateArm(CLI::App* cal, Runner& run) {
  struct Args {
    std::string pairs, out;
    std::vector<double> workspace;  // xmin ymin zmin xmax ymax zmax, metres
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd =
      cal->add_subcommand("arm", "Fit a Cartesian arm's per-axis steps = k * position + offset from measured pairs");
  cmd->add_option("--pairs", a->pairs, "Pairs CSV: axis,position_mm,steps (one row per measurement)")->required();
  cmd->add_option("--out", a->out, "Arm model YAML to write (e.g. calib/arm_axes.yaml)")->required();
  cmd->add_option("--workspace", a->workspace,
                  "xmin ymin zmin xmax ymax zmax in metres (default: the measured range of each axis)")
      ->expected(6);
  cmd->callback([a, &run] {
    run = [a] {
      io::checkOutputPaths({{a->pairs, "--pairs file"}}, {{a->out, "--out"}});
      const auto samples = io::readAxisPairsCsv(a->pairs);
      plan::CartesianArm arm;
      const char* names[3] = {"x", "y", "z"};
      for (size_t k = 0; k < 3; ++k) {
        const double lo = a->workspace.empty() ? 0 : a->workspace[k],
                     hi = a->workspace.empty() ? 0 : a->workspace[k + 3];
        if (!a->workspace.empty() && !(lo < hi))
          throw Error(std::string("--workspace: ") + names[k] + " min must be below max (metres)");
        arm.axes[k] = plan::fitAxisModel(names[k], samples[k], lo, hi);
      }
      io::writeCartesianArmYaml(a->out, arm);
      std::cout << std::fixed;
      for (const auto& m : arm.axes)
        std::cout << m.name << ": " << std::setprecision(2) << m.steps_per_m / 1000 << " steps/mm, offset "
                  << m.offset_steps << " steps; " << m.n_samples << " pairs, residual RMS " << m.rms_residual_steps
                  << " steps (" << std::setprecision(3) << m.rmsResidualM() * 1000 << " mm), max "
                  << std::setprecision(2) << m.max_residual_steps << " steps; workspace [" << std::setprecision(1)
                  << m.min_m * 1000 << ", " << m.max_m * 1000 << "] mm\n";
      std::cout << "result: " << a->out << "\n";
      return 0;
    };
  });
}

}  // namespace pomona::app
