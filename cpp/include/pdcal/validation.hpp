// Validation of the linear error model against the exact perturbed kinematics (paper
// Section 2.4, Figs. 10-12): positions x the paper's three orientations, one error vector
// drawn in the paper's ranges; for each configuration (commands q = nominal IK of the
// target) the tool-pose error of the exact machine with errors, FK(q; e) seen in the base
// frame minus the nominal tool pose, against the linear prediction J dW.
//
// Per configuration, as the paper defines them: |dp| = sqrt(dx^2 + dy^2 + dz^2) and
// |dOmega| = sqrt(dalpha^2 + dbeta^2 + dgamma^2) (Euler-angle differences) of the
// simulated (exact) and the calculated (linear) errors; the deviation ("D-value") is the
// difference of the moduli, | |d|_exact - |d|_linear |, also as a percentage of the exact
// modulus. The vector deviation |d_exact - d_linear| (stricter) is reported too.
#pragma once
#include <array>
#include <string>
#include <vector>

#include "pdcal/errormodel.hpp"

namespace pdcal {

// What validate_model simulates: the machine, its random errors, the configurations.
struct ValidationOptions {
  StructuralModel model = StructuralModel::Paper;  // the machine the exact kinematics simulate
  unsigned seed = 1;                               // random_errors(seed, length_mm, angle_deg)
  double length_mm = 0.2, angle_deg = 0.02;
  // The orientations [alpha, beta] (rad); default the paper's Pose 1-3: (0, 0), (5, -5), (-5, 5) deg.
  std::vector<std::array<double, 2>> orientations;
  // The positions [x, y, z] (mm); default validation_positions(m) (20 positions).
  std::vector<Vec3> positions;
  int threads = 0;
};

// 20 positions spread over the mechanism's workspace box, deterministic: x at 5 levels,
// (y, z) at 4 combinations, each at 10 % / 90 % of its axis or interleaved in between.
std::vector<Vec3> validation_positions(const Mechanism& m);
// The paper's three orientations [alpha, beta] (rad): (0, 0), (5, -5), (-5, 5) deg.
std::vector<std::array<double, 2>> paper_validation_orientations();

// One configuration: the exact and the linear tool-pose errors and their deviations.
struct ValidationRow {
  int pose = 0;      // 1-based orientation index
  int position = 0;  // 1-based position index
  Vec5 target = Vec5::Zero();  // x y z alpha beta (mm, rad)
  Vec6 exact = Vec6::Zero();   // simulated tool-pose error [dp; dOmega] (mm, rad)
  Vec6 linear = Vec6::Zero();  // J dW
  double dp_exact = 0, dp_linear = 0, dp_deviation = 0, dp_percent = 0;              // mm, %
  double dOmega_exact = 0, dOmega_linear = 0, dOmega_deviation = 0, dOmega_percent = 0;  // rad, %
  double dp_vector_deviation = 0, dOmega_vector_deviation = 0;  // |exact - linear| (mm, rad)
};

// The moduli and deviations of a row (the D-values above) from its exact and linear errors.
void fill_deviations(ValidationRow& r);
// The CSV columns of a row's errors and deviations (file units: mm, degrees, %), and its values.
const std::vector<std::string>& validation_error_columns();
std::vector<double> validation_error_values(const ValidationRow& r);

// The largest deviations over the positions of one orientation.
struct ValidationPoseMax {
  int pose = 0;
  double alpha = 0, beta = 0;  // rad
  double dp_deviation = 0, dp_percent = 0, dOmega_deviation = 0, dOmega_percent = 0;
  double dp_vector_deviation = 0, dOmega_vector_deviation = 0;
};

// One comparison (an exact machine against a linear model) over every configuration.
struct ValidationCase {
  std::string name;  // file-friendly: "paper", "paper-exact-J", "joint-axes", "joint-axes-vs-paper-model"
  std::string description;  // e.g. "exact joint-axes machine vs the paper's linear model"
  std::string machine;      // structural model of the exact kinematics
  std::string linear;       // "paper analytic J" or "exact J (<model>)"
  std::vector<ValidationRow> rows;
  std::vector<ValidationPoseMax> per_pose;
  double max_dp_percent = 0, max_dOmega_percent = 0;
};

// The random errors and the cases of one validation.
struct ValidationResult {
  std::string model;
  unsigned seed = 1;
  ErrorVector errors = ErrorVector::Zero();
  // paper: the paper model's machine vs the paper's analytic J (the paper's check), and vs
  // the exact J of the same model (what is left is the nonlinearity alone; the difference
  // between the two is Eq. (29)'s approximation at alpha, beta != 0).
  // joint-axes: the joint-axes machine vs its exact linear model, and vs the paper's linear model.
  std::vector<ValidationCase> cases;
  std::string summary() const;  // the table for the terminal
};

// The paper's Section 2.4 check for o.model (two cases per model, see ValidationResult).
ValidationResult validate_model(const Mechanism& m, const ValidationOptions& o = {});

// The rows of a case as a CSV text (columns pose, position, x_mm .. beta_deg, the errors
// dx_exact_mm .. dgamma_linear_deg, dp_exact_mm, dp_linear_mm, dp_deviation_mm,
// dp_deviation_percent, dOmega_exact_deg, ..., dp_vector_deviation_mm, dOmega_vector_deviation_deg).
std::string validation_case_csv(const ValidationCase& c);
// The whole result as JSON (model, seed, errors, every case with its rows and per-pose maxima).
std::string validation_to_json(const ValidationResult& r);

}  // namespace pdcal
