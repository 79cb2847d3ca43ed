#pragma once
// Board YAML (design.md): type chessboard | charuco, cols, rows (inner corners), square_m, and
// for ChArUco marker_m and dictionary; OpenCV FileStorage syntax.
#include <string>

#include "pomona/calib/board.hpp"
#include "pomona/io/input_limits.hpp"

namespace pomona::io {

// Throws naming the file and field; refuses boards larger than limits.max_board_side.
calib::BoardDefinition readBoardYaml(const std::string& path, const InputLimits& limits = {});
// Through a temporary file in the same directory, renamed (safe_output.hpp).
void writeBoardYaml(const std::string& path, const calib::BoardDefinition& board);

}  // namespace pomona::io
