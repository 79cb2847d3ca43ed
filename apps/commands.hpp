#pragma once
// Each subcommand registers itself on the app and sets `run` when selected.
#include <functional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

namespace pomona::app {

using Runner = std::function<int()>;

// Image files (.jpg .jpeg .png .bmp) of a directory, sorted by name (detect.cpp).
std::vector<std::string> listImages(const std::string& dir);

void addSynth(CLI::App& app, Runner& run);
void addAnalyze(CLI::App& app, Runner& run);
void addDetect(CLI::App& app, Runner& run);
void addEval(CLI::App& app, Runner& run);
void addCalibrate(CLI::App& app, Runner& run);

}  // namespace pomona::app
