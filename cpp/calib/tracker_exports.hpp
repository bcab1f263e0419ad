// Tracker exports as the vendors' software writes them (internal to cpp/calib;
// tracker_exports.cpp; docs/tracker-import.md): Leica's CSV export, a SpatialAnalyzer point
// export and a plain x,y,z list, read into one list of points in file order.
#pragma once
#include <cmath>
#include <string>
#include <vector>

#include "core/table.hpp"
#include "pdcal/measurement.hpp"

namespace pdcal {
namespace detail {

// One point of an export, engine units (mm, s).
struct ExportPoint {
  int line = 0;
  std::string name;                     // "" when the export has no names
  Vec3 x = Vec3::Zero();                // mm
  double time = MeasurementRow::kNoTime;  // s since the first point's time stamp
  Vec3 sigma = Vec3::Constant(std::nan(""));        // per-axis standard uncertainty (mm), from U(95)/1.96
  Vec3 environment = Vec3::Constant(std::nan(""));  // temperature C, pressure hPa, humidity %
};
struct ExportPoints {
  std::string format;  // "leica", "spatialanalyzer" or "xyz"
  bool named = false;
  std::string unit;    // of x, y, z as read
  std::vector<ExportPoint> points;
  std::vector<std::string> notes;
};

// The format of a point list from its first line: "leica" (names with units in brackets after two
// spaces, as "X  [mm]"), "spatialanalyzer" (collection and group columns), "xyz" (three numbers,
// or a header of x, y, z only), else "pdcal" (the engine's name,x,y,z list).
std::string export_format(const CsvLine& first);

// Reads an export of a format above but "pdcal"; `units` (mm, m, in or "") as --units. Throws
// Error "SOURCE:LINE: ..." on a missing column, mixed units, a bad number or time stamp, a
// repeated time stamp; notes rows flagged Delete (skipped), unused vendor columns and a U(95)
// far above the others.
ExportPoints read_export(const std::vector<CsvLine>& lines, const std::string& format, const std::string& src,
                         const std::string& units);

// A finite number, the whole field; throws Error "<at>'<s>' is not a finite number".
double export_number(const std::string& s, const std::string& at);

// The unit's scale to mm (mm, m, in); throws Error prefixed by `where` otherwise.
double unit_scale(const std::string& u, const std::string& where);

}  // namespace detail
}  // namespace pdcal
