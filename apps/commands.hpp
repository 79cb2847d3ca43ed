#pragma once
// Each subcommand registers itself on the app and sets `run` when selected.
#include <functional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "pomona/io/input_limits.hpp"
#include "pomona/io/safe_output.hpp"

namespace pomona::app {

using Runner = std::function<int()>;

// The limits every reader of this run applies (--max-pixels, --max-points, ...; main.cpp).
io::InputLimits& inputLimits();

void addSynth(CLI::App& app, Runner& run);
void addAnalyze(CLI::App& app, Runner& run);
void addDetect(CLI::App& app, Runner& run);
void addEval(CLI::App& app, Runner& run);
void addCalibrate(CLI::App& app, Runner& run);
void addConfig(CLI::App& app, Runner& run);
void addReport(CLI::App& app, Runner& run);              // report.cpp: report merge
void addCalibrateArm(CLI::App* calibrate, Runner& run);  // calibrate_arm.cpp

}  // namespace pomona::app
