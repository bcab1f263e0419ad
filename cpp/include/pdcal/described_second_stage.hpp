// The second compensation stage of a described mechanism (docs/mechanisms.md, "The second stage
// on a description"): the reference's (pdcal/second_stage.hpp, issue 12) for any number of
// actuated joints and commanded coordinates, fitted by pdcal/described_second_stage_fit.hpp and
// stored under the described calibration file's optional key "second_stage":
//  (a) per actuated joint an error table (ActuatorTable: nodes over its stroke and a lost motion
//      b, the error table(a) - dir b / 2 with dir +1 approaching from below): the commands
//      a - e(a) by fixed-point iteration;
//  (b) a smooth residual field of the tool pose over the commanded coordinates: polynomials of
//      total degree <= d of the normalised commanded coordinates u = (T - center) / scale, one
//      output per commanded coordinate (engine units); the compensation aims at T - r(T).
// The formulas are the reference's: table_error, the monomials (monomials_of; the reference's
// monomials() is the case n = 5), the fixed-point iteration (table_command).
// Part of the runtime: evaluation allocates nothing and throws nothing.
#pragma once
#include <string>
#include <vector>

#include "pdcal/description.hpp"
#include "pdcal/second_stage.hpp"

namespace pdcal {

struct DescribedResidualField {
  int degree = -1;                // -1: no field
  Eigen::VectorXd center, scale;  // per commanded coordinate (mm, rad)
  Eigen::MatrixXi exponents;      // terms x commanded: one monomial per row
  Eigen::MatrixXd coefficients;   // terms x commanded (mm, rad)
  bool empty() const { return degree < 0 || exponents.rows() == 0; }
};

struct DescribedSecondStage {
  std::vector<ActuatorTable> tables;  // one per actuated joint (description().actuated's order); empty: none
  DescribedResidualField field;
  std::string fit_json;               // how it was chosen (cross-validation), kept as is
  // The column names of the actuators (<joint>_mm | <joint>_deg) and the commanded coordinates
  // (x_mm ... gamma_deg) it was made for: they give the file units, and check_calibration_for
  // checks them against the description.
  std::vector<std::string> actuators, coordinates;
  bool has_tables() const;
  bool empty() const { return !has_tables() && field.empty(); }
};

// The monomials of n variables of total degree <= d in graded order (1, u1..un, u1^2, u1 u2, ...;
// within a degree lexicographically descending).
std::vector<std::vector<int>> monomials_of(int n, int degree);
// prod_k u[k]^e[k] (the product taken in the order of k, then of the power).
inline double monomial_value(const int* e, int n, const double* u) noexcept {
  double m = 1;
  for (int k = 0; k < n; ++k)
    for (int p = 0; p < e[k]; ++p) m *= u[k];
  return m;
}
// The command that puts one carriage at q: c = q - e(c, dir) by fixed-point iteration (at most
// 10 steps; the reference's table_commands per actuator).
double table_command(const ActuatorTable& t, double q, int dir) noexcept;

// The approach directions of a described machine moved through readings in order (the fit, the
// simulation and the compensator share them): start sets every actuator's last reading to its
// lower limit (none: -inf, so the first move is from below) and its direction to +1; move
// updates both for the readings a (approach_direction: +1 from below, -1 from above, the last
// direction when it does not move). Arrays of num actuated joints; no allocation.
void described_approach_start(const Description& d, double* last, int* dir) noexcept;
void described_approach_move(int n, const double* a, double* last, int* dir) noexcept;

// The field's residual r at commanded coordinates x (both f.center.size() values); 0 without a field.
void described_field_residual(const DescribedResidualField& f, const double* x, double* r) noexcept;
// The commands a - e(a) of every actuator with a table (others copied); dir: per actuator +1 / -1,
// or nullptr for the mean of both directions. a and out may be the same array.
void described_table_commands(const DescribedSecondStage& s, const double* a, const int* dir, double* out) noexcept;

// The "second_stage" object of the described calibration file, file units (the actuators' and
// commanded coordinates' column names carry them: <joint>_mm | <joint>_deg, x_mm ... gamma_deg):
// {"tables": [{"actuator": "leg1_mm", "position": [...], "error": [...], "backlash": b}, ...],
//  "field": {"degree": d, "coordinates": ["x_mm", ...], "center": [...], "scale": [...],
//            "terms": [{"exponents": [...], "coefficients": [...]}, ...]}, "fit": {...}}.
// The reader throws Error naming `source` and the key (second_stage.tables[1].position, ...).
std::string described_second_stage_to_json(const DescribedSecondStage& s);
DescribedSecondStage described_second_stage_from_json(const std::string& text, const std::string& source);

}  // namespace pdcal
