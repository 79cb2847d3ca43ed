#pragma once
// Internal to the fits (not installed): the statistics the sphere fit and its spheroid
// refinement share, so that both read their noise and covariance by one rule.
#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>

namespace pomona::fit::detail {

// Design effect of spatially correlated noise: variance of tile means of the whitened
// residuals e (one per pixel px) against what independent points would give (1 = independent).
// Defined in sphere_fit.cpp.
double designEffect(const std::vector<double>& e, const std::vector<Eigen::Vector2i>& px);

// The Huber loss folded into a residual, psi = sign(r) sqrt(rho(r^2)) (rho(s) = s for |r| <= d,
// 2 d |r| - d^2 beyond), so that a sum of psi^2 is the Huber objective; *dpsi = d psi / d r.
inline double huberFolded(double r, double d, double* dpsi) {
  const double a = std::abs(r);
  const double psi = a <= d ? r : std::copysign(std::sqrt(2 * d * a - d * d), r);
  *dpsi = a <= d ? 1.0 : d / std::abs(psi);
  return psi;
}

// Robust (MAD) spread of residuals given as their absolute values, in their unit: 1.4826 times
// the upper median.
inline double madScale(std::vector<double> abs_residuals) {
  const auto mid = abs_residuals.begin() + static_cast<std::ptrdiff_t>(abs_residuals.size() / 2);
  std::nth_element(abs_residuals.begin(), mid, abs_residuals.end());
  return 1.4826 * *mid;
}

// The pseudo-inverse of an information matrix J^T J, dropping eigenvalues below 1e-14 of the
// largest: what ceres::Covariance gives with DENSE_SVD and null_space_rank -1 (its default
// min_reciprocal_condition_number), at a fraction of its set-up cost for a few parameters.
// False when it is not finite or holds no information.
template <int N>
bool pseudoInverse(const Eigen::Matrix<double, N, N>& information, Eigen::Matrix<double, N, N>* C) {
  if (!information.allFinite()) return false;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, N, N>> eig(information);
  if (eig.info() != Eigen::Success) return false;
  const Eigen::Matrix<double, N, 1> lambda = eig.eigenvalues();  // ascending
  if (!(lambda[N - 1] > 0)) return false;
  C->setZero();
  for (int k = 0; k < N; ++k)
    if (lambda[k] >= 1e-14 * lambda[N - 1])
      *C += eig.eigenvectors().col(k) * eig.eigenvectors().col(k).transpose() / lambda[k];
  return true;
}

}  // namespace pomona::fit::detail
