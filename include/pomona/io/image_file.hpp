#pragma once
// Image files: PNG, JPEG and BMP colour images, 16-bit PNG depth images, and in-memory PNG and
// JPEG encodings. The one place that turns image bytes into pomona's image types and back
// (through OpenCV's codecs); every reader and writer throws pomona::Error naming the file.
#include <cstdint>
#include <string>
#include <vector>

#include "pomona/io/input_limits.hpp"
#include "pomona/types.hpp"

namespace pomona::io {

// Readers refuse (before decoding, where the header says) more than limits.max_image_pixels.
// A colour image comes back as 8-bit BGR whatever its channels (grey and BGRA converted).
ColorImage readColorImage(const std::string& path, const InputLimits& limits = {});
// Reads a colour image within the limits; an empty image when it cannot be read (a report shows
// it as missing rather than fail).
ColorImage readColorImageOrEmpty(const std::string& path, const InputLimits& limits = {});
// The format comes from the extension (.png, .jpg, ...); written through a temporary
// (io/safe_output.hpp) so a failure never leaves half a file.
void writeColorImage(const std::string& path, const ColorImage& image);
// Requires a 16-bit single-channel PNG; scale_m is stored in the returned image.
DepthImage readDepthPng(const std::string& path, double scale_m, const InputLimits& limits = {});
void writeDepthPng(const std::string& path, const DepthImage& depth);

// PNG and JPEG encodings; JPEG scaled down (never up) to at most max_width pixels wide.
std::vector<std::uint8_t> encodePng(const ColorImage& image);
std::vector<std::uint8_t> encodeJpeg(const ColorImage& image, int max_width, int quality = 80);

}  // namespace pomona::io
