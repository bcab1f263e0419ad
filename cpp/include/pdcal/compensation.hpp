// Compensation: actuator commands that bring the tool to a target pose given in the
// calibration's base frame {O1'} (tool x, y, z, alpha, beta; gamma follows the mechanism).
//  - Model: the exact inverse kinematics of the identified machine. The tool target is
//    mapped through the base errors (x0..c0) and the tool offset (t + dt) to a pose of {O2}
//    in the model frame, then Newton on the five commanded coordinates X' (each evaluation
//    the closed-form ik_solve of the identified geometry, gamma from the structural model)
//    until the tool position and alpha, beta match the target exactly.
//  - Paper: the paper's Q_a = Q_n - dQ'_n with dQ'_n = H_n dW' (Eq. 35; H the paper's
//    analytic identification Jacobian at the nominal machine and the target configuration),
//    then the nominal inverse kinematics of the adjusted target.
// The per-move call (Compensator::compensate) allocates nothing, throws nothing, runs a
// bounded number of iterations and returns a KinCode.
#pragma once
#include <string>
#include <vector>

#include "pdcal/calibration.hpp"
#include "pdcal/kinematics.hpp"

namespace pdcal {

// Model: exact IK of the identified machine; Paper: the paper's Q_a = Q_n - dQ'_n (Eq. 35).
enum class CompensationMethod { Model, Paper };
// "model" or "paper".
std::string to_string(CompensationMethod m);
// "model" | "paper"; throws Error naming an unknown name.
CompensationMethod compensation_method_from_string(const std::string& s);

// The method, the iteration bound and tolerances of the Newton solve, the stroke check.
struct CompensationOptions {
  CompensationMethod method = CompensationMethod::Model;
  int max_iterations = 20;        // Newton iterations (capped at 100): the time bound
  double tolerance_mm = 1e-10;    // on the tool position residual
  double tolerance_rad = 1e-12;   // on the alpha, beta residuals
  bool check_limits = true;       // commands outside the strokes -> KinCode::ActuatorLimit
  // The calibration's second stage (second_stage.hpp), when it has one: the residual field
  // (the model aims at T - r(T)) and the actuator error tables (commands q - e(q)). Off for a
  // controller that applies the tables itself (LinuxCNC's joint compensation files).
  bool apply_field = true;
  bool apply_tables = true;
};

// One compensated target: the commands, the predicted gamma, the reached pose, the convergence.
struct CompensationDetail {
  Vec5 q = Vec5::Zero();      // commands g1..g5 (mm)
  double gamma = 0;           // predicted tool gamma in the base frame (rad)
  Vec6 X = Vec6::Zero();      // the pose of {O2} in {O1} the identified machine reaches
  int iterations = 0;
  double residual_mm = 0;     // final max |tool position - target|
  double residual_rad = 0;    // final max |alpha, beta - target|
};

// Compensated actuator commands of one machine: built once (allocates, may throw), then called per move.
class Compensator {
 public:
  // The identified machine of a calibration (its errors and structural model).
  Compensator(const Mechanism& m, const Calibration& c, const CompensationOptions& o = {});
  // Any machine given by its errors (e.g. the true one, in tests).
  Compensator(const Mechanism& m, const ErrorVector& e, StructuralModel model, const CompensationOptions& o = {});

  // The controller call. target: tool x, y, z (mm), alpha, beta (rad) in the base frame.
  // Writes q_out[0..4] (mm) and *gamma_out (rad; may be null). Returns 0 (KinCode::Ok) or
  // another KinCode value; on failure the outputs are left unchanged.
  int compensate(const double target[5], double q_out[5], double* gamma_out) const noexcept;
  // The same with details. approach: per actuator +1 / -1 (the direction the next move comes
  // from) for the tables' backlash, or nullptr for the mean of both directions.
  KinStatus solve(const Vec5& target, CompensationDetail* out, const int* approach = nullptr) const noexcept;
  // N x 5 targets -> N x 6 [g1..g5, gamma]; throws Error naming the first failing row (0-based)
  // with `what` (e.g. the file name) as prefix.
  MatrixXdR compensate_batch(const MatrixXdR& targets, const std::string& what = "targets") const;

  const Geometry& geometry() const { return g_; }              // the compensated machine's geometry
  const CompensationOptions& options() const { return o_; }   // the options it was built with
  StructuralModel model() const { return model_; }            // its structural model
  const SecondStage& second_stage() const { return stage_; }  // the calibration's (empty otherwise)

 private:
  KinStatus solve_geometric(const Vec5& target, CompensationDetail* out) const noexcept;
  SecondStage stage_;
  Nominal nom_;
  ErrorVector e_;
  Geometry g_, gn_;
  StructuralModel model_;
  CompensationOptions o_;
};

// The exact tool-pose inverse kinematics of a machine: X' of {O2} (and gamma) such that the
// tool pose in the base frame has position and alpha, beta equal to `target`.
// No allocation, no exception, at most o.max_iterations (capped at 100) Newton steps.
KinStatus tool_ik_solve(const Geometry& g, StructuralModel model, const Vec5& target, const CompensationOptions& o,
                        const std::array<double, 5>* lo, const std::array<double, 5>* hi,
                        CompensationDetail* out) noexcept;

// Nominal tool poses (N x 6: P, Euler X-Y-Z incl. the nominal gamma) of targets X' of {O2}
// (N x 5): the target tool poses a campaign's configurations stand for.
MatrixXdR nominal_tool_targets(const Mechanism& m, StructuralModel model, const MatrixXdR& targets);

}  // namespace pdcal
