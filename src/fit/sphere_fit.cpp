#include "pomona/fit/sphere_fit.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <ceres/ceres.h>
#include <ceres/manifold.h>
#include <ceres/tiny_solver.h>
#include <Eigen/Dense>

#include "fit/fit_statistics.hpp"
#include "pomona/geometry.hpp"
#include "pomona/error.hpp"
#include "util/rng.hpp"

namespace pomona::fit {

bool SphereFitOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (!(min_radius_m > 0 && max_radius_m > min_radius_m)) return fail("radius bounds must satisfy 0 < min < max");
  if (!(prior_sigma_m >= 0)) return fail("prior_sigma_m must be >= 0 (0 = no prior)");
  if (prior_sigma_m > 0 && !(prior_radius_m > 0)) return fail("prior_radius_m must be positive");
  std::string noise_why;
  if (!depth_noise.IsValid(&noise_why)) {
    if (why) *why = noise_why;
    return false;
  }
  if (!(inlier_sigmas > 0 && inlier_floor_m >= 0)) return fail("inlier threshold must be positive");
  if (!(huber_sigmas > 0)) return fail("huber_sigmas must be positive");
  if (ransac_iterations < 1 || ransac_score_points < 10) return fail("RANSAC needs >= 1 iteration and >= 10 points");
  if (max_solver_points < 10) return fail("max_solver_points must be >= 10");
  if (refine_rounds < 1 || max_solver_iterations < 1) return fail("refine_rounds and max_solver_iterations >= 1");
  if (min_points < 4) return fail("min_points must be >= 4");
  if (!(common_error_fraction >= 0)) return fail("common_error_fraction must be >= 0");
  if (!(flattening_rms >= 0 && flattening_rms <= 0.5)) return fail("flattening_rms must be in [0, 0.5]");
  if (!(jackknife_sectors == 0 || (jackknife_sectors >= 3 && jackknife_sectors <= 24)))
    return fail("jackknife_sectors must be 0 (off) or in 3..24");
  if (!(flattening_axis.allFinite() && flattening_axis.norm() > 1e-9))
    return fail("flattening_axis must be a finite non-zero vector");
  if (residual == SphereResidual::kOrthogonal && !(point_noise_m > 0 && point_noise_m < 0.1))
    return fail("point_noise_m must be in (0, 0.1) metres");
  return true;
}

std::string toString(SphereFitStatus s) {
  switch (s) {
    case SphereFitStatus::ok: return "ok";
    case SphereFitStatus::too_few_points: return "too_few_points";
    case SphereFitStatus::degenerate: return "degenerate";
    case SphereFitStatus::inconsistent: return "inconsistent";
    case SphereFitStatus::not_converged: return "not_converged";
    case SphereFitStatus::radius_out_of_bounds: return "radius_out_of_bounds";
  }
  return "?";
}

FruitStatus toFruitStatus(SphereFitStatus s) {
  switch (s) {
    case SphereFitStatus::ok: return FruitStatus::ok;
    case SphereFitStatus::too_few_points: return FruitStatus::too_few_points;
    case SphereFitStatus::degenerate: return FruitStatus::degenerate;
    case SphereFitStatus::inconsistent: return FruitStatus::inconsistent;
    case SphereFitStatus::not_converged: return FruitStatus::not_converged;
    case SphereFitStatus::radius_out_of_bounds: return FruitStatus::radius_out_of_bounds;
  }
  return FruitStatus::not_fitted;
}

namespace {
// fitSphereAlgebraic on the n indices at idx (RANSAC's minimal samples live on the stack).
bool algebraicFit(const std::vector<Eigen::Vector3d>& pts, const int* idx, size_t n, Sphere* out) {
  if (n < 4) return false;
  if (n == 4) {
    // A minimal sample (RANSAC): relative to the first point, the sphere through it is
    // 2 q_i . c = |q_i|^2 for the other three (c the centre relative to it, r = |c|), a 3x3
    // system solved by Cramer's rule: a fraction of the normal equations' work.
    const Eigen::Vector3d p0 = pts[static_cast<size_t>(idx[0])];
    const Eigen::Vector3d q1 = pts[static_cast<size_t>(idx[1])] - p0, q2 = pts[static_cast<size_t>(idx[2])] - p0,
                          q3 = pts[static_cast<size_t>(idx[3])] - p0;
    const Eigen::Vector3d c23 = q2.cross(q3), c31 = q3.cross(q1), c12 = q1.cross(q2);
    const double det = q1.dot(c23);
    // Coplanar (or repeated) points: no unique sphere.
    if (!(std::abs(det) > 1e-12 * q1.norm() * q2.norm() * q3.norm())) return false;
    const Eigen::Vector3d c = (q1.squaredNorm() * c23 + q2.squaredNorm() * c31 + q3.squaredNorm() * c12) / (2 * det);
    if (!c.allFinite()) return false;
    out->center = p0 + c;
    out->radius = c.norm();
    return out->radius > 0;
  }
  // Centre the data for conditioning, then solve [2p 1] [c; k] = |p|^2 in the normal equations.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (size_t k = 0; k < n; ++k) mean += pts[static_cast<size_t>(idx[k])];
  mean /= static_cast<double>(n);
  Eigen::Matrix4d A = Eigen::Matrix4d::Zero();
  Eigen::Vector4d b = Eigen::Vector4d::Zero();
  for (size_t k = 0; k < n; ++k) {
    const int i = idx[k];
    const Eigen::Vector3d q = pts[static_cast<size_t>(i)] - mean;
    const Eigen::Vector4d row(2 * q.x(), 2 * q.y(), 2 * q.z(), 1.0);
    A += row * row.transpose();
    b += row * q.squaredNorm();
  }
  const Eigen::FullPivLU<Eigen::Matrix4d> lu(A);
  if (lu.rank() < 4) return false;
  const Eigen::Vector4d x = lu.solve(b);
  const double r2 = x[3] + x.head<3>().squaredNorm();
  if (!(r2 > 0) || !x.allFinite()) return false;
  out->center = x.head<3>() + mean;
  out->radius = std::sqrt(r2);
  return true;
}
}  // namespace

