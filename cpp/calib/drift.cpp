// The tracker's drift: a small rigid motion linear in time, estimated from the repeats of the
// reference configuration and removed from the measurements (pdcal/drift.hpp).
#include "pdcal/drift.hpp"

#include "pdcal/identification.hpp"
#include "core/decompositions.hpp"

#include <Eigen/QR>
#include <algorithm>
#include <cmath>

namespace pdcal {

namespace {

constexpr double kSecondsPerHour = 3600.0;

bool has_drift_rows(const MeasurementTable& t) {
  return std::any_of(t.rows.begin(), t.rows.end(), [](const MeasurementRow& r) { return r.set == "drift"; });
}

bool all_timed(const MeasurementTable& t) {
  return std::all_of(t.rows.begin(), t.rows.end(),
                     [](const MeasurementRow& r) { return r.time_s != MeasurementRow::kNoTime; });
}

// The time of row i: its time stamp, or its index in the table when the table is not stamped.
double row_time_s(const MeasurementTable& t, std::size_t i, bool timed) {
  return timed ? t.rows[i].time_s : static_cast<double>(i);
}

Mat3 skew(const Vec3& a) {
  Mat3 s;
  s << 0, -a.z(), a.y(), a.z(), 0, -a.x(), -a.y(), a.x(), 0;
  return s;
}

// Weighted least squares of the reference points (each whitened by the tracker's noise at its
// place; points not observed left out) on time: per reflector an intercept, and the rates (u, w).
void fit_rates(const std::vector<Eigen::Matrix3Xd>& pts, const std::vector<double>& t_h, const DriftOptions& o,
               const TrackerNoise& noise, DriftEstimate* d) {
  const std::size_t n = pts.size();
  const Eigen::Index K = pts.front().cols();
  Eigen::Matrix3Xd mean = Eigen::Matrix3Xd::Zero(3, K);
  Eigen::VectorXd seen = Eigen::VectorXd::Zero(K);
  double tm = 0;
  for (std::size_t i = 0; i < n; ++i) {
    for (Eigen::Index k = 0; k < K; ++k)
      if (pts[i].col(k).allFinite()) {
        mean.col(k) += pts[i].col(k);
        seen[k] += 1;
      }
    tm += t_h[i];
  }
  for (Eigen::Index k = 0; k < K; ++k)
    if (seen[k] < 2) throw Error("set drift: reflector M" + std::to_string(k + 1) + " is observed in fewer than two reference repeats");
  for (Eigen::Index k = 0; k < K; ++k) mean.col(k) /= seen[k];
  tm /= static_cast<double>(n);
  d->centre_mm = mean.rowwise().mean();
  const int nu = o.rotation ? 6 : 3;
  const Eigen::Index per = 3 * K;
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(per * static_cast<Eigen::Index>(n), nu + per);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(per * static_cast<Eigen::Index>(n));
  for (std::size_t i = 0; i < n; ++i)
    for (Eigen::Index k = 0; k < K; ++k) {
      if (!pts[i].col(k).allFinite()) continue;  // zero rows: not observed
      const Eigen::Index r = per * static_cast<Eigen::Index>(i) + 3 * k;
      const double dt = t_h[i] - tm;
      const Mat3 W = noise.whitening(pts[i].col(k));
      A.block(r, 0, 3, 3) = dt * W;
      if (o.rotation) A.block(r, 3, 3, 3) = -dt * W * skew(mean.col(k) - d->centre_mm);
      A.block(r, nu + 3 * k, 3, 3) = W;
      b.segment<3>(r) = W * (pts[i].col(k) - mean.col(k));
    }
  const Eigen::VectorXd x = A.colPivHouseholderQr().solve(b);
  d->translation_mm_per_h = x.head<3>();
  if (o.rotation) d->rotation_rad_per_h = x.segment<3>(3);
  // centroid(t) = centroid(0) + t u (the rotation moves the centroid by w x 0); the centroid of
  // a repeat from the points it observed, each against its own intercept.
  Eigen::Matrix3Xd c_k(3, K);
  for (Eigen::Index k = 0; k < K; ++k) c_k.col(k) = mean.col(k) + x.segment<3>(nu + 3 * k) - tm * d->translation_mm_per_h;
  for (std::size_t i = 0; i < n; ++i) {
    Vec3 disp = Vec3::Zero();
    int m = 0;
    for (Eigen::Index k = 0; k < K; ++k)
      if (pts[i].col(k).allFinite()) {
        disp += pts[i].col(k) - c_k.col(k);
        ++m;
      }
    disp /= m > 0 ? m : 1;
    d->displacement_mm.push_back(disp.norm());
    d->residual_mm.push_back((disp - t_h[i] * d->translation_mm_per_h).norm());
  }
}

}  // namespace

Vec3 drift_displacement(const DriftEstimate& d, const Vec3& x, double t_s) {
  if (!d.estimated) return Vec3::Zero();
  return (t_s / kSecondsPerHour) * (d.rotation_rad_per_h.cross(x - d.centre_mm) + d.translation_mm_per_h);
}

DriftEstimate estimate_drift_from(const std::vector<double>& ref_time_s, const std::vector<Eigen::Matrix3Xd>& ref_points,
                                  double t_end_s, bool timed, const std::string& source, const DriftOptions& o,
                                  const TrackerNoise& noise) {
  DriftEstimate d;
  d.warning_mm = o.warning_mm;
  d.estimated = true;
  d.time_basis = timed ? "time_s" : "order";
  std::vector<std::size_t> order(ref_time_s.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return ref_time_s[a] < ref_time_s[b]; });
  if (order.size() < 2 || ref_time_s[order.front()] == ref_time_s[order.back()])
    throw Error(source + ": set drift: the drift needs at least two reference repeats at different times, got " +
                std::to_string(order.size()));
  std::vector<Eigen::Matrix3Xd> pts;
  std::vector<double> t_h;
  for (std::size_t i : order) {
    d.time_s.push_back(ref_time_s[i]);
    t_h.push_back(ref_time_s[i] / kSecondsPerHour);
    pts.push_back(ref_points[i]);
  }
  try {
    fit_rates(pts, t_h, o, noise, &d);
  } catch (const Error& e) {
    throw Error(source + ": " + e.what());
  }
  d.max_displacement_mm = d.translation_mm_per_h.norm() * t_end_s / kSecondsPerHour;
  d.warning = d.max_displacement_mm > o.warning_mm;
  return d;
}

