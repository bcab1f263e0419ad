// The tracker's noise estimated from the campaign (calib/variance.hpp): redundancy numbers of
// the bundle's points, Helmert steps of the radial and transverse components, the iteration
// with the bundle (and its outlier rejection), the repeatability and the global test.
#include "calib/variance.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include <Eigen/Eigenvalues>

#include "core/decompositions.hpp"

namespace pdcal {
namespace detail {

namespace {

// The whitened Jacobian rows of one point over [pose (6), free errors], and its geometry.
struct PointRows {
  Eigen::MatrixXd Jw;  // 3 x (6 + nf)
  Vec3 v, u;           // residual (predicted - measured, mm), line of sight
  double d = 0;
  double own_r = 0, own_t = 0;  // the point's own variance (its sigma column) along u and across (mean of two)
};

std::vector<PointRows> point_rows(const BundleInput& in, const BundleOutput& out) {
  KinematicsOptions ko;
  ko.model = in.model;
  ko.check_limits = false;
  const Kinematics kin(*in.mechanism, out.e, ko);
  const Eigen::Index nf = static_cast<Eigen::Index>(in.free.size());
  std::vector<PointRows> rows;
  for (const BundleConfig& c : in.configs) {
    Kinematics::FkResult fk;
    const KinStatus st = kin.fk_solve(c.q, &c.X0, &fk);
    if (!st.ok()) throw Error("identify config " + std::to_string(c.config) + ": forward kinematics failed: " + st.message());
    const ExactSensitivity s = exact_sensitivity(in.mechanism->nominal(), out.e, fk.X, c.q, in.model);
    const Eigen::Matrix<double, 9, 6 + kNumErrors> J = point_jacobian(s, in.layout, out.base_to_tracker);
    for (std::size_t i = 0; i < c.repeats.size(); ++i)
      for (int k = 0; k < 3; ++k) {
        const Mat3& rep = c.repeats[i];
        if (!rep.col(k).allFinite()) continue;
        PointRows pr;
        const Vec3 m = rep.col(k);
        Eigen::MatrixXd Jk(3, 6 + nf);
        Jk.leftCols<6>() = J.block<3, 6>(3 * k, 0);
        for (Eigen::Index f = 0; f < nf; ++f) Jk.col(6 + f) = J.block<3, 1>(3 * k, 6 + in.free[static_cast<std::size_t>(f)]);
        const Vec3 own = c.sigma(i, k);
        pr.Jw = point_whitening(in.options.noise, m, own) * Jk;
        pr.v = out.base_to_tracker * (s.P + s.R * in.layout.col(k)) - m;
        pr.d = m.norm();
        pr.u = m / pr.d;
        if (own.allFinite()) {
          pr.own_r = pr.u.dot(own.cwiseAbs2().asDiagonal() * pr.u);
          pr.own_t = 0.5 * std::max(0.0, own.squaredNorm() - pr.own_r);
        }
        rows.push_back(pr);
      }
  }
  return rows;
}

// (N)^-1 with its columns equilibrated (mm against rad over metres of lever); the eigen
// decomposition drops directions the data do not determine (the hat matrix stays a projector).
Eigen::MatrixXd scaled_inverse(const Eigen::MatrixXd& N) {
  const Eigen::VectorXd dg = N.diagonal().cwiseMax(1e-300).cwiseSqrt().cwiseInverse();
  const Eigen::MatrixXd S = dg.asDiagonal() * N * dg.asDiagonal();
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(S);
  const Eigen::VectorXd ev = es.eigenvalues();
  const double tol = ev.maxCoeff() * 1e-12;
  Eigen::VectorXd inv = Eigen::VectorXd::Zero(ev.size());
  for (Eigen::Index i = 0; i < ev.size(); ++i)
    if (ev[i] > tol) inv[i] = 1.0 / ev[i];
  return dg.asDiagonal() * (es.eigenvectors() * inv.asDiagonal() * es.eigenvectors().transpose()) * dg.asDiagonal();
}

// One component's pseudo-observations: distance, squared residual, redundancy.
struct Component {
  std::vector<double> d, y, r;
  double redundancy() const {
    double s = 0;
    for (double x : r) s += x;
    return s;
  }
};

// The scale f^2 of the shape (a, b) with the datasheet (a0, b0) as a prior of kPriorDof dof.
double helmert_scale2(const Component& c, double a, double b, double a0, double b0) {
  double num = 0, prior = 0;
  for (std::size_t i = 0; i < c.d.size(); ++i) {
    const double s = a + b * c.d[i] / 1000.0, s0 = a0 + b0 * c.d[i] / 1000.0;
    num += c.y[i] / (s * s);
    prior += s0 * s0 / (s * s);
  }
  prior /= std::max<std::size_t>(1, c.d.size());
  return (num + kPriorDof * prior) / (c.redundancy() + kPriorDof);
}

// Weighted least squares of y_i = r_i (a + b d_i)^2 (weights 1 / (r_i s_i^4) at the current
// shape: the Helmert estimate when b is held), Gauss-Newton on (a, b); false when it does not
// give a positive a and a non-negative b.
bool fit_per_metre(const Component& c, double* a, double* b) {
  const double a_cur = *a, b_cur = *b;
  double A = *a, B = *b;
  for (int it = 0; it < 20; ++it) {
    Eigen::Matrix2d N = Eigen::Matrix2d::Zero();
    Eigen::Vector2d g = Eigen::Vector2d::Zero();
    for (std::size_t i = 0; i < c.d.size(); ++i) {
      if (!(c.r[i] > 1e-6)) continue;
      const double dm = c.d[i] / 1000.0, s = a_cur + b_cur * dm, w = 1.0 / (c.r[i] * s * s * s * s);
      const double sig = A + B * dm;
      const Eigen::Vector2d jac(2 * c.r[i] * sig, 2 * c.r[i] * sig * dm);
      N += w * jac * jac.transpose();
      g += w * jac * (c.y[i] - c.r[i] * sig * sig);
    }
    const Eigen::Vector2d step = N.ldlt().solve(g);
    if (!step.allFinite()) return false;
    A += step[0];
    B += step[1];
    if (step.norm() < 1e-12) break;
  }
  if (!(A > 0) || !(B >= 0) || !std::isfinite(A) || !std::isfinite(B)) return false;
  *a = A;
  *b = B;
  return true;
}

// The new (a, b) of one component.
void estimate_component(const Component& c, double a0, double b0, double* a, double* b, bool* per_metre) {
  double dmin = 1e300, dmax = 0;
  for (double d : c.d) {
    dmin = std::min(dmin, d);
    dmax = std::max(dmax, d);
  }
  double A = *a, B = *b;
  if (dmax >= 1.5 * dmin && c.redundancy() >= 100 && fit_per_metre(c, &A, &B)) {
    *a = A;
    *b = B;
    *per_metre = true;
    return;
  }
  const double f = std::sqrt(helmert_scale2(c, *a, *b, a0, b0));
  *a *= f;
  *b *= f;
}

}  // namespace

std::vector<PointPart> point_parts(const BundleInput& in, const BundleOutput& out) {
  const std::vector<PointRows> rows = point_rows(in, out);
  const Eigen::Index nu = 6 + static_cast<Eigen::Index>(in.free.size());
  Eigen::MatrixXd N = Eigen::MatrixXd::Zero(nu, nu);
  for (const PointRows& r : rows) N.noalias() += r.Jw.transpose() * r.Jw;
  const ErrorPrior& prior = in.options.prior;
  for (std::size_t f = 0; f < in.free.size(); ++f) {
    const double s = prior.sigma[in.free[f]];
    if (s > 0) N(6 + static_cast<Eigen::Index>(f), 6 + static_cast<Eigen::Index>(f)) += 1.0 / (s * s);
  }
  const Eigen::MatrixXd C = scaled_inverse(N);
  std::vector<PointPart> parts;
  parts.reserve(rows.size());
  for (const PointRows& r : rows) {
    const Mat3 h = r.Jw * C * r.Jw.transpose();  // the point's block of the hat matrix (whitened)
    const double hr = r.u.dot(h * r.u);           // W is symmetric with eigenvector u: u is also radial there
    PointPart p;
    p.d = r.d;
    const double yr = std::pow(r.u.dot(r.v), 2);
    p.rr = std::max(0.0, 1.0 - hr);
    p.rt = std::max(0.0, 2.0 - (h.trace() - hr));
    // The components' share: less what the points' own uncertainties explain (E y = r (s^2 + own^2)).
    p.yr = std::max(0.0, yr - p.rr * r.own_r);
    p.yt = std::max(0.0, r.v.squaredNorm() - yr - p.rt * r.own_t);
    parts.push_back(p);
  }
  return parts;
}

TrackerNoise as_anisotropic(const TrackerNoise& n) {
  TrackerNoise a = n;
  if (n.kind == NoiseModelKind::Isotropic) {
    a.radial_a_mm = a.transverse_a_mm = n.a_mm;
    a.radial_b_mm_per_m = a.transverse_b_mm_per_m = n.b_mm_per_m;
  }
  a.kind = NoiseModelKind::Anisotropic;
  return a;
}

TrackerNoise helmert_step(const std::vector<PointPart>& parts, const TrackerNoise& current,
                          const TrackerNoise& datasheet, bool* per_metre) {
  Component rad, tra;
  for (const PointPart& p : parts) {
    rad.d.push_back(p.d);
    rad.y.push_back(p.yr);
    rad.r.push_back(p.rr);
    tra.d.push_back(p.d);
    tra.y.push_back(p.yt);
    tra.r.push_back(p.rt);
  }
  const TrackerNoise cur = as_anisotropic(current), ds = as_anisotropic(datasheet);
  TrackerNoise next = cur;
  bool pm_r = false, pm_t = false;
  estimate_component(rad, ds.radial_a_mm, ds.radial_b_mm_per_m, &next.radial_a_mm, &next.radial_b_mm_per_m, &pm_r);
  estimate_component(tra, ds.transverse_a_mm, ds.transverse_b_mm_per_m, &next.transverse_a_mm,
                     &next.transverse_b_mm_per_m, &pm_t);
  if (per_metre) *per_metre = pm_r || pm_t;
  return next;
}

double chi2_quantile(double p, double dof) {
  if (!(p > 0 && p < 1) || !(dof > 0)) throw Error("chi2_quantile: p in (0, 1) and dof > 0 expected");
  double lo = -40, hi = 40;  // the normal quantile by bisection of 0.5 erfc(-z / sqrt 2)
  for (int it = 0; it < 200; ++it) {
    const double mid = 0.5 * (lo + hi);
    (0.5 * std::erfc(-mid / std::sqrt(2.0)) < p ? lo : hi) = mid;
  }
  const double z = 0.5 * (lo + hi), h = 2.0 / (9.0 * dof);
  return dof * std::pow(std::max(0.0, 1.0 - h + z * std::sqrt(h)), 3);
}

namespace {

double median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  const std::size_t m = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(m), v.end());
  return v[m];
}

}  // namespace

