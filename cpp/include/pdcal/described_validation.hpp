// Validation of a described mechanism's generic error model (pdcal/described_errors.hpp) against
// its exact perturbed kinematics, as validate_model does for the reference mechanism (paper
// Section 2.4): one error vector drawn over an error set (uniform in +-length_mm for lengths and
// +-angle_deg for angles, seeded), and for each configuration (the actuators of the nominal IK of a
// workspace pose) the tool-pose error of the true machine, FK(actuators; errors) minus the nominal
// tool pose, against the linear prediction J(q) dW of the identification Jacobian. The moduli and
// deviations per row as validation.hpp defines them (|dp|, |dOmega| over x y z and alpha beta gamma,
// the commanded coordinates or not). Errors that the closures cannot take up (breaks_closure at
// home) are not drawn: with them the loops do not close.
#pragma once
#include <string>
#include <vector>

#include "pdcal/described_errors.hpp"
#include "pdcal/validation.hpp"

namespace pdcal {

struct DescribedValidationOptions {
  std::string error_set = "full";
  int n = 60;          // reachable grid configurations drawn (all when fewer)
  unsigned seed = 1;   // the errors' and the configurations' draws
  double length_mm = 0.2, angle_deg = 0.02;
};

struct DescribedValidation {
  std::string mechanism, error_set;
  unsigned seed = 1;
  std::vector<std::string> error_names;  // the errors drawn
  Eigen::VectorXd errors;                // their values (engine units)
  std::vector<std::string> left_out;     // the set's errors that break a closure, not drawn
  Eigen::MatrixXd poses;                 // N x commanded (engine units)
  std::vector<std::string> pose_columns; // x_mm ... for the commanded coordinates
  std::vector<ValidationRow> rows;       // exact, linear and deviations (target unused)
  double max_dp_percent = 0, max_dOmega_percent = 0;
  double max_dp_vector_deviation = 0, max_dOmega_vector_deviation = 0;  // mm, rad
  double mean_dp_exact = 0, mean_dOmega_exact = 0;                      // mm, rad
};

DescribedValidation validate_described_model(const DescribedModel& model, const DescribedValidationOptions& o = {});
// The terminal text, the rows as CSV (the pose columns, then validation_error_columns()) and JSON.
std::string described_validation_summary(const DescribedValidation& v);
std::string described_validation_csv(const DescribedValidation& v);
std::string described_validation_to_json(const DescribedValidation& v);

}  // namespace pdcal
