// The second compensation stage (issue 12; docs/nongeometric.md): what the geometric
// calibration leaves, in two controller-friendly forms, fitted by second_stage_fit.hpp and
// stored in the calibration file (version 2, key "second_stage"):
//  (a) per-actuator error tables: the carriage's error e_i(q, dir) = table_i(q) - dir b_i / 2
//      (linear interpolation between nodes, constant beyond them; b_i the lost motion, dir
//      +1 when the actuator approaches from below, -1 from above, 0 for the mean); the
//      compensation commands q - e(q) (the form of LinuxCNC's joint compensation files);
//  (b) a smooth residual field of the tool pose over the workspace: r(T) = measured - predicted
//      tool pose [x y z alpha beta] as polynomials of total degree <= d in the normalised
//      target u = (T - center) / scale; the compensation aims the model at T - r(T).
// Part of the runtime: evaluation allocates nothing and throws nothing.
#pragma once
#include <array>
#include <string>
#include <vector>

#include "pdcal/mechanism.hpp"

namespace pdcal {

struct ActuatorTable {
  std::vector<double> position_mm;  // nodes, strictly increasing; empty: no table
  std::vector<double> error_mm;     // the carriage's error at each node (mean of both directions)
  double backlash_mm = 0;           // lost motion b (the error is table - dir b / 2)
  bool empty() const { return position_mm.empty() && backlash_mm == 0; }
};

struct ResidualField {
  int degree = -1;                            // -1: no field
  Vec5 center = Vec5::Zero(), scale = Vec5::Ones();
  std::vector<std::array<int, 5>> exponents;  // one monomial per term
  Eigen::MatrixXd coefficients;               // terms x 5 (mm, mm, mm, rad, rad)
  bool empty() const { return degree < 0 || exponents.empty(); }
};

struct SecondStage {
  std::array<ActuatorTable, 5> tables;
  ResidualField field;
  std::string fit_json;  // how it was chosen (cross-validation; second_stage_fit.hpp), kept as is
  bool has_tables() const;
  bool empty() const { return !has_tables() && field.empty(); }
};

// The monomials of 5 variables of total degree <= d, in graded order (1, u1..u5, u1^2, ...).
std::vector<std::array<int, 5>> monomials(int degree);
// The error table's value at q (mm) for direction dir (+1, -1, 0).
double table_error(const ActuatorTable& t, double q, int dir) noexcept;
// The field's residual r(T) at a tool pose T = [x y z alpha beta] (mm, rad); zero without a field.
Vec5 field_residual(const ResidualField& f, const Vec5& tool) noexcept;
// The commands that put each carriage at q: q - e(q_cmd), by fixed-point iteration (at most 10 steps).
// dir: per actuator +1 / -1, or nullptr for the mean of both directions.
Vec5 table_commands(const SecondStage& s, const Vec5& q, const int* dir) noexcept;

// The "second_stage" object of the calibration file (JSON text) and back; the reader throws
// Error naming `source` and the key (second_stage.tables[1].position_mm, ...).
std::string second_stage_to_json(const SecondStage& s);
SecondStage second_stage_from_json(const std::string& text, const std::string& source);

}  // namespace pdcal