bool fitSphereAlgebraic(const std::vector<Eigen::Vector3d>& pts, const std::vector<int>& idx, Sphere* out) {
  return algebraicFit(pts, idx.data(), idx.size(), out);
}

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Depth residual along the point's viewing ray, in metres, with its Jacobian w.r.t. (c, r).
// Depth noise moves a point along its ray, not along the surface normal, so the orthogonal
// distance |p - c| - r is an errors-in-variables residual: on a camera-facing cap it biases
// the centre towards the camera by ~sigma^2 / r (1.5 mm at 3.6 mm noise, measured). The
// ray residual z_i - z_front(c, r) is linear in the noise. Points whose ray grazes or misses
// the sphere (incidence cosine below kMinCos) use the orthogonal distance divided by
// kMinCos, its first-order equivalent there, so the residual stays finite and continuous.
constexpr double kMinCos = 0.3;
// A point's viewing ray, which a fit computes once per point, not once per hypothesis.
struct PointRay {
  PointRay() = default;
  explicit PointRay(const Eigen::Vector3d& p) : v(p / p.z()), a(v.squaredNorm()), norm(std::sqrt(a)) {}
  Eigen::Vector3d v = Eigen::Vector3d::Zero();  // p / p.z: points on the ray are z * v
  double a = 0;                                 // |v|^2
  double norm = 0;                              // |v|
};

// Inlined where it is called: it runs per point per hypothesis, and its calls cost 6 % of the
// localisation (callgrind, given-box frames: 280 M -> 262 M instructions).
[[gnu::always_inline]] inline double rayResidual(const Eigen::Vector3d& p, const PointRay& ray, const double* x,
                                                double* J) {
  const Eigen::Vector3d c(x[0], x[1], x[2]);
  const Eigen::Vector3d& v = ray.v;
  const double r = x[3], a = ray.a;
  const double b = v.dot(c), D = b * b - a * (c.squaredNorm() - r * r);
  const double sqrtD = D > 0 ? std::sqrt(D) : 0.0;
  if (sqrtD >= kMinCos * r * ray.norm) {  // sqrt(D / a) = r * cos(incidence)
    const double z_front = (b - sqrtD) / a;
    if (J) {
      const Eigen::Vector3d dz_dc = (v - (b * v - a * c) / sqrtD) / a;
      J[0] = -dz_dc.x(), J[1] = -dz_dc.y(), J[2] = -dz_dc.z();
      J[3] = r / sqrtD;
    }
    return p.z() - z_front;
  }
  const Eigen::Vector3d d = p - c;
  const double n = std::max(d.norm(), 1e-12);
  if (J) {
    for (int k = 0; k < 3; ++k) J[k] = -d[k] / n / kMinCos;
    J[3] = -1.0 / kMinCos;
  }
  return (n - r) / kMinCos;
}

// kOrthogonal's residual |p - c| - r and its Jacobian.
double orthogonalResidual(const Eigen::Vector3d& p, const double* x, double* J) {
  const Eigen::Vector3d d = p - Eigen::Vector3d(x[0], x[1], x[2]);
  const double n = std::max(d.norm(), 1e-12);
  if (J) {
    for (int k = 0; k < 3; ++k) J[k] = -d[k] / n;
    J[3] = -1.0;
  }
  return n - x[3];
}

class RadiusPrior : public ceres::SizedCostFunction<1, 4> {
 public:
  RadiusPrior(double r0, double sigma) : r0_(r0), w_(1.0 / sigma) {}
  bool Evaluate(double const* const* x, double* residual, double** jacobian) const override {
    residual[0] = (x[0][3] - r0_) * w_;
    if (jacobian && jacobian[0]) {
      jacobian[0][0] = jacobian[0][1] = jacobian[0][2] = 0;
      jacobian[0][3] = w_;
    }
    return true;
  }

 private:
  double r0_, w_;
};

// The check's outline term (SphereHypothesisCheck::outlineResiduals) for sides held fixed,
// weighted by `weight` (its share against the points' information), with a central-difference
// Jacobian: four residuals of a projected box, cheap to evaluate.
class OutlineTerm : public ceres::SizedCostFunction<4, 4> {
 public:
  OutlineTerm(const SphereHypothesisCheck* check, unsigned sides, double weight)
      : check_(check), sides_(check ? sides : 0u), w_(std::sqrt(std::max(weight, 0.0))) {}
  bool active() const { return sides_ != 0 && w_ > 0; }
  bool Evaluate(double const* const* x, double* residual, double** jacobian) const override {
    evaluate(x[0], residual, jacobian && jacobian[0] ? jacobian[0] : nullptr);
    return true;
  }
  // Its Gauss-Newton terms at x added to H (J^T J) and g (J^T r).
  void addNormalEquations(const double* x, Eigen::Matrix4d& H, Eigen::Vector4d& g) const {
    Eigen::Vector4d r;
    Eigen::Matrix<double, 4, 4, Eigen::RowMajor> J;
    evaluate(x, r.data(), J.data());
    H += J.transpose() * J;
    g += J.transpose() * r;
  }
  // Residuals at x and, when J is given, their 4x4 Jacobian (row-major).
  void evaluate(const double* x, double* r, double* J) const {
    value(x, r);
    if (!J) return;
    for (int j = 0; j < 4; ++j) {
      double xp[4] = {x[0], x[1], x[2], x[3]}, xm[4] = {x[0], x[1], x[2], x[3]};
      const double h = 1e-6;
      xp[j] += h, xm[j] -= h;
      double rp[4], rm[4];
      value(xp, rp), value(xm, rm);
      for (int k = 0; k < 4; ++k) J[4 * k + j] = (rp[k] - rm[k]) / (2 * h);
    }
  }

 private:
  // Only called when active(), so check_ is set.
  void value(const double* x, double* r) const {
    check_->outlineResiduals({{x[0], x[1], x[2]}, x[3]}, sides_, r);
    for (int k = 0; k < 4; ++k) r[k] *= w_;
  }
  const SphereHypothesisCheck* check_;
  unsigned sides_;
  double w_;
};

// The visible cap faces the camera: the centre lies beyond the surface points along their rays.
bool facesCamera(const Sphere& s, const Eigen::Vector3d& p) { return (p - s.center).dot(p) < 0; }

}  // namespace

