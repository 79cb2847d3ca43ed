#pragma once
// The simulator's hand-eye calibration set as files (what `pomona synth calib` writes): the
// same layout an installer records, plus the truth.
#include <string>

#include "pomona/sim/calib_set.hpp"

namespace pomona::io {

// Writes DIR/images/view_NN.png (rendered with noise_grey grey levels of pixel noise),
// DIR/poses.csv (image,tx,ty,tz,qx,qy,qz,qw: the noisy T_base_gripper), DIR/board.yaml,
// DIR/intrinsics.yaml and DIR/truth.yaml (mode and the true X and Y, 4x4).
void writeCalibSetDir(const std::string& dir, const sim::CalibSet& set, double noise_grey);

}  // namespace pomona::io
