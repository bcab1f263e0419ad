// The tracker's drift over a campaign: estimated from the repeats of the reference (home-pose)
// configuration (set "drift" of a measurement table) and removed from every row.
#pragma once
#include "pdcal/calibration.hpp"
#include "pdcal/measurement.hpp"

#include <string>
#include <vector>

namespace pdcal {

struct TrackerNoise;  // pdcal/identification.hpp

// How the drift is estimated.
struct DriftOptions {
  bool rotation = false;     // also estimate the rotation rate (the 3 reflectors determine it poorly)
  double warning_mm = 0.010;  // warn when the reference moves more than this over the campaign
};

// The apparent motion of tracker point x (mm) at time t_s (seconds) under drift d (mm).
Vec3 drift_displacement(const DriftEstimate& d, const Vec3& x, double t_s);

// Estimates the drift from the table's drift rows (time_s, or the row order when a row has no
// time stamp), each point weighted by the tracker's noise model; points not observed are left
// out. Without drift rows: estimated = false. Throws Error naming the source when fewer than
// two reference repeats at distinct times are given, or a reflector is seen in fewer than two.
DriftEstimate estimate_drift(const MeasurementTable& table, const DriftOptions& o, const TrackerNoise& noise);

// The same from the reference repeats' times (seconds; each the time stamp or, untimed, the row's
// index) and points (3 x K, tracker frame; a NaN column not observed), any K: the engine of both
// measurement files (pdcal/described_measurement.hpp's too). t_end_s: the campaign's last time.
DriftEstimate estimate_drift_from(const std::vector<double>& ref_time_s, const std::vector<Eigen::Matrix3Xd>& ref_points,
                                  double t_end_s, bool timed, const std::string& source, const DriftOptions& o,
                                  const TrackerNoise& noise);

// The table without its drift rows, each point moved back by drift_displacement (a copy of
// the table when d is not estimated).
MeasurementTable remove_drift(const MeasurementTable& table, const DriftEstimate& d);

}  // namespace pdcal