namespace detail {

// Design effect of spatially correlated noise: variance of tile means of the whitened
// residuals against what independent points would give (1 = independent). The largest over
// three tile sizes is taken, since the sensor's correlation length is not known here.
double designEffect(const std::vector<double>& e, const std::vector<Eigen::Vector2i>& px) {
  const size_t n = e.size();
  if (n < 24) return 1.0;
  double mean = 0;
  for (double v : e) mean += v;
  mean /= static_cast<double>(n);
  double var = 0;
  for (double v : e) var += (v - mean) * (v - mean);
  var /= static_cast<double>(n - 1);
  if (!(var > 0)) return 1.0;
  int x0 = px[0].x(), y0 = px[0].y(), x1 = x0, y1 = y0;
  for (const auto& p : px)
    x0 = std::min(x0, p.x()), y0 = std::min(y0, p.y()), x1 = std::max(x1, p.x()), y1 = std::max(y1, p.y());
  double worst = 1.0;
  std::vector<std::pair<double, int>> tiles;
  for (int tile : {4, 8, 16}) {
    const int tw = (x1 - x0) / tile + 1, th = (y1 - y0) / tile + 1;
    tiles.assign(static_cast<size_t>(tw) * th, {0.0, 0});
    for (size_t i = 0; i < n; ++i) {
      auto& t = tiles[static_cast<size_t>((px[i].y() - y0) / tile) * tw + (px[i].x() - x0) / tile];
      t.first += e[i] - mean;
      t.second += 1;
    }
    double acc = 0, m_sum = 0;
    int used = 0;
    for (const auto& t : tiles) {
      if (t.second < 2) continue;
      const double tm = t.first / t.second;
      acc += t.second * tm * tm;  // E = var under independence
      m_sum += t.second;
      ++used;
    }
    if (used < 6) continue;
    const double vif = acc / (used * var);
    worst = std::max(worst, std::min(vif, m_sum / used));
  }
  return worst;
}

}  // namespace detail

using detail::designEffect;

namespace {

// What every phase of one fit shares: the points, the options, each usable point's noise and
// inlier threshold, and the residual, inlier and cost rules.
struct FitProblem {
  FitProblem(const std::vector<Eigen::Vector3d>& points, const SphereFitOptions& options)
      : pts(points), o(options), along_ray(options.residual == SphereResidual::kAlongRay), sigma(points.size(), 1.0),
        thr(points.size(), 0.0), rays(along_ray ? points.size() : 0) {
    for (size_t i = 0; i < pts.size(); ++i)
      if (usable(pts[i])) finite.push_back(static_cast<int>(i));
    for (int i : finite) {
      const double z = pts[static_cast<size_t>(i)].z();
      if (along_ray) rays[static_cast<size_t>(i)] = PointRay(pts[static_cast<size_t>(i)]);
      sigma[static_cast<size_t>(i)] = along_ray ? o.depth_noise.sigma(z) : o.point_noise_m;
      thr[static_cast<size_t>(i)] = o.inlier_sigmas * sigma[static_cast<size_t>(i)] + o.inlier_floor_m;
    }
  }
  // A usable point: finite, and in front of the camera when residuals run along its rays.
  bool usable(const Eigen::Vector3d& p) const { return p.allFinite() && (!along_ray || p.z() > 0); }
  // The visible cap faces the camera; a viewpoint-free cloud has no such constraint.
  bool faces(const Sphere& s, int i) const { return !along_ray || facesCamera(s, pts[static_cast<size_t>(i)]); }
  // Point i's residual for x = (cx, cy, cz, r), with its Jacobian when J is given.
  double residual(const double* x, int i, double* J) const {
    const size_t k = static_cast<size_t>(i);
    return along_ray ? rayResidual(pts[k], rays[k], x, J) : orthogonalResidual(pts[k], x, J);
  }
  double residual(const Sphere& s, int i) const {
    const double x[4] = {s.center.x(), s.center.y(), s.center.z(), s.radius};
    return residual(x, i, nullptr);
  }
  std::vector<int> selectInliers(const Sphere& s) const {
    std::vector<int> in;
    for (int i : finite)
      if (std::abs(residual(s, i)) < thr[static_cast<size_t>(i)] && faces(s, i)) in.push_back(i);
    return in;
  }
  // Truncated quadratic (MSAC) cost of a hypothesis, in thresholds: a point contributes its
  // squared residual up to the inlier threshold, 1 beyond it. Unlike a count of inliers it
  // prefers the sphere that fits its points closely over one that merely reaches more of them
  // (a bigger sphere through the canopy that touches the fruit). Stops early past `stop`.
  double msac(const Sphere& s, const std::vector<int>& set, double stop) const {
    double cost = 0;
    for (int i : set) {
      cost += msacTerm(i, residual(s, i), faces(s, i));
      if (cost >= stop) break;
    }
    return cost;
  }
  // Point i's share of that cost, given its residual and whether the sphere faces it.
  double msacTerm(int i, double r, bool facing) const {
    const double t = thr[static_cast<size_t>(i)];
    return facing ? std::min(r * r, t * t) / (t * t) : 1.0;
  }
  // At most o.max_solver_points of in, evenly strided.
  std::vector<int> strided(const std::vector<int>& in) const {
    std::vector<int> u;
    const size_t step = std::max<size_t>(1, (in.size() + o.max_solver_points - 1) / o.max_solver_points);
    for (size_t k = 0; k < in.size(); k += step) u.push_back(in[k]);
    return u;
  }

