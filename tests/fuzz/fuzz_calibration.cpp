// Calibration JSON of `compensate --calibration` (pdcal-calibration, version 1).
#include "fuzz_util.hpp"
#include "pdcal/calibration.hpp"

namespace {
void require_finite_pose_errors(const pdcal::PoseErrors& e) {
  pdcal_fuzz::require_finite(e.position_mm, "position_mm");
  pdcal_fuzz::require_finite(e.orientation_deg, "orientation_deg");
  pdcal_fuzz::require_finite(e.alpha_beta_deg, "alpha_beta_deg");
}
void require_finite_calibration(const pdcal::Calibration& c) {
  using pdcal_fuzz::require_finite;
  require_finite(c.errors, "errors");
  require_finite(c.stddev, "stddev");
  require_finite(c.covariance, "covariance");
  require_finite(c.correlation, "correlation");
  require_finite(c.tracker_to_base.matrix(), "tracker_to_base");
  require_finite(c.point_residuals_mm, "point_residuals_mm");
  require_finite(c.rms_point_residual_mm, "rms_point_residual_mm");
  require_finite(c.registration_rms_mm, "registration_rms_mm");
  require_finite(c.repeat_spread_mm, "repeat_spread_mm");
  require_finite_pose_errors(c.before);
  require_finite_pose_errors(c.after);
  require_finite_pose_errors(c.predicted_sd);
  require_finite(c.summary.initial_cost, "solver.initial_cost");
  require_finite(c.summary.final_cost, "solver.final_cost");
  require_finite(c.summary.time_s, "solver.time_s");
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  pdcal_fuzz::run([&] {
    const pdcal::Calibration c = pdcal::calibration_from_json(pdcal_fuzz::text(data, size), pdcal_fuzz::kSource);
    require_finite_calibration(c);
    // What calibration_to_json writes must read back.
    require_finite_calibration(pdcal::calibration_from_json(pdcal::calibration_to_json(c), pdcal_fuzz::kSource));
  });
  return 0;
}