DriftEstimate estimate_drift(const MeasurementTable& table, const DriftOptions& o, const TrackerNoise& noise) {
  if (!has_drift_rows(table)) {
    DriftEstimate d;
    d.warning_mm = o.warning_mm;
    return d;
  }
  const bool timed = all_timed(table);
  std::vector<double> t;
  std::vector<Eigen::Matrix3Xd> p;
  double t_end = 0;
  for (std::size_t i = 0; i < table.rows.size(); ++i) {
    const double ti = row_time_s(table, i, timed);
    t_end = std::max(t_end, ti);
    if (table.rows[i].set != "drift") continue;
    t.push_back(ti);
    p.push_back(table.rows[i].points);
  }
  return estimate_drift_from(t, p, t_end, timed, table.source, o, noise);
}

MeasurementTable remove_drift(const MeasurementTable& table, const DriftEstimate& d) {
  MeasurementTable out;
  out.source = table.source;
  const bool timed = all_timed(table);
  for (std::size_t i = 0; i < table.rows.size(); ++i) {
    if (table.rows[i].set == "drift") continue;
    MeasurementRow r = table.rows[i];
    const double t = row_time_s(table, i, timed);
    for (int k = 0; k < 3; ++k) r.points.col(k) -= drift_displacement(d, r.points.col(k), t);
    out.rows.push_back(std::move(r));
  }
  return out;
}

}  // namespace pdcal