TrackerNoise robust_rescaled(const std::vector<PointPart>& parts, const TrackerNoise& n) {
  const TrackerNoise a = as_anisotropic(n);
  std::vector<double> qr, qt;
  for (const PointPart& p : parts) {
    const double sr = a.radial_sigma(p.d), st = a.transverse_sigma(p.d);
    if (p.rr > 0.2) qr.push_back(p.yr / (p.rr * sr * sr));  // ~ chi2(1): median 0.4549
    if (p.rt > 0.4) qt.push_back(p.yt / (p.rt * st * st));  // ~ chi2(2) / 2: median ln 2
  }
  TrackerNoise r = a;
  const double fr = std::sqrt(median(qr) / 0.454936), ft = std::sqrt(median(qt) / std::log(2.0));
  if (std::isfinite(fr) && fr > 0) {
    r.radial_a_mm *= fr;
    r.radial_b_mm_per_m *= fr;
  }
  if (std::isfinite(ft) && ft > 0) {
    r.transverse_a_mm *= ft;
    r.transverse_b_mm_per_m *= ft;
  }
  return r;
}

GrossPoints gross_points(const BundleInput& in, const BundleOutput& out, const TrackerNoise& scale, double thr) {
  BundleInput scaled = in;
  scaled.options.noise = scale;
  const std::vector<std::vector<Vec3>> res = normalised_residuals(scaled, out);
  GrossPoints g;
  for (std::size_t j = 0; j < res.size(); ++j)
    for (std::size_t r = 0; r < res[j].size(); ++r)
      for (int k = 0; k < 3; ++k) {
        if (!std::isfinite(res[j][r][k])) continue;  // not observed: not a part
        const bool gross = res[j][r][k] > thr;
        g.is_gross.push_back(gross);
        g.count += gross ? 1 : 0;
      }
  return g;
}

