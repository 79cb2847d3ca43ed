#pragma once
// Internal to the fits (not installed): the covariance inflation of spatially correlated depth
// noise, shared by the sphere fit and its spheroid refinement (sphere_fit.cpp defines it).
#include <vector>

#include <Eigen/Core>

namespace pomona::fit::detail {

// Design effect of spatially correlated noise: variance of tile means of the whitened
// residuals e (one per pixel px) against what independent points would give (1 = independent).
double designEffect(const std::vector<double>& e, const std::vector<Eigen::Vector2i>& px);

}  // namespace pomona::fit::detail
