#include "pomona/fit/spheroid_fit.hpp"

#include <algorithm>
#include <cmath>

#include <ceres/tiny_solver.h>
#include <Eigen/Dense>

#include "fit/fit_statistics.hpp"
#include "pomona/error.hpp"

namespace pomona::fit {

bool SpheroidFitOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = "spheroid: " + m;
    return false;
  };
  if (!(axis_camera.allFinite() && std::abs(axis_camera.norm() - 1) < 1e-6))
    return fail("axis_camera must be a unit vector");
  if (!(min_polar_ratio > 0 && min_polar_ratio <= 1 && max_polar_ratio >= 1 && max_polar_ratio <= 3))
    return fail("polar ratio bounds must satisfy 0 < min <= 1 <= max <= 3");
  if (!(prior_polar_ratio >= min_polar_ratio && prior_polar_ratio <= max_polar_ratio))
    return fail("prior_polar_ratio must lie within the polar ratio bounds");
  if (!(prior_sigma > 0 && prior_sigma <= 10)) return fail("prior_sigma must be in (0, 10]");
  if (!(min_evidence_sigmas >= 0 && min_evidence_sigmas <= 100)) return fail("min_evidence_sigmas must be in 0..100");
  return true;
}

namespace {

// The sphere fit's rule for rays that graze the surface (sphere_fit.cpp): below this incidence
// cosine a residual is the stretched orthogonal distance over it.
constexpr double kMinCos = 0.3;
// Inliers beyond half the radius towards the less seen pole, against the other (refineSpheroid).
constexpr double kMinPoleBalance = 0.1;

// A point's ray, computed once per point: v = p / p.z, v . u and the depth p.z.
struct AxisRay {
  AxisRay(const Eigen::Vector3d& p, const Eigen::Vector3d& u) : v(p / p.z()), vu(v.dot(u)), z(p.z()) {}
  Eigen::Vector3d v;
  double vu, z;
};

// x = (cx, cy, cz, a, rho). Stretching by k = 1 / rho - 1 along the unit axis u, S(v) = v + k
// (v . u) u, maps the spheroid onto the sphere of radius a about S(c), and the ray z v onto z
// S(v): the front's depth z solves |z S(v) - S(c)|^2 = a^2, as the sphere's does. Returns the
// depth residual p.z - z and, when J is given, its gradient in x (analytic, inlined: this runs
// per point per solver step).
[[gnu::always_inline]] inline double spheroidResidual(const AxisRay& ray, const Eigen::Vector3d& u, const double* x,
                                                     double* J) {
  const double k = 1.0 / x[4] - 1.0, dk_drho = -1.0 / (x[4] * x[4]), a = x[3];
  const Eigen::Vector3d c(x[0], x[1], x[2]);
  const Eigen::Vector3d& v = ray.v;
  const double vu = ray.vu, cu = c.dot(u);
  const Eigen::Vector3d vs = v + k * vu * u, cs = c + k * cu * u;
  const double A = vs.squaredNorm(), b = vs.dot(cs), cs2 = cs.squaredNorm();
  const double D = b * b - A * (cs2 - a * a);
  if (D > kMinCos * kMinCos * a * a * A) {
    const double sqrtD = std::sqrt(D), zf = (b - sqrtD) / A;
    if (J) {
      const Eigen::Vector3d dz_dcs = (vs - (b * vs - A * cs) / sqrtD) / A;
      const Eigen::Vector3d dz_dc = dz_dcs + k * dz_dcs.dot(u) * u;  // (I + k u u^T) is symmetric
      const double vsu = vs.dot(u), csu = cs.dot(u);
      const double dA = 2 * vu * vsu, db = vu * csu + cu * vsu, dcs2 = 2 * cu * csu;
      const double dD = 2 * b * db - dA * (cs2 - a * a) - A * dcs2;
      const double dz_dk = (db - dD / (2 * sqrtD)) / A - zf * dA / A;
      J[0] = -dz_dc.x(), J[1] = -dz_dc.y(), J[2] = -dz_dc.z();
      J[3] = a / sqrtD;
      J[4] = -dz_dk * dk_drho;
    }
    return ray.z - zf;
  }
  // A grazing ray: the stretched orthogonal distance over kMinCos (the sphere fit's rule).
  const Eigen::Vector3d p = ray.z * v;
  const Eigen::Vector3d d = p + k * ray.z * vu * u - cs;
  const double n = std::max(d.norm(), 1e-12);
  if (J) {
    const Eigen::Vector3d dn = d / n;
    const Eigen::Vector3d dr_dc = -(dn + k * dn.dot(u) * u) / kMinCos;
    J[0] = dr_dc.x(), J[1] = dr_dc.y(), J[2] = dr_dc.z();
    J[3] = -1.0 / kMinCos;
    J[4] = dn.dot(u) * (p - c).dot(u) / kMinCos * dk_drho;
  }
  return (n - a) / kMinCos;
}

// The sphere fit's outline term (SphereHypothesisCheck::outlineResiduals) on the sides it held,
// for the spheroid's image: each side judged for the sphere whose radius is the spheroid's
// half-extent across that side (spheroidHalfExtentsXY: along the camera's x for left and right,
// along y for top and bottom), weighted, into r[0..3].
void spheroidOutline(const SphereHypothesisCheck& check, unsigned sides, const Eigen::Vector3d& u, double w,
                     const double* x, double* r) {
  const Eigen::Vector3d c(x[0], x[1], x[2]);
  const Eigen::Vector2d half = spheroidHalfExtentsXY(x[3], x[4], u);
  double across_x[4], across_y[4];
  check.outlineResiduals({c, half.x()}, sides & 0x5u, across_x);  // left, right
  check.outlineResiduals({c, half.y()}, sides & 0xAu, across_y);  // top, bottom
  for (int k = 0; k < 4; ++k) r[k] = w * (k % 2 ? across_y[k] : across_x[k]);
}

// The refinement's least-squares problem for ceres::TinySolver (a dense Levenberg-Marquardt
// for a handful of parameters: the general solver's set-up cost three times its arithmetic
// here, callgrind): every used point's whitened depth residual with the Huber loss folded in
// as the sphere fit's are (psi = sign(r) sqrt(rho(r^2))), the priors on the radius (the
// sphere fit's, when on) and on the shape, and the outline term where the sphere fit had one
// (central differences: four residuals of a projected box).
struct SpheroidProblem {
  using Scalar = double;
  enum { NUM_RESIDUALS = Eigen::Dynamic, NUM_PARAMETERS = 5 };
  std::vector<AxisRay> p;
  std::vector<double> w;  // 1 / sigma(z)
  Eigen::Vector3d u;
  double huber = 1.5;
  double r0 = 0, w_r = 0, rho0 = 1, w_rho = 10;
  const SphereHypothesisCheck* check = nullptr;  // the outline term, when set
  unsigned sides = 0;
  double w_outline = 0;