  const std::vector<Eigen::Vector3d>& pts;
  const SphereFitOptions& o;
  const bool along_ray;
  std::vector<int> finite;
  std::vector<double> sigma, thr;
  std::vector<PointRay> rays;  // kAlongRay: each usable point's ray
};

// Every inlier's whitened ray residual in one Ceres cost block (one block instead of one per
// point: a tenth of the solver's set-up time), with the Huber loss folded into each residual
// as psi = sign(r) sqrt(rho(r^2)), so that sum psi^2 is exactly the Huber objective. The
// points, rays and noise are the fit's own (P outlives the Ceres problem that owns this).
class InlierResiduals : public ceres::CostFunction {
 public:
  InlierResiduals(const FitProblem& P, std::vector<int> used, double huber) : P_(P), used_(std::move(used)), d_(huber) {
    set_num_residuals(static_cast<int>(used_.size()));
    mutable_parameter_block_sizes()->push_back(4);
  }
  bool Evaluate(double const* const* x, double* residual, double** jacobian) const override {
    const bool want_j = jacobian && jacobian[0];
    for (size_t k = 0; k < used_.size(); ++k)
      residual[k] = evaluateOne(k, x[0], want_j ? jacobian[0] + 4 * k : nullptr);
    return true;
  }
  // The residuals at x into r and, when J is given, their Jacobian column-major into J with
  // leading dimension ld (TinySolver's layout, the residuals first of a longer problem).
  void evaluateColumns(const double* x, double* r, double* J, int ld) const {
    double row[4];
    for (size_t k = 0; k < used_.size(); ++k) {
      r[k] = evaluateOne(k, x, J ? row : nullptr);
      if (J)
        for (int j = 0; j < 4; ++j) J[static_cast<size_t>(j) * ld + k] = row[j];
    }
  }
  // J^T psi at x: the gradient of the cost (half the sum of the psi squared).
  Eigen::Vector4d gradient(const double* x) const {
    Eigen::Vector4d g = Eigen::Vector4d::Zero();
    for (size_t k = 0; k < used_.size(); ++k) {
      Eigen::Vector4d row;
      g += evaluateOne(k, x, row.data()) * row;
    }
    return g;
  }
  // J^T J of these residuals at x, the information the covariance inverts (what
  // ceres::Covariance would assemble, without its general sparse machinery: 4 parameters).
  // With axis, also J^T h into shape, h the residuals' response to a flattening about it: a
  // surface moved inward by b (n.axis)^2 along its normal n (SphereFitOptions::flattening_rms)
  // changes point k's residual as the radius would there, by -(n.axis)^2 b d/dr.
  Eigen::Matrix4d information(const double* x, const Eigen::Vector3d* axis = nullptr,
                              Eigen::Vector4d* shape = nullptr) const {
    Eigen::Matrix4d H = Eigen::Matrix4d::Zero();
    if (shape) shape->setZero();
    const Eigen::Vector3d c(x[0], x[1], x[2]);
    for (size_t k = 0; k < used_.size(); ++k) {
      Eigen::Vector4d row;
      evaluateOne(k, x, row.data());
      H += row * row.transpose();
      if (axis && shape) {
        const Eigen::Vector3d d = P_.pts[static_cast<size_t>(used_[k])] - c;
        const double n2 = d.squaredNorm(), along = d.dot(*axis);
        if (n2 > 0) *shape -= row * (row[3] * along * along / n2);
      }
    }
    return H;
  }
  size_t size() const { return used_.size(); }
  int point(size_t k) const { return used_[k]; }  // the k-th used point's index in P.pts
  // Residual psi_k of the k-th used point and, when row is given, its row of the Jacobian.
  double evaluateOne(size_t k, const double* x, double* row) const {
    const int i = used_[k];
    const double w = 1.0 / P_.sigma[static_cast<size_t>(i)];
    double J[4];
    const double r = P_.residual(x, i, row ? J : nullptr) * w;
    double dpsi;
    const double psi = detail::huberFolded(r, d_, &dpsi);
    if (row)
      for (int j = 0; j < 4; ++j) row[j] = dpsi * J[j] * w;
    return psi;
  }

