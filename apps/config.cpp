// pomona config: the pipeline configuration a controller loads (PipelineConfig).
#include <iostream>

#include "commands.hpp"
#include "pomona/error.hpp"
#include "pomona/io/pipeline_config_yaml.hpp"

namespace pomona::app {

namespace {

struct ConfigArgs {
  bool dump = false;
  std::string sensor, check, out;
};

}  // namespace

void addConfig(CLI::App& app, Runner& run) {
  auto a = std::make_shared<ConfigArgs>();
  CLI::App* cmd = app.add_subcommand("config", "Print, check or write the pipeline configuration (YAML)");
  cmd->add_flag("--dump", a->dump, "Print every key with its default and a comment");
  cmd->add_option("--sensor", a->sensor,
                  "With --dump or --out: start from this sensor preset (" + sensorPresetNames() + ")");
  cmd->add_option("--check", a->check, "Read a config file, report the first problem (exit 2) or print it in full");
  cmd->add_option("--out", a->out, "Write the defaults (or the --check file, completed) to this file");
  cmd->callback([a, &run] {
    run = [a] {
      if (!a->dump && a->check.empty() && a->out.empty())
        throw Error("config: give --dump, --check FILE or --out FILE");
      if (!a->check.empty() && !a->sensor.empty()) throw Error("--sensor applies to --dump and --out, not to --check");
      io::checkOutputPaths({{a->check, "--check file"}}, {{a->out, "--out"}});
      PipelineConfig c;
      if (!a->check.empty()) c = io::readPipelineConfig(a->check);
      if (!a->sensor.empty()) c.setSensor(a->sensor);
      if (!a->out.empty()) {
        io::writePipelineConfig(a->out, c);
        std::cout << "config: " << a->out << "\n";
      }
      if (a->dump || (!a->check.empty() && a->out.empty())) std::cout << io::pipelineConfigYaml(c);
      return 0;
    };
  });
}

}  // namespace pomona::app