namespace {

// The pooled scatter of the repeats of each configuration about their mean point.
void repeatability(const BundleInput& in, NoiseEstimate* est) {
  double sr = 0, st = 0;
  int dof = 0;
  for (const BundleConfig& c : in.configs)
    for (int k = 0; k < 3; ++k) {
      Vec3 mean = Vec3::Zero();
      int n = 0;
      for (const Mat3& rep : c.repeats)
        if (rep.col(k).allFinite()) {
          mean += rep.col(k);
          ++n;
        }
      if (n < 2) continue;
      mean /= n;
      const Vec3 u = mean.normalized();
      for (const Mat3& rep : c.repeats)
        if (rep.col(k).allFinite()) {
          const Vec3 dv = rep.col(k) - mean;
          const double r = dv.dot(u);
          sr += r * r;
          st += dv.squaredNorm() - r * r;
        }
      dof += n - 1;
    }
  est->repeat_dof = dof;
  est->repeat_radial_mm = dof > 0 ? std::sqrt(sr / dof) : 0;
  est->repeat_transverse_mm = dof > 0 ? std::sqrt(st / (2.0 * dof)) : 0;
}

// Omega, the redundancy and the variance factor of a solution, and the 95 % two-sided test.
void global_test(const BundleInput& in, const BundleOutput& out, double* omega, double* redundancy, double* factor,
                 double* lo, double* hi, bool* passed) {
  int n_points = 0, n_prior = 0;
  for (const BundleConfig& c : in.configs)
    for (const Mat3& rep : c.repeats)
      for (int k = 0; k < 3; ++k) n_points += rep.col(k).allFinite() ? 1 : 0;
  for (int f : in.free) n_prior += in.options.prior.sigma[f] > 0 ? 1 : 0;
  *omega = 2.0 * out.summary.final_cost;
  *redundancy = 3.0 * n_points + n_prior - (6.0 + static_cast<double>(in.free.size()));
  if (!(*redundancy > 0)) throw Error("bundle: no redundancy left for the global test");
  *factor = *omega / *redundancy;
  *lo = chi2_quantile(0.025, *redundancy);
  *hi = chi2_quantile(0.975, *redundancy);
  *passed = *omega >= *lo && *omega <= *hi;
}

void distances(const BundleInput& in, NoiseEstimate* est) {
  double sum = 0;
  int n = 0;
  est->min_distance_mm = 1e300;
  est->max_distance_mm = 0;
  for (const BundleConfig& c : in.configs)
    for (const Mat3& rep : c.repeats)
      for (int k = 0; k < 3; ++k)
        if (rep.col(k).allFinite()) {
          const double d = rep.col(k).norm();
          sum += d;
          ++n;
          est->min_distance_mm = std::min(est->min_distance_mm, d);
          est->max_distance_mm = std::max(est->max_distance_mm, d);
        }
  est->mean_distance_mm = n > 0 ? sum / n : 0;
}

// The largest relative change of the two components at the campaign's near, mean and far points.
double model_change(const TrackerNoise& a, const TrackerNoise& b, const NoiseEstimate& est) {
  double m = 0;
  for (double d : {est.min_distance_mm, est.mean_distance_mm, est.max_distance_mm}) {
    m = std::max(m, std::abs(b.radial_sigma(d) / a.radial_sigma(d) - 1));
    m = std::max(m, std::abs(b.transverse_sigma(d) / a.transverse_sigma(d) - 1));
  }
  return m;
}

// The model and the datasheet at the mean distance, the 1.5x check, the global tests.
void summarise(const BundleInput& in, const BundleOutput& out, const TrackerNoise& datasheet, NoiseEstimate* est) {
  const TrackerNoise& used = in.options.noise;
  const double d = est->mean_distance_mm;
  const TrackerNoise u = as_anisotropic(used);
  est->radial_a_mm = u.radial_a_mm;
  est->radial_b_mm_per_m = u.radial_b_mm_per_m;
  est->transverse_a_mm = u.transverse_a_mm;
  est->transverse_b_mm_per_m = u.transverse_b_mm_per_m;
  est->radial_mm = used.radial_sigma(d);
  est->transverse_mm = used.transverse_sigma(d);
  est->datasheet_radial_mm = datasheet.radial_sigma(d);
  est->datasheet_transverse_mm = datasheet.transverse_sigma(d);
  const double fr = est->radial_mm / est->datasheet_radial_mm, ft = est->transverse_mm / est->datasheet_transverse_mm;
  est->datasheet_off = est->estimated && (std::max(fr, 1 / fr) > 1.5 || std::max(ft, 1 / ft) > 1.5);
  global_test(in, out, &est->omega, &est->redundancy, &est->variance_factor, &est->chi2_lower, &est->chi2_upper,
              &est->global_test_passed);
  repeatability(in, est);
}

// One Helmert step at a solution, robust to gross outliers: the parts of every observed point
// of the campaign (those rejected at this solve too), the components' robust scale from their
// medians, the points beyond the threshold against that scale left out, the step on the rest.
// The rejected points come back into the estimate when they fit it (and into the next solve).
TrackerNoise robust_step(const BundleInput& original, const BundleOutput& out, const TrackerNoise& current,
                         const TrackerNoise& datasheet, double thr, NoiseEstimate* est) {
  BundleInput all = original;
  all.options.noise = current;
  const std::vector<PointPart> parts = point_parts(all, out);
  const GrossPoints g = gross_points(all, out, robust_rescaled(parts, current), thr);
  std::vector<PointPart> inliers;
  est->redundancy_radial = est->redundancy_transverse = 0;
  for (std::size_t i = 0; i < parts.size(); ++i) {
    if (i < g.is_gross.size() && g.is_gross[i]) continue;
    inliers.push_back(parts[i]);
    est->redundancy_radial += parts[i].rr;
    est->redundancy_transverse += parts[i].rt;
  }
  bool per_metre = false;
  const TrackerNoise next = helmert_step(inliers, current, datasheet, &per_metre);
  est->per_metre = per_metre;
  return next;
}

}  // namespace

