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
void fit_rates(const std::vector<Mat3>& pts, const std::vector<double>& t_h, const DriftOptions& o,
               const TrackerNoise& noise, DriftEstimate* d) {
  const std::size_t n = pts.size();
  Mat3 mean = Mat3::Zero();
  Eigen::Vector3d seen = Eigen::Vector3d::Zero();
  double tm = 0;
  for (std::size_t i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k)
      if (pts[i].col(k).allFinite()) {
        mean.col(k) += pts[i].col(k);
        seen[k] += 1;
      }
    tm += t_h[i];
  }
  for (int k = 0; k < 3; ++k)
    if (seen[k] < 2) throw Error("set drift: reflector M" + std::to_string(k + 1) + " is observed in fewer than two reference repeats");
  for (int k = 0; k < 3; ++k) mean.col(k) /= seen[k];
  tm /= static_cast<double>(n);
  d->centre_mm = mean.rowwise().mean();
  const int nu = o.rotation ? 6 : 3;
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(9 * static_cast<Eigen::Index>(n), nu + 9);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(9 * static_cast<Eigen::Index>(n));
  for (std::size_t i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) {
      if (!pts[i].col(k).allFinite()) continue;  // zero rows: not observed
      const Eigen::Index r = static_cast<Eigen::Index>(9 * i + 3 * k);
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
  Mat3 c_k;
  for (int k = 0; k < 3; ++k) c_k.col(k) = mean.col(k) + x.segment<3>(nu + 3 * k) - tm * d->translation_mm_per_h;
  for (std::size_t i = 0; i < n; ++i) {
    Vec3 disp = Vec3::Zero();
    int m = 0;
    for (int k = 0; k < 3; ++k)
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

DriftEstimate estimate_drift(const MeasurementTable& table, const DriftOptions& o, const TrackerNoise& noise) {
  DriftEstimate d;
  d.warning_mm = o.warning_mm;
  if (!has_drift_rows(table)) return d;
  const bool timed = all_timed(table);
  d.estimated = true;
  d.time_basis = timed ? "time_s" : "order";
  std::vector<std::pair<double, const Mat3*>> ref;
  double t_end = 0;
  for (std::size_t i = 0; i < table.rows.size(); ++i) {
    const double t = row_time_s(table, i, timed);
    t_end = std::max(t_end, t);
    if (table.rows[i].set == "drift") ref.emplace_back(t, &table.rows[i].points);
  }
  std::stable_sort(ref.begin(), ref.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  if (ref.size() < 2 || ref.front().first == ref.back().first)
    throw Error(table.source + ": set drift: the drift needs at least two reference repeats at different times, got " +
                std::to_string(ref.size()));
  std::vector<Mat3> pts;
  std::vector<double> t_h;
  for (const auto& [t, p] : ref) {
    d.time_s.push_back(t);
    t_h.push_back(t / kSecondsPerHour);
    pts.push_back(*p);
  }
  try {
    fit_rates(pts, t_h, o, noise, &d);
  } catch (const Error& e) {
    throw Error(table.source + ": " + e.what());
  }
  d.max_displacement_mm = d.translation_mm_per_h.norm() * t_end / kSecondsPerHour;
  d.warning = d.max_displacement_mm > o.warning_mm;
  return d;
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
