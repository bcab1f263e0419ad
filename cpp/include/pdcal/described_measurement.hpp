// Laser-tracker measurements of a described mechanism: the measurement CSV of its campaign.
// One row per configuration and repeat: set (identify, verify), config, repeat, the commanded
// target (the description's commanded coordinates: x_mm ... gamma_deg, pose_column), the actuator
// readings commanded (<joint>_mm | <joint>_deg, actuator_column), then the K reflector centres
// seen by the tracker, m1x_mm m1y_mm m1z_mm ... mKx_mm mKy_mm mKz_mm (K = the description's
// reflectors); a reflector's three cells empty: not observed; then, optional, time_s (seconds since
// the campaign's start: the tracker's drift, pdcal/drift.hpp, is fitted on it). File units mm and degrees; engine
// units inside. The plan file of a description (plan --mechanism) carries the same target and
// actuator columns, so a plan is a valid --identify of simulate.
#pragma once
#include <string>
#include <vector>

#include "pdcal/description.hpp"

namespace pdcal {

struct DescribedMeasurementRow {
  std::string set;            // "identify", "verify" or "drift" (the repeated reference, home, configuration)
  int config = 0, repeat = 0;
  Eigen::VectorXd target;     // commanded coordinates (mm, rad), description().commanded's order
  Eigen::VectorXd actuators;  // actuator readings commanded (mm, rad)
  Eigen::Matrix3Xd points;    // 3 x K, tracker frame (mm); a NaN column: not observed
  int line = 0;               // 1-based line in the source (0: not from a file)
  double time_s = -1;         // optional column time_s: seconds since the campaign's start (-1: none)
};

struct DescribedMeasurementTable {
  std::string source;
  std::vector<DescribedMeasurementRow> rows;
};

// The columns of a description's measurement file, in the order written.
std::vector<std::string> described_measurement_columns(const Description& d);
// Parses the CSV text (the engine's CSV rules, core/table.hpp); Error "SOURCE:LINE: column NAME:
// ..." on a missing, unknown or duplicated column, a wrong unit, a non-number, NaN or inf, a set
// other than identify/verify, a negative config/repeat, a duplicated (set, config, repeat), one or
// two empty cells of a reflector, no data rows.
DescribedMeasurementTable parse_described_measurements(const Description& d, const std::string& text,
                                                       const std::string& source);
DescribedMeasurementTable read_described_measurements(const Description& d, const std::string& path);
// The text (format_double numbers; parse(format(t)) == t for every table parse produced).
std::string format_described_measurements(const Description& d, const DescribedMeasurementTable& t);

}  // namespace pdcal
