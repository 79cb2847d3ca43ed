#pragma once
// The RGB-D frame directory (docs/formats.md): color.png|.jpg (8-bit BGR), depth.png
// (16-bit, metres = value * depth_scale, 0 = no data) and intrinsics.yaml (OpenCV
// FileStorage: width height fx fy cx cy depth_scale [distortion: k1 k2 p1 p2 k3] [sensor]).
// Every reader throws pomona::Error naming the file and what was wrong.
#include <string>

#include "pomona/io/image_file.hpp"  // the colour and depth images
#include "pomona/io/input_limits.hpp"
#include "pomona/types.hpp"

namespace pomona::io {

struct CameraFile {
  Intrinsics intrinsics;
  double depth_scale = 0.001;  // metres per depth unit
  std::string model;           // optional camera model name (e.g. "realsense-d415")
  // Depth sensor preset (pomona/depth_noise.hpp): the optional field 'sensor', else 'model'
  // when that names a preset; "" when neither does. An unknown 'sensor' is an error.
  std::string sensor;
};

CameraFile readIntrinsicsYaml(const std::string& path);
void writeIntrinsicsYaml(const std::string& path, const Intrinsics& K, double depth_scale,
                         const std::string& model = "");

// Reads a frame directory; checks that colour, depth and intrinsics sizes agree.
// The organized cloud is not built here (see cloud/organized_cloud.hpp).
Frame readFrameDir(const std::string& dir, const InputLimits& limits = {});
// Writes color.png, depth.png and intrinsics.yaml (the directory is created).
void writeFrameDir(const std::string& dir, const Frame& frame, const std::string& model = "");

}  // namespace pomona::io