 private:
  const FitProblem& P_;
  std::vector<int> used_;
  double d_;
};

// The polish with the radius free as ceres::TinySolver's problem (a dense Levenberg-Marquardt
// for a handful of parameters; the general solver's set-up costs more than its arithmetic
// here): the inliers' Huber-folded whitened residuals, the radius prior when on, the outline
// term when active; the Jacobian column-major, NumResiduals() x 4.
struct FreePolish {
  using Scalar = double;
  enum { NUM_RESIDUALS = Eigen::Dynamic, NUM_PARAMETERS = 4 };
  const InlierResiduals& points;
  const RadiusPrior* prior;     // null: off
  const OutlineTerm* outline;   // null: off
  int NumResiduals() const { return points.num_residuals() + (prior ? 1 : 0) + (outline ? 4 : 0); }
  bool operator()(const double* x, double* r, double* J) const {
    const int n = NumResiduals(), np = points.num_residuals();
    points.evaluateColumns(x, r, J, n);
    int k = np;
    if (prior) {
      double jr[4];
      double* jp[1] = {jr};
      const double* params[1] = {x};
      prior->Evaluate(params, r + k, J ? jp : nullptr);
      if (J)
        for (int j = 0; j < 4; ++j) J[j * n + k] = jr[j];
      ++k;
    }
    if (outline) {
      double jo[16];
      outline->evaluate(x, r + k, J ? jo : nullptr);
      if (J)
        for (int q = 0; q < 4; ++q)
          for (int j = 0; j < 4; ++j) J[j * n + k + q] = jo[4 * q + j];
    }
    return true;
  }
};

// The outline term's weight against the points as the solver counts them: n_used whitened
// residuals stand for n_inliers points worth n_inliers / design_effect independent ones.
double outlineShare(double design_effect, size_t n_used, size_t n_inliers) {
  return design_effect * static_cast<double>(n_used) / static_cast<double>(std::max<size_t>(1, n_inliers));
}

// The design effect of the noise on sphere s's inliers (designEffect); 1 without pixels.
double designEffectAt(const FitProblem& P, const Sphere& s, const std::vector<Eigen::Vector2i>* pixels) {
  if (!pixels) return 1.0;
  const std::vector<int> in = P.selectInliers(s);
  if (in.size() < 24) return 1.0;
  std::vector<double> e;
  std::vector<Eigen::Vector2i> px;
  for (int i : in) {
    e.push_back(P.residual(s, i) / P.sigma[static_cast<size_t>(i)]);
    px.push_back((*pixels)[static_cast<size_t>(i)]);
  }
  return designEffect(e, px);
}

// Phase 1: RANSAC over minimal spheres, radius-constrained, scored (MSAC) on a fixed subsample
// of the pool (sample_from, else every usable point), then the algebraic refit on the winner's
// inliers when its robust cost is lower. False, with res's status and reason, when no
// hypothesis passes.
bool hypothesis(const FitProblem& P, const SphereHypothesisCheck* check, const std::vector<int>* sample_from,
                const std::vector<Sphere>* seeds, const std::vector<Eigen::Vector2i>* pixels, SphereFitResult& res,
                Sphere* best, std::vector<int>* inliers, double* design_effect) {
  const SphereFitOptions& o = P.o;
  std::vector<int> pool;  // where RANSAC samples and scores
  if (sample_from) {
    for (int i : *sample_from)
      if (i >= 0 && static_cast<size_t>(i) < P.pts.size() && P.usable(P.pts[static_cast<size_t>(i)])) pool.push_back(i);
  } else {
    pool = P.finite;
  }
  if (static_cast<int>(pool.size()) < o.min_points) {
    res.status = SphereFitStatus::too_few_points;
    res.reason = std::to_string(pool.size()) + " points to sample from (need " + std::to_string(o.min_points) + ")";
    return false;
  }
  std::vector<int> score_set;
  const size_t stride = std::max<size_t>(1, pool.size() / static_cast<size_t>(o.ransac_score_points));
  for (size_t k = 0; k < pool.size(); k += stride) score_set.push_back(pool[k]);
  // A hypothesis' cost: MSAC over the score set plus the check's outline term, in the same units
  // (a whitened residual e costs e^2 / 9 = (e / 3 sigma)^2) and weighted as the score set's
  // points stand for the pool, worth pool / design effect independent points. The design effect
  // comes from the first admitted hypothesis (a seed's, where there are seeds).
  double D = 1;
  bool have_d = false;
  auto outlineCost = [&](const Sphere& s) {
    if (!check) return 0.0;
    double out[4];
    check->outlineResiduals(s, check->outlineSides(s), out);
    const double sum = out[0] * out[0] + out[1] * out[1] + out[2] * out[2] + out[3] * out[3];
    return sum > 0 ? outlineShare(D, score_set.size(), pool.size()) * sum / 9 : 0.0;
  };
  double best_cost = std::numeric_limits<double>::infinity();
  auto consider = [&](const Sphere& s) {
    double cost = P.msac(s, score_set, best_cost);
    if (cost >= best_cost) return;
    cost += outlineCost(s);
    // The image check costs more than scoring: only a would-be winner is vetted.
    if (cost >= best_cost || (check && !check->admits(s))) return;
    if (!have_d) {  // once, and only where the check has an outline term
      have_d = true;
      if (check && check->outlineSides(s) != 0u) {
        D = designEffectAt(P, s, pixels);
        cost = P.msac(s, score_set, kInf) + outlineCost(s);
      }
    }
    best_cost = cost, *best = s;
  };
  // The caller's hypotheses (from the image: the silhouette's size at the depth's range) compete
  // on the same terms as RANSAC's: where the points are few or their noise is correlated, the
  // minimal samples may never draw a sphere that passes the image checks.
  if (seeds)
    for (const Sphere& s : *seeds)
      if (s.center.allFinite() && s.radius >= o.min_radius_m && s.radius <= o.max_radius_m) consider(s);
  Rng rng(o.seed);
  for (int it = 0; it < o.ransac_iterations; ++it) {
    int sample[4];
    for (int n = 0; n < 4;) {  // four distinct points
      const int i = pool[static_cast<size_t>(rng.uniform() * pool.size())];
      if (std::find(sample, sample + n, i) == sample + n) sample[n++] = i;
    }
    Sphere s;
    if (!algebraicFit(P.pts, sample, 4, &s)) continue;
    if (s.radius < 0.9 * o.min_radius_m || s.radius > 1.1 * o.max_radius_m) continue;
    bool facing = true;
    for (int i : sample) facing &= P.faces(s, i);
    if (!facing) continue;
    consider(s);
  }
  if (!std::isfinite(best_cost)) {
    res.status = check ? SphereFitStatus::inconsistent : SphereFitStatus::degenerate;
    res.reason =
        check ? "no sphere with a plausible radius, facing the camera and passing the image checks, fits the points"
              : "no sphere with a plausible radius facing the camera fits the points";
    return false;
  }
  *inliers = P.selectInliers(*best);
  Sphere alg;
  if (fitSphereAlgebraic(P.pts, *inliers, &alg) && alg.radius > 0.9 * o.min_radius_m &&
      alg.radius < 1.1 * o.max_radius_m && (!check || check->admits(alg))) {
    // The refit replaces the winner when its robust cost is lower, not when it has more inliers.
    if (P.msac(alg, score_set, kInf) + outlineCost(alg) <= best_cost) *best = alg, *inliers = P.selectInliers(alg);
  }
  *design_effect = D;
  return true;
}

// Phase 2: inlier re-selection alternated with a fast robust Gauss-Newton (IRLS, Huber
// weights, radius clamped to its bounds) from the hypothesis; returns (cx, cy, cz, r).
Eigen::Vector4d robustRefit(const FitProblem& P, const Sphere& best, const SphereHypothesisCheck* check,
                            double outline_weight, std::vector<int>& inliers, unsigned* outline_sides) {
  const SphereFitOptions& o = P.o;
  Eigen::Vector4d x(best.center.x(), best.center.y(), best.center.z(),
                    std::clamp(best.radius, o.min_radius_m, o.max_radius_m));
  for (int round = 0; round < o.refine_rounds && static_cast<int>(inliers.size()) >= o.min_points; ++round) {
    const std::vector<int> u = P.strided(inliers);
    const unsigned sides = check ? check->outlineSides({x.head<3>(), x[3]}) : 0u;
    if (outline_sides) *outline_sides = sides;
    const OutlineTerm outline(check, sides, outlineShare(outline_weight, u.size(), inliers.size()));
    for (int it = 0; it < 6; ++it) {
      Eigen::Matrix4d H = Eigen::Matrix4d::Zero();
      Eigen::Vector4d g = Eigen::Vector4d::Zero();
      for (int i : u) {
        const double w = 1.0 / P.sigma[static_cast<size_t>(i)];
        Eigen::Vector4d J;
        const double r = P.residual(x.data(), i, J.data()) * w;
        J *= w;
        const double hw = std::abs(r) <= o.huber_sigmas ? 1.0 : o.huber_sigmas / std::abs(r);
        H += hw * J * J.transpose();
        g += hw * J * r;
      }
      if (o.prior_sigma_m > 0) {
        const double w = 1.0 / o.prior_sigma_m;
        H(3, 3) += w * w;
        g[3] += w * w * (x[3] - o.prior_radius_m);
      }
      if (outline.active()) outline.addNormalEquations(x.data(), H, g);
      const Eigen::Vector4d dx = H.ldlt().solve(-g);
      if (!dx.allFinite()) break;
      x += dx;
      x[3] = std::clamp(x[3], o.min_radius_m, o.max_radius_m);
      if (dx.head<3>().norm() < 1e-6 && std::abs(dx[3]) < 1e-6) break;
    }
    std::vector<int> next = P.selectInliers({x.head<3>(), x[3]});
    const bool same = next == inliers;
    inliers.swap(next);
    if (same) break;
  }
  return x;
}

// The covariance of the polished problem, scaled to the data and floored for error common to
// the whole fruit (res.covariance and the sigmas); false when the problem is rank-deficient.
// information: J^T J of the polished problem at its solution (every block: the inliers Ceres
// saw and the radius prior); e: the inliers' whitened residuals; n_used: the points Ceres saw;
// shape: J^T h of a flattening (InlierResiduals::information), null when not modelled.
bool addCovariance(const FitProblem& P, const Eigen::Matrix4d& information, size_t n_used, const std::vector<double>& e,
                   const std::vector<Eigen::Vector2i>* pixels, const Eigen::Vector4d* shape, SphereFitResult& res) {
  const SphereFitOptions& o = P.o;
  Eigen::Matrix4d C;
  if (!detail::pseudoInverse(information, &C)) return false;
  // Residual scale: robust (MAD) spread of the whitened residuals, since the noise model may
  // not match this sensor; then the design effect of spatially correlated noise, and the
  // ratio of solver points to inliers (Ceres saw a strided subset).
  std::vector<double> a(e.size());
  for (size_t k = 0; k < e.size(); ++k) a[k] = std::abs(e[k]);
  const double scale = detail::madScale(std::move(a));
  if (pixels && pixels->size() == P.pts.size()) {
    std::vector<Eigen::Vector2i> px;
    for (int i : res.inliers) px.push_back((*pixels)[static_cast<size_t>(i)]);
    res.design_effect = designEffect(e, px);
  }
  const double subsample = static_cast<double>(n_used) / res.n_inliers;
  res.covariance = C * (scale * scale * subsample * res.design_effect);
  // Error common to the whole fruit (correlated stereo matching error, depth bias, lens
  // model error) does not average out over its points: a floor of common_error_fraction
  // times the depth noise at the centre, on every axis and on the radius.
  const double zc = std::max(res.sphere.center.z(), 0.0);
  const double floor_sigma = o.common_error_fraction * (P.along_ray ? o.depth_noise.sigma(zc) : o.point_noise_m);
  res.covariance.diagonal().array() += floor_sigma * floor_sigma;
  // The fruit's unknown flattening (SphereFitOptions::flattening_rms): the least-squares
  // response of (c, r) to the shape's change of the residuals, C J^T h per metre of it, times
  // its rms at this radius. Not scaled by the noise: the shape error does not average out.
  if (shape) {
    const Eigen::Vector4d response = C * *shape;
    const double f = o.flattening_rms * res.sphere.radius;
    res.shape_spread = (f * f) * response * response.transpose();
    res.covariance += res.shape_spread;
  }
  res.setSigmasFromCovariance();
  return true;
}

// SphereFitOptions::jackknife_sectors: the variance of (cx, cy, cz, r) over the fit repeated
// with each group of inliers left out (delete-a-group jackknife, (G - 1) / G times the sum of
// squared deviations from the groups' mean), for three groupings (sectors about the centre,
// the same turned by half a sector, rings); each entry the largest of the three. Each
// repetition is one Gauss-Newton step from the solution x on the same problem less the group:
// dx = -(H - H_g)^-1 (g - g_g), H and g summed over the polish's own residuals (the used inliers,
// Huber-weighted), the radius prior and the outline term, H_g and g_g over the group only.
// A group whose removal leaves the problem rank-deficient is skipped.
Eigen::Vector4d jackknifeVariance(const FitProblem& P, const InlierResiduals& points, const double* x,
                                  const RadiusPrior* prior, const OutlineTerm* outline) {
  const int sectors = P.o.jackknife_sectors;
  constexpr int kRings = 3;
  const int groups[3] = {sectors, sectors, kRings};
  std::vector<Eigen::Matrix4d> Hg(static_cast<size_t>(2 * sectors + kRings), Eigen::Matrix4d::Zero());
  std::vector<Eigen::Vector4d> gg(Hg.size(), Eigen::Vector4d::Zero());
  std::vector<int> count(Hg.size(), 0);
  Eigen::Matrix4d H = Eigen::Matrix4d::Zero();
  Eigen::Vector4d g = Eigen::Vector4d::Zero();
  const Eigen::Vector3d c(x[0], x[1], x[2]);
  constexpr double kPi = 3.14159265358979323846;
  const double r2 = x[3] * x[3];
  for (size_t k = 0; k < points.size(); ++k) {
    const Eigen::Vector3d d = P.pts[static_cast<size_t>(points.point(k))] - c;
    const double turn = (std::atan2(d.y(), d.x()) + kPi) / (2 * kPi);  // 0..1 about the centre
    const double rho2 = (d.x() * d.x() + d.y() * d.y()) / r2;          // 0 at the centre's ray
    const double turned = turn + 0.5 / sectors < 1 ? turn + 0.5 / sectors : turn + 0.5 / sectors - 1;
    const int group[3] = {std::min(sectors - 1, static_cast<int>(turn * sectors)),
                          sectors + std::min(sectors - 1, static_cast<int>(turned * sectors)),
                          2 * sectors + std::min(kRings - 1, static_cast<int>(rho2 * kRings))};
    Eigen::Vector4d row;
    const double psi = points.evaluateOne(k, x, row.data());
    const Eigen::Matrix4d h = row * row.transpose();
    for (const int q : group) Hg[static_cast<size_t>(q)] += h, gg[static_cast<size_t>(q)] += psi * row, ++count[q];
  }
  for (int k = 0; k < sectors; ++k)
    H += Hg[static_cast<size_t>(k)], g += gg[static_cast<size_t>(k)];  // the sectors hold every point
  if (prior) {
    double r, J[4];
    double* jp[1] = {J};
    const double* params[1] = {x};
    prior->Evaluate(params, &r, jp);
    const Eigen::Map<const Eigen::Vector4d> row(J);
    H += row * row.transpose(), g += r * row;
  }
  if (outline) outline->addNormalEquations(x, H, g);
  Eigen::Vector4d variance = Eigen::Vector4d::Zero();
  for (int set = 0, first = 0; set < 3; first += groups[set], ++set) {
    std::vector<Eigen::Vector4d> shifts;
    for (int k = first; k < first + groups[set]; ++k) {
      if (count[k] == 0) continue;
      const Eigen::LDLT<Eigen::Matrix4d> ldlt(H - Hg[static_cast<size_t>(k)]);
      if (ldlt.info() != Eigen::Success || !ldlt.isPositive() || !(ldlt.vectorD().minCoeff() > 1e-12 * H.trace()))
        continue;
      const Eigen::Vector4d dx = ldlt.solve(-(g - gg[static_cast<size_t>(k)]));
      if (dx.allFinite()) shifts.push_back(dx);
    }
    if (shifts.size() < 2) continue;
    Eigen::Vector4d mean = Eigen::Vector4d::Zero();
    for (const auto& s : shifts) mean += s;
    mean /= static_cast<double>(shifts.size());
    Eigen::Vector4d v = Eigen::Vector4d::Zero();
    for (const auto& s : shifts) v += (s - mean).cwiseAbs2();
    const double n = static_cast<double>(shifts.size());
    variance = variance.cwiseMax(v * ((n - 1) / n));
  }
  return variance;
}

// Phase 3: Ceres polishes the sphere on the final inliers (strided), and the covariance of the
// same problem gives the sigmas. Fills res (sphere, inliers, residuals, covariance, status).
void ceresPolish(const FitProblem& P, const std::vector<int>& inliers, const Eigen::Vector4d& x,
                 const std::vector<Eigen::Vector2i>* pixels, const SphereHypothesisCheck* check, unsigned outline_sides,
                 double outline_weight, SphereFitResult& res) {
  const SphereFitOptions& o = P.o;
  double xc[4] = {x[0], x[1], x[2], x[3]};
  const std::vector<int> used = P.strided(inliers);
  InlierResiduals residuals(P, used, o.huber_sigmas);
  OutlineTerm outline(check, outline_sides, outlineShare(outline_weight, used.size(), inliers.size()));
  RadiusPrior prior(o.prior_radius_m, std::max(o.prior_sigma_m, 1e-300));
  // Unbounded first, by TinySolver (FreePolish): the refit's radius lies inside the bounds and
  // the polish nearly always moves it by micrometres (Ceres runs a projected line search on
  // every step of a bounded problem, and its general solver's set-up cost a quarter of the
  // polish: callgrind, given-box frames, 34.6 M -> 25.0 M instructions, the same tables to
  // 0.1). When the data pull the radius past a bound, the bounded solve crawls along it (25
  // iterations, unconverged); the constrained optimum is then found by Ceres with the radius
  // held on that bound, the centre free, and accepted where the cost still falls beyond the
  // bound (the KKT condition); otherwise the bounded problem is solved from the same start.
  enum class Radius { held, bounded };
  auto solve = [&](Radius mode, ceres::Solver::Summary* summary) {
    ceres::Problem::Options po;
    po.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;  // both live on this stack frame
    po.manifold_ownership = ceres::TAKE_OWNERSHIP;
    ceres::Problem problem(po);
    problem.AddResidualBlock(&residuals, nullptr, xc);
    if (o.prior_sigma_m > 0) problem.AddResidualBlock(&prior, nullptr, xc);
    if (outline.active()) problem.AddResidualBlock(&outline, nullptr, xc);
    if (mode == Radius::held) problem.SetManifold(xc, new ceres::SubsetManifold(4, {3}));
    if (mode == Radius::bounded) {
      problem.SetParameterLowerBound(xc, 3, o.min_radius_m);
      problem.SetParameterUpperBound(xc, 3, o.max_radius_m);
    }
    ceres::Solver::Options sopts;
    sopts.linear_solver_type = ceres::DENSE_QR;
    sopts.max_num_iterations = o.max_solver_iterations;
    sopts.logging_type = ceres::SILENT;
    sopts.num_threads = 1;
    *summary = ceres::Solver::Summary();
    ceres::Solve(sopts, &problem, summary);
  };
  ceres::Solver::Summary summary;
  bool usable = true;
  std::string message;
  int iterations = 0;
  {  // the radius free: TinySolver (Levenberg-Marquardt with Ceres' default tolerances)
    const FreePolish problem{residuals, o.prior_sigma_m > 0 ? &prior : nullptr, outline.active() ? &outline : nullptr};
    ceres::TinySolver<FreePolish> solver;
    solver.options.max_num_iterations = o.max_solver_iterations;
    Eigen::Vector4d xv(xc[0], xc[1], xc[2], xc[3]);
    iterations = solver.Solve(problem, &xv).iterations;
    usable = xv.allFinite();
    if (usable)
      std::copy(xv.data(), xv.data() + 4, xc);
    else
      message = "the free-radius step left the finite numbers";
  }
  if (!(xc[3] >= o.min_radius_m && xc[3] <= o.max_radius_m)) {
    const bool upper = xc[3] > o.max_radius_m;
    std::copy(x.data(), x.data() + 4, xc);
    xc[3] = upper ? o.max_radius_m : o.min_radius_m;
    solve(Radius::held, &summary);
    double g_r = residuals.gradient(xc)[3];
    if (outline.active()) {
      double r[4], J[16];
      outline.evaluate(xc, r, J);
      for (int k = 0; k < 4; ++k) g_r += r[k] * J[4 * k + 3];
    }
    if (o.prior_sigma_m > 0) g_r += (xc[3] - o.prior_radius_m) / (o.prior_sigma_m * o.prior_sigma_m);
    if (!summary.IsSolutionUsable() || !(upper ? g_r <= 0 : g_r >= 0)) {
      std::copy(x.data(), x.data() + 4, xc);
      solve(Radius::bounded, &summary);
    }
    usable = summary.IsSolutionUsable(), message = summary.message;
    iterations = static_cast<int>(summary.iterations.size());
  }
  res.solver_iterations = iterations;
  res.sphere = {{xc[0], xc[1], xc[2]}, xc[3]};
  if (outline.active()) res.outline_sides = outline_sides, res.outline_weight = outline_weight;
  // Every usable point's residual at the polished sphere, once: the inliers, their whitened
  // residuals and the robust cost (what selectInliers and msac give) all come from it.
  std::vector<double> e;
  double sq = 0, robust_cost = 0;
  for (int i : P.finite) {
    const double r = P.residual(xc, i, nullptr);
    const bool faces = P.faces(res.sphere, i);
    robust_cost += P.msacTerm(i, r, faces);
    if (std::abs(r) < P.thr[static_cast<size_t>(i)] && faces) {
      res.inliers.push_back(i);
      sq += r * r;
      e.push_back(r / P.sigma[static_cast<size_t>(i)]);
    }
  }
  res.n_inliers = static_cast<int>(res.inliers.size());
  res.inlier_ratio = static_cast<double>(res.n_inliers) / static_cast<double>(P.finite.size());
  if (!usable) {
    res.status = SphereFitStatus::not_converged;
    res.reason = "the polish did not converge: " + message;
    return;
  }
  if (res.n_inliers < o.min_points) {
    res.status = SphereFitStatus::too_few_points;
    res.reason = std::to_string(res.n_inliers) + " points agree with the refined sphere (need " +
                 std::to_string(o.min_points) + ")";
    return;
  }
  res.rms_residual_m = std::sqrt(sq / res.n_inliers);
  res.robust_cost = robust_cost;

  const bool flattened = P.along_ray && o.flattening_rms > 0;
  const Eigen::Vector3d axis = o.flattening_axis.normalized();
  Eigen::Vector4d shape = Eigen::Vector4d::Zero();
  Eigen::Matrix4d information = residuals.information(xc, flattened ? &axis : nullptr, &shape);
  if (o.prior_sigma_m > 0) information(3, 3) += 1.0 / (o.prior_sigma_m * o.prior_sigma_m);
  if (!addCovariance(P, information, used.size(), e, pixels, flattened ? &shape : nullptr, res)) {
    res.status = SphereFitStatus::degenerate;
    res.reason = "the points do not determine the sphere (rank-deficient covariance)";
    return;
  }
  if (check && !check->admits(res.sphere)) {
    res.status = SphereFitStatus::inconsistent;
    res.reason = "the refined sphere contradicts the image checks (box or free space)";
    return;
  }
  const double eps = 1e-5;
  if (res.sphere.radius <= o.min_radius_m + eps || res.sphere.radius >= o.max_radius_m - eps) {
    res.status = SphereFitStatus::radius_out_of_bounds;
    res.reason = "best radius is at the bound (" + std::to_string(res.sphere.radius * 1000) + " mm; bounds " +
                 std::to_string(o.min_radius_m * 1000) + ".." + std::to_string(o.max_radius_m * 1000) + " mm)";
    return;
  }
  res.status = SphereFitStatus::ok;
  if (o.jackknife_sectors > 0) {
    res.jackknife_variance = jackknifeVariance(P, residuals, xc, o.prior_sigma_m > 0 ? &prior : nullptr,
                                               outline.active() ? &outline : nullptr);
    res.covariance.diagonal() = res.covariance.diagonal().cwiseMax(res.jackknife_variance);
    res.setSigmasFromCovariance();
  }
}

// growToAdmit and shrinkToAdmit: the fit becomes `to` (status ok), the move joining the model
// spread and the covariance on every axis, not only the ray's: whatever made the fit the wrong
// size for the image (a flattened fruit's curvature, mixed depth at the outline, the canopy it
// grew into) may have moved it sideways too, by no less (measured: a zed2 fruit 72 % hidden,
// 10.9 mm off across the ray).
void resizedTo(const Sphere& to, SphereFitResult& res) {
  const double c2 = (to.center - res.sphere.center).squaredNorm(), r2 = std::pow(to.radius - res.sphere.radius, 2);
  const Eigen::Vector4d spread(c2, c2, c2, r2);
  res.model_spread.diagonal() += spread;
  res.covariance.diagonal() += spread;
  res.setSigmasFromCovariance();
  res.sphere = to;
  res.status = SphereFitStatus::ok;
  res.reason.clear();
}

}  // namespace