// The estimate and its global test come from the solves with the outlier rejection, whether
// it is asked or not: with --keep-outliers a last solve at the model estimated takes every point.
BundleOutput run_bundle_estimating(BundleInput* in, std::vector<OutlierPoint>* outliers, NoiseEstimate* est,
                                   int* kept_gross) {
  const BundleInput original = *in;
  const TrackerNoise datasheet = in->options.noise;
  const double thr = outlier_threshold(in->options.outlier_p);
  *est = NoiseEstimate();
  est->available = true;
  est->estimated = in->options.estimate_noise;
  est->datasheet_json = tracker_noise_json(datasheet);
  distances(*in, est);
  TrackerNoise current = est->estimated ? as_anisotropic(datasheet) : datasheet;
  BundleOutput out;
  constexpr int kMaxSolves = 12;
  for (int it = 0; it < kMaxSolves; ++it) {
    BundleInput trial = original;
    trial.options.noise = current;
    if (it > 0) {  // from the last solution: the same minimum, fewer iterations
      trial.e0 = out.e;
      trial.base_to_tracker0 = out.base_to_tracker;
    }
    std::vector<OutlierPoint> rejected;
    out = run_bundle_rejecting(&trial, &rejected);
    *in = trial;
    *outliers = rejected;
    est->iterations = it + 1;
    if (it == 0) {
      double om, red, lo, hi;
      global_test(trial, out, &om, &red, &est->datasheet_variance_factor, &lo, &hi, &est->datasheet_test_passed);
    }
    if (!est->estimated) break;
    const TrackerNoise next = robust_step(original, out, current, datasheet, thr, est);
    if (model_change(current, next, *est) < 0.005) break;
    current = next;
  }
  summarise(*in, out, datasheet, est);
  if (kept_gross) *kept_gross = 0;
  if (original.options.reject_outliers) return out;
  // --keep-outliers: the points beyond the threshold back in, at the model estimated without them.
  if (kept_gross) *kept_gross = static_cast<int>(outliers->size());
  BundleInput all = original;
  all.options.noise = in->options.noise;  // from the original start: a fixed model solves as before
  outliers->clear();
  *in = all;
  return run_bundle(all);
}

}  // namespace detail
}  // namespace pdcal
