// The `pomona` command line: synth, detect, analyze, calibrate, eval.
#include <iostream>

#include "commands.hpp"
#include "pomona/error.hpp"

int main(int argc, char** argv) {
  CLI::App app{"Pomona: apple perception for harvesting robots"};
  app.require_subcommand(1);
  pomona::app::Runner run;
  pomona::app::addSynth(app, run);
  pomona::app::addAnalyze(app, run);
  pomona::app::addDetect(app, run);
  pomona::app::addEval(app, run);
  pomona::app::addCalibrate(app, run);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  try {
    return run ? run() : 1;
  } catch (const pomona::Error& e) {
    std::cerr << "pomona: error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "pomona: unexpected error: " << e.what() << "\n";
    return 3;
  }
}
