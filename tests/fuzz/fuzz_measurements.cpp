// Measurement CSV of `identify`: parse_measurements, then what identify does with the rows
// before solving (actuator limits of the reference mechanism, the triangle check and the
// averaging of the repeats, the tool pose in the tracker frame).
#include "fuzz_util.hpp"
#include "pdcal/measurement.hpp"
#include "pdcal/mechanism.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace pdcal;
  using pdcal_fuzz::require_finite;
  pdcal_fuzz::run([&] {
    const MeasurementTable t = parse_measurements(pdcal_fuzz::text(data, size), pdcal_fuzz::kSource);
    for (const auto& r : t.rows) {
      require_finite(r.target, "target");
      require_finite(r.q, "q");
      require_finite(r.points, "points");
    }
    // What format_measurements writes must read back.
    const MeasurementTable again = parse_measurements(format_measurements(t), pdcal_fuzz::kSource);
    if (again.rows.size() != t.rows.size()) pdcal_fuzz::broken("the table does not survive format_measurements");
    for (std::size_t i = 0; i < t.rows.size(); ++i)
      if (again.rows[i].target != t.rows[i].target || again.rows[i].q != t.rows[i].q ||
          again.rows[i].points != t.rows[i].points)
        pdcal_fuzz::broken("row " + std::to_string(i) + " does not survive format_measurements");
    const Mechanism reference;
    check_actuator_limits(t, reference.nominal().q_lo, reference.nominal().q_hi);
    for (const auto& cm : average_repeats(t, reference_reflector_layout(), 0.5, true)) {
      require_finite(cm.mean_points, "mean points");
      require_finite(cm.tool_pose_tracker.matrix(), "tool pose in the tracker frame");
      require_finite(cm.spread_mm, "repeat spread");
    }
  });
  return 0;
}
