// A tracker's point list for `import-points` (name, x, y, z [, time] [, sigma]; units from the
// header or mm), measured on a fixed plan of three configurations (one a drift check): the
// measurement table, which must survive format_measurements.
#include "fuzz_util.hpp"
#include "pdcal/import_points.hpp"
#include "pdcal/measurement.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace pdcal;
  const std::string text = pdcal_fuzz::text(data, size);
  for (bool allow_missing : {false, true}) {
    pdcal_fuzz::run([&] {
      ImportPointsOptions o;
      o.allow_missing = allow_missing;
      const MeasurementTable t = import_points(text, pdcal_fuzz::kSource, pdcal_fuzz::kPlan, "plan.csv", o);
      for (const auto& r : t.rows) {
        pdcal_fuzz::require_finite(r.target, "target");
        pdcal_fuzz::require_finite(r.q, "q");
        for (int k = 0; k < 3; ++k)
          if (!r.points.col(k).allFinite() && !r.points.col(k).array().isNaN().all())
            pdcal_fuzz::broken("a reflector's point is half observed");
      }
      const MeasurementTable again = parse_measurements(format_measurements(t), "formatted");
      if (again.rows.size() != t.rows.size()) pdcal_fuzz::broken("the table does not survive format_measurements");
    });
  }
  return 0;
}
