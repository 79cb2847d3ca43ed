#pragma once
// Annotated pictures of a frame's results (`pomona analyze --images`): what a grower or an
// engineer looks at to see what the pipeline found.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "pomona/io/json.hpp"
#include "pomona/types.hpp"

namespace pomona::report {

// A copy of the frame's colour image with, for every fruit of the result: its detection box in
// the status colour (green = located, orange = fitted but planning skipped it, red = not
// located, with the status written), the fitted sphere's exact outline (the projected circle
// of tangency, distortion included) in its cluster's colour, and a label "id  diameter mm" plus
// "#rank" when it is in the picking order. A legend line sits at the bottom. Throws
// pomona::Error when the image and the result's camera differ in size.
ColorImage annotateFrame(const ColorImage& color, const io::FrameResult& result);

// The file name (no directory) of an input's annotated image: its last path component with
// characters outside [A-Za-z0-9._-] replaced, a '-', and 16 hex digits of a hash (64-bit FNV-1a) of the whole
// input path, then ".png". The same input gets the same name in any run or shard; two inputs
// with the same last component (row1/f7, row2/f7) get different ones.
std::string annotatedImageName(const std::string& input);

// The colour (B, G, R) of cluster c in every picture and in the PLY (-1 = noise: grey).
std::array<std::uint8_t, 3> clusterColour(int cluster);

}  // namespace pomona::report
