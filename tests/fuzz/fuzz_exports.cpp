// Tracker exports as the vendors write them for `import-points` (calib/tracker_exports.cpp): a
// Leica CSV export (units in brackets after two spaces, Latin-1 µ and °, time stamps with a
// leading quote, Delete), a SpatialAnalyzer export, a plain x,y,z list; mapped in measurement
// order (or by name) onto a fixed plan of two configurations and a drift check: the table must
// be finite where observed and survive format_measurements.
#include "fuzz_util.hpp"
#include "pdcal/import_points.hpp"
#include "pdcal/measurement.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace pdcal;
  const std::string text = pdcal_fuzz::text(data, size);
  for (const char* order : {"auto", "plan"}) {
    pdcal_fuzz::run([&] {
      ImportPointsOptions o;
      o.allow_missing = true;
      o.order = order;
      const MeasurementTable t = import_points(text, pdcal_fuzz::kSource, pdcal_fuzz::kPlan, "plan.csv", o);
      for (const auto& r : t.rows) {
        for (int k = 0; k < 3; ++k)
          if (!r.points.col(k).allFinite() && !r.points.col(k).array().isNaN().all())
            pdcal_fuzz::broken("a reflector's point is half observed");
        if (r.time_s != MeasurementRow::kNoTime && !(r.time_s >= 0)) pdcal_fuzz::broken("a negative time");
      }
      for (const std::string& n : t.notes)
        if (n.find('\n') != std::string::npos) pdcal_fuzz::broken("a note is not one line: " + n);
      const MeasurementTable again = parse_measurements(format_measurements(t), "formatted");
      if (again.rows.size() != t.rows.size()) pdcal_fuzz::broken("the table does not survive format_measurements");
    });
  }
  return 0;
}
