#pragma once
// PipelineConfig as YAML (OpenCV FileStorage syntax, the same subset as Pomona's other YAML):
// top-level keys, and one level of sections (`radius:`, `depth_noise:`, `detector:`,
// `fusion:`). Units are metres and radians, as in the struct.
#include <string>

#include "pomona/pipeline_config.hpp"

namespace pomona::io {

// Keys left out keep their defaults. A `sensor:` sets the depth noise model unless
// `depth_noise:` keys are also given (those win). Throws pomona::Error naming the file and
// the key: an unknown key, a value of the wrong type ("expected a number, got a string"), or a
// value out of range (PipelineConfig::IsValid).
PipelineConfig readPipelineConfig(const std::string& path);

// Every key with a comment saying what it is, its unit and its default: what
// `pomona config --dump` prints and what writePipelineConfig stores.
std::string pipelineConfigYaml(const PipelineConfig& config);

// Written atomically (never half a file); throws on an invalid config or a write failure.
void writePipelineConfig(const std::string& path, const PipelineConfig& config);

}  // namespace pomona::io
