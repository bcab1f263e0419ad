// The tracker's drift: a small rigid motion linear in time, estimated from the repeats of the
// reference configuration and removed from the measurements (pdcal/drift.hpp).
#include "pdcal/drift.hpp"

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

// Least squares of the centred reference points against the centred times: the rates (u, w).
void fit_rates(const std::vector<Mat3>& pts, const std::vector<double>& t_h, const DriftOptions& o,
               DriftEstimate* d) {
  const std::size_t n = pts.size();
  Mat3 mean = Mat3::Zero();
  double tm = 0;
  for (std::size_t i = 0; i < n; ++i) {
    mean += pts[i];
    tm += t_h[i];
  }
  mean /= static_cast<double>(n);
  tm /= static_cast<double>(n);
  d->centre_mm = mean.rowwise().mean();
  const int nu = o.rotation ? 6 : 3;
  Eigen::MatrixXd A(9 * n, nu);
  Eigen::VectorXd b(9 * n);
  for (std::size_t i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) {
      const Eigen::Index r = static_cast<Eigen::Index>(9 * i + 3 * k);
      const double dt = t_h[i] - tm;
      A.block(r, 0, 3, 3) = dt * Mat3::Identity();
      if (o.rotation) A.block(r, 3, 3, 3) = -dt * skew(mean.col(k) - d->centre_mm);
      b.segment<3>(r) = pts[i].col(k) - mean.col(k);
    }
  const Eigen::VectorXd x = A.colPivHouseholderQr().solve(b);
  d->translation_mm_per_h = x.head<3>();
  if (o.rotation) d->rotation_rad_per_h = x.tail<3>();
  // centroid(t) = centroid(0) + t u (the rotation moves the centroid by w x 0)
  const Vec3 c0 = d->centre_mm - tm * d->translation_mm_per_h;
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 c = pts[i].rowwise().mean();
    d->displacement_mm.push_back((c - c0).norm());
    d->residual_mm.push_back((c - c0 - t_h[i] * d->translation_mm_per_h).norm());
  }
}

}  // namespace

Vec3 drift_displacement(const DriftEstimate& d, const Vec3& x, double t_s) {
  if (!d.estimated) return Vec3::Zero();
  return (t_s / kSecondsPerHour) * (d.rotation_rad_per_h.cross(x - d.centre_mm) + d.translation_mm_per_h);
}

DriftEstimate estimate_drift(const MeasurementTable& table, const DriftOptions& o) {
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
  fit_rates(pts, t_h, o, &d);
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