bool growToAdmit(const SphereHypothesisCheck& check, double max_sigmas, double max_radius_m, SphereFitResult& res) {
  if (!(max_sigmas >= 0 && max_sigmas <= 10))
    throw Error("growToAdmit: max_sigmas must be in 0..10 (0 = off), got " + std::to_string(max_sigmas));
  if (!(max_radius_m > 0)) throw Error("growToAdmit: max_radius_m must be positive");
  const double sigma = res.radius_sigma_m;
  if (!(max_sigmas > 0) || !(sigma > 0) || !res.sphere.center.allFinite()) return false;
  for (int step = 1; step <= static_cast<int>(4 * max_sigmas); ++step) {
    const double radius = res.sphere.radius + 0.25 * step * sigma;
    if (radius >= max_radius_m) return false;
    const Sphere grown = withFrontKept(res.sphere, radius);
    if (!check.admits(grown)) continue;
    resizedTo(grown, res);
    return true;
  }
  return false;
}

bool shrinkToAdmit(const SphereHypothesisCheck& check, double min_share, double min_radius_m, SphereFitResult& res) {
  if (!(min_share > 0 && min_share < 1))
    throw Error("shrinkToAdmit: min_share must be in (0, 1), got " + std::to_string(min_share));
  if (!(min_radius_m > 0)) throw Error("shrinkToAdmit: min_radius_m must be positive");
  const Sphere from = res.sphere;
  if (!from.center.allFinite() || !(from.radius > 0) || !std::isfinite(from.radius)) return false;
  constexpr double kStep = 0.02;  // of the radius
  for (int step = 1; 1 - kStep * step >= min_share - 1e-12; ++step) {
    const double radius = from.radius * (1 - kStep * step);
    if (radius < min_radius_m) return false;
    const Sphere shrunk = withFrontKept(from, radius);
    if (!check.admits(shrunk)) continue;
    resizedTo(shrunk, res);
    return true;
  }
  return false;
}