  int NumResiduals() const { return static_cast<int>(p.size()) + 2 + (check ? 4 : 0); }
  // Residuals at x and, when J is given, their Jacobian (column-major, NumResiduals() x 5).
  bool operator()(const double* x, double* r, double* J) const {
    const int n = NumResiduals(), np = static_cast<int>(p.size());
    for (int i = 0; i < np; ++i) {
      double g[5];
      const double wi = w[static_cast<size_t>(i)];
      double dpsi;
      r[i] = detail::huberFolded(spheroidResidual(p[static_cast<size_t>(i)], u, x, J ? g : nullptr) * wi, huber, &dpsi);
      if (J)
        for (int j = 0; j < 5; ++j) J[j * n + i] = dpsi * wi * g[j];
    }
    r[np] = (x[3] - r0) * w_r;
    r[np + 1] = (x[4] - rho0) * w_rho;
    if (J)
      for (int j = 0; j < 5; ++j) J[j * n + np] = j == 3 ? w_r : 0.0, J[j * n + np + 1] = j == 4 ? w_rho : 0.0;
    if (!check) return true;
    spheroidOutline(*check, sides, u, w_outline, x, r + np + 2);
    if (!J) return true;
    for (int j = 0; j < 5; ++j) {
      double xp[5], xm[5], rp[4], rm[4];
      std::copy(x, x + 5, xp), std::copy(x, x + 5, xm);
      const double h = 1e-6;
      xp[j] += h, xm[j] -= h;
      spheroidOutline(*check, sides, u, w_outline, xp, rp), spheroidOutline(*check, sides, u, w_outline, xm, rm);
      for (int k = 0; k < 4; ++k) J[j * n + np + 2 + k] = (rp[k] - rm[k]) / (2 * h);
    }
    return true;
  }
};

// The spheroid x's inliers among every usable point, by the sphere fit's threshold: their
// indices, whitened residuals and pixels (when given), and the sum of squared residuals.
struct SpheroidInliers {
  std::vector<int> index;
  std::vector<double> whitened;
  std::vector<Eigen::Vector2i> pixels;
  double sum_squares = 0;
  int n_usable = 0;
};

SpheroidInliers spheroidInliers(const std::vector<Eigen::Vector3d>& pts, const std::vector<Eigen::Vector2i>* pixels,
                                const SphereFitOptions& fo, const Eigen::Vector3d& u, const double* x) {
  SpheroidInliers in;
  const Eigen::Vector3d c(x[0], x[1], x[2]);
  for (size_t i = 0; i < pts.size(); ++i) {
    const Eigen::Vector3d& p = pts[i];
    if (!p.allFinite() || !(p.z() > 0)) continue;
    ++in.n_usable;
    const double sigma = fo.depth_noise.sigma(p.z());
    const double d = spheroidResidual(AxisRay(p, u), u, x, nullptr);
    if (std::abs(d) < fo.inlier_sigmas * sigma + fo.inlier_floor_m && (p - c).dot(p) < 0) {
      in.index.push_back(static_cast<int>(i));
      in.whitened.push_back(d / sigma);
      if (pixels) in.pixels.push_back((*pixels)[i]);
      in.sum_squares += d * d;
    }
  }
  return in;
}

// The flattening shows in the profile towards both poles; a cap hidden on one side of the
// equator trades the shape against the centre along the axis (heavily hidden round fruit read
// as spheroids, their centres 3-5 mm off, in bench_localize's clean tables). True when both
// sides beyond half the radius a hold at least kMinPoleBalance as many inliers as the other.
bool seenTowardsBothPoles(const std::vector<Eigen::Vector3d>& pts, const std::vector<int>& inliers,
                          const Eigen::Vector3d& center, const Eigen::Vector3d& u, double a) {
  int towards[2] = {0, 0};
  for (int i : inliers) {
    const double along = (pts[static_cast<size_t>(i)] - center).dot(u);
    if (std::abs(along) > 0.5 * a) ++towards[along > 0];
  }
  return std::min(towards[0], towards[1]) >= kMinPoleBalance * std::max(towards[0], towards[1]);
}


}  // namespace

