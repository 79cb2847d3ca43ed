#pragma once
// The depth noise of one frame, estimated from the frame itself, so that a noise model meant
// for another sensor (the RealSense default on a ToF frame, say) cannot widen every inlier
// band, Huber scale and free-space tolerance several times over.
//
// Method: on smooth surfaces, the second difference of depth along rows and columns,
// z[x-1] - 2 z[x] + z[x+1], removes the surface (to the curvature term, tiny at an apple's
// scale) and keeps the high-pass part of the noise, with variance 6 sigma_hp^2 for white
// noise. Its robust spread relative to the model's sigma(z) gives sigma_hp / sigma_model.
// Real depth noise is spatially correlated (ToF filtering, stereo block matching), so the
// high-pass part understates the total: measured on Azure Kinect frames of apples, 0.67 mm
// high-pass against ~2 mm about the true surface. The estimate may therefore only tighten the
// model, by scale = clamp(correlation_allowance * sigma_hp / sigma_model, min_scale, 1).
// Depth rounded to a step q (1 mm in a 16-bit depth image) is off by q / sqrt(12) rms however
// smooth the surface, where most second differences are exactly 0: sigma_hp is kept above that,
// q read from the frame (the smallest non-zero step between neighbours).
#include <string>

#include "pomona/depth_noise.hpp"
#include "pomona/types.hpp"

namespace pomona::cloud {

struct NoiseEstimateOptions {
  double correlation_allowance = 3.0;  // total noise / high-pass noise allowed for
  double min_scale = 0.25;             // never tighten the model more than 4x
  int min_samples = 500;               // fewer usable pixel triples: no estimate (scale 1)
  int max_samples = 40000;             // pixels examined, on a regular grid
  double max_step_m = 0.03;            // a larger neighbour step is an edge, not noise
  bool IsValid(std::string* why) const;
};

struct NoiseEstimate {
  bool estimated = false;       // false: too few smooth pixels; model left as it was
  int samples = 0;              // second differences used
  double ratio_hp = 0;          // robust sigma_hp / sigma_model(z) (median over pixels), >= the step's
  double quantum_m = 0;         // the depth's step seen (0: none), metres
  double scale = 1;             // applied to the model: <= 1
  DepthNoise noise;             // the model after tightening
  std::string summary() const;  // one line for logs
};

NoiseEstimate estimateDepthNoise(const OrganizedCloud& cloud, const DepthNoise& model,
                                 const NoiseEstimateOptions& options = {});

}  // namespace pomona::cloud
