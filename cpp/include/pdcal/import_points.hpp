// Tracker exports: a point list (the engine's name, x, y, z, optional time stamp and uncertainty;
// Leica's CSV export; a SpatialAnalyzer point export; a plain x,y,z list) turned into a
// measurement table with the plan it was measured from (docs/tracker-import.md). What the
// reader noted (rows flagged Delete, unused vendor columns, a U(95) far above the others) is in
// the table's notes.
#pragma once
#include <string>

#include "pdcal/measurement.hpp"

namespace pdcal {

// How the point list is read.
struct ImportPointsOptions {
  // Point names: {config} = the plan's row (0-based, in run order), {repeat} (0-based),
  // {reflector} (1..3); any other text is literal.
  std::string pattern = "C{config}_R{repeat}_P{reflector}";
  std::string units;           // mm, m or in; empty: from the header (x [m], x_m), else mm
  bool allow_missing = false;  // missing points: empty cells (else an error)
  // How points map to the plan: "names" (the pattern), "plan" (measurement order: plan row, then
  // repeat, then reflector 1..3) or "auto" (names when the export has them, else plan order).
  std::string order = "auto";
  int repeats = 0;  // plan order: repeats per row (0: the number of points / (3 x plan rows))
  Mat3 layout = reference_reflector_layout();  // reflectors in {O3}: the units check compares triangles with it
};

// The measurement table of the point list `points` (CSV text) measured on plan `plan` (CSV text
// with x_mm..beta_deg, g1_mm..g5_mm and optionally drift_check: those rows are set drift, the
// others identify; config counts the rows of each set). Throws Error naming the source and
// line on: an unknown column or unit, a name the pattern does not match or that names no plan
// row, a duplicated name, a missing point (without allow_missing), and coordinates whose
// reflector triangles are not the layout's size (wrong units).
MeasurementTable import_points(const std::string& points, const std::string& points_source, const std::string& plan,
                               const std::string& plan_source, const ImportPointsOptions& o);
// read_file of both + import_points.
MeasurementTable read_import_points(const std::string& points_path, const std::string& plan_path,
                                    const ImportPointsOptions& o);

}  // namespace pdcal