SphereFitResult refineSpheroid(const std::vector<Eigen::Vector3d>& pts, const SphereFitResult& sphere,
                               const SphereFitOptions& fo, const SpheroidFitOptions& o,
                               const std::vector<Eigen::Vector2i>* pixels, const SphereHypothesisCheck* check) {
  std::string why;
  if (!o.IsValid(&why)) throw Error("spheroid fit options: " + why);
  if (!fo.IsValid(&why)) throw Error("sphere fit options: " + why);
  if (pixels && pixels->size() != pts.size())
    throw Error("spheroid fit: " + std::to_string(pixels->size()) + " pixels for " + std::to_string(pts.size()) +
                " points (expected one per point)");
  if (!o.enabled || sphere.status != SphereFitStatus::ok || fo.residual != SphereResidual::kAlongRay) return sphere;
  for (int i : sphere.inliers)
    if (i < 0 || static_cast<size_t>(i) >= pts.size()) throw Error("spheroid fit: an inlier index is not a point's");

  // The sphere's inliers, evenly strided as the sphere's polish saw them.
  SpheroidProblem problem;
  problem.u = o.axis_camera;
  problem.huber = fo.huber_sigmas;
  const size_t n_in = sphere.inliers.size();
  const size_t step = std::max<size_t>(1, (n_in + fo.max_solver_points - 1) / fo.max_solver_points);
  for (size_t k = 0; k < n_in; k += step) {
    const Eigen::Vector3d& p = pts[static_cast<size_t>(sphere.inliers[k])];
    problem.p.emplace_back(p, o.axis_camera);
    problem.w.push_back(1.0 / fo.depth_noise.sigma(p.z()));
  }
  const size_t n_used = problem.p.size();
  if (fo.prior_sigma_m > 0) problem.r0 = fo.prior_radius_m, problem.w_r = 1.0 / fo.prior_sigma_m;
  problem.rho0 = o.prior_polar_ratio, problem.w_rho = 1.0 / o.prior_sigma;
  if (check && sphere.outline_sides && sphere.outline_weight > 0) {
    problem.check = check, problem.sides = sphere.outline_sides;
    problem.w_outline =
        std::sqrt(sphere.outline_weight * static_cast<double>(n_used) / static_cast<double>(std::max<size_t>(1, n_in)));
  }
  ceres::TinySolver<SpheroidProblem> solver;
  solver.options.max_num_iterations = fo.max_solver_iterations;
  // Stop at a micrometre's step or a relative cost change of 1e-8 (Ceres' defaults are absolute
  // and tighter than the noise by orders of magnitude).
  solver.options.parameter_tolerance = 1e-6;
  solver.options.function_tolerance = 1e-8 * static_cast<double>(n_used);
  Eigen::Matrix<double, 5, 1> xv;
  xv << sphere.sphere.center, sphere.sphere.radius, o.prior_polar_ratio;
  const auto& summary = solver.Solve(problem, &xv);
  const double* x = xv.data();
  const double eps = 1e-5;
  if (!xv.allFinite() || !(x[4] > o.min_polar_ratio && x[4] < o.max_polar_ratio) ||
      !(x[3] > fo.min_radius_m + eps && x[3] < fo.max_radius_m - eps))
    return sphere;

  // Covariance: J^T J of the solved problem, pseudo-inverted, scaled by the robust spread (MAD)
  // of the whitened residuals and by the design effect of correlated noise, and floored for
  // error common to the whole fruit, as the sphere fit's is. The estimate rests on the n_used
  // points the solver saw, not on every inlier, so their information is not scaled by the
  // stride (scaled by it, the shape's sigma read 4x too small against its scatter on
  // white-noise caps of 1,200-4,600 points).
  const int n_res = problem.NumResiduals();
  std::vector<double> r(static_cast<size_t>(n_res)), J(static_cast<size_t>(n_res) * 5);
  if (!problem(x, r.data(), J.data())) return sphere;
  const Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 5>> Jm(J.data(), n_res, 5);
  Eigen::Matrix<double, 5, 5> C;
  if (!detail::pseudoInverse<5>(Jm.transpose() * Jm, &C)) return sphere;
  const double floor_sigma = fo.common_error_fraction * fo.depth_noise.sigma(std::max(x[2], 0.0));
  // The floor holds for the polar radius c = rho a too: error common to the fruit's points
  // (floor_sigma on c) moves the ratio by floor_sigma / a.
  auto rhoSigma = [&](double variance_scale) {
    return std::sqrt(std::max(C(4, 4), 0.0) * variance_scale + std::pow(floor_sigma / x[3], 2));
  };
  // The simpler model unless the points reject it: a shape within min_evidence_sigmas of the
  // prior's keeps the sphere (its centre and radius have the smaller variance). First with the
  // solver points' own spread and no design effect (which only widens the sigma): most fits of
  // round fruit stop here, before the inliers are chosen again over every point.
  const double shape_offset = std::abs(x[4] - o.prior_polar_ratio);
  std::vector<double> used_abs(n_used);
  for (size_t k = 0; k < n_used; ++k) {  // |e| from the Huber-folded psi
    const double psi = std::abs(r[k]), h = problem.huber;
    used_abs[k] = psi <= h ? psi : (psi * psi + h * h) / (2 * h);
  }
  const double used_scale = detail::madScale(std::move(used_abs));
  if (shape_offset < o.min_evidence_sigmas * rhoSigma(used_scale * used_scale)) return sphere;

  SphereFitResult res = sphere;
  res.sphere = {{x[0], x[1], x[2]}, x[3]};
  res.polar_ratio = x[4];
  res.solver_iterations += summary.iterations;
  const SpheroidInliers in = spheroidInliers(pts, pixels, fo, o.axis_camera, x);
  res.inliers = in.index;
  res.n_inliers = static_cast<int>(res.inliers.size());
  if (res.n_inliers < fo.min_points) return sphere;
  if (!seenTowardsBothPoles(pts, res.inliers, res.sphere.center, o.axis_camera, x[3])) return sphere;
  res.inlier_ratio = static_cast<double>(res.n_inliers) / std::max(1, in.n_usable);
  res.rms_residual_m = std::sqrt(in.sum_squares / res.n_inliers);
  std::vector<double> e = in.whitened;
  // The noise's correlation on the spheroid's own residuals (the sphere's, on an oblate fruit,
  // hold the model's misfit, which is correlated by nature); without pixels the sphere's.
  res.design_effect = pixels ? detail::designEffect(e, in.pixels) : sphere.design_effect;
  for (double& v : e) v = std::abs(v);
  const double scale = detail::madScale(std::move(e));
  const double variance_scale = scale * scale * res.design_effect;
  res.polar_ratio_sigma = rhoSigma(variance_scale);
  if (shape_offset < o.min_evidence_sigmas * res.polar_ratio_sigma) return sphere;
  res.covariance = C.topLeftCorner<4, 4>() * variance_scale;
  res.covariance.diagonal().array() += floor_sigma * floor_sigma;
  res.covariance += sphere.model_spread;
  res.setSigmasFromCovariance();
  return res;
}

}  // namespace pomona::fit
