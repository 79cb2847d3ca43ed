#pragma once
// One input frame from disk, whatever its form: an RGB-D frame directory (rgbd_frame.hpp) or
// an organized PCD (pcd.hpp) with intrinsics from a YAML file or recovered from the grid.
// The frame comes back with its organized cloud built and its colour image filled.
#include <string>
#include <vector>

#include "pomona/io/input_limits.hpp"
#include "pomona/io/safe_output.hpp"
#include "pomona/types.hpp"

namespace pomona::io {

// intrinsics_path applies to a PCD only (a frame directory has its own; giving one is an
// error). Throws pomona::Error naming the file: unreadable input, intrinsics whose size does
// not match the cloud, a grid whose intrinsics cannot be recovered.
Frame readFrameInput(const std::string& path, const std::string& intrinsics_path = "", const InputLimits& limits = {});

// Image files (.jpg .jpeg .png .bmp, any case) of a directory, sorted by name. Throws
// pomona::Error naming the directory when it is not one or cannot be listed.
std::vector<std::string> listImageFiles(const std::string& dir);
// Files as inputs no output may replace ("input image").
std::vector<NamedPath> imageInputs(const std::vector<std::string>& files);

// The files readFrameInput(path) reads, named for messages (so no output may replace one).
std::vector<NamedPath> frameInputFiles(const std::string& path);

}  // namespace pomona::io