// The phases: hypothesis (RANSAC + algebraic refit), robust refit (IRLS with inlier
// re-selection), Ceres polish with the covariance.
SphereFitResult fitSphere(const std::vector<Eigen::Vector3d>& pts, const SphereFitOptions& o,
                          const std::vector<Eigen::Vector2i>* pixels, const SphereHypothesisCheck* check,
                          const std::vector<int>* sample_from, const std::vector<Sphere>* seeds) {
  SphereFitResult res;
  res.n_points = static_cast<int>(pts.size());
  std::string why;
  if (!o.IsValid(&why)) throw Error("sphere fit options: " + why);  // bad options are the caller's error
  if (pixels && pixels->size() != pts.size())
    throw Error("sphere fit: " + std::to_string(pixels->size()) + " pixels for " + std::to_string(pts.size()) +
                " points (expected one per point)");
  const FitProblem P(pts, o);
  if (static_cast<int>(P.finite.size()) < o.min_points) {
    res.status = SphereFitStatus::too_few_points;
    res.reason = std::to_string(P.finite.size()) + " valid points (need " + std::to_string(o.min_points) + ")";
    return res;
  }
  Sphere best;
  std::vector<int> inliers;
  // outline_weight: how much the points' noise is shared between neighbours, from the hypothesis'
  // inliers; the weight of the image's outline term against them (correlated depth is worth fewer points).
  double outline_weight = 1;
  if (!hypothesis(P, check, sample_from, seeds, pixels, res, &best, &inliers, &outline_weight)) return res;
  res.hypothesis_admitted = true;
  unsigned outline_sides = 0;
  const Eigen::Vector4d x = robustRefit(P, best, check, outline_weight, inliers, &outline_sides);
  if (static_cast<int>(inliers.size()) < o.min_points) {
    res.status = SphereFitStatus::too_few_points;
    res.sphere = {x.head<3>(), x[3]};
    res.n_inliers = static_cast<int>(inliers.size());
    res.reason = std::to_string(res.n_inliers) + " points agree with the best sphere (need " +
                 std::to_string(o.min_points) + ")";
    return res;
  }
  ceresPolish(P, inliers, x, pixels, check, outline_sides, outline_weight, res);
  return res;
}

}  // namespace pomona::fit
