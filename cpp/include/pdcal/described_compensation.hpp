// Compensation of a described mechanism (pdcal/description.hpp): the actuator readings that bring
// the tool to commanded coordinates on the identified machine, and back.
//
// The identified machine is the description with the calibration's generic errors folded in
// (apply_described_errors, pdcal/described_errors.hpp), as a DescribedModel. The commanded
// coordinates are in the description's base frame: the calibration's errors include the root
// joints' origin errors (the tracker pose takes only the rigid base motion that identification
// cannot see, and those errors are held at 0), so the calibrated description is used as it is.
//
// The per-move calls (compensate, forward) allocate nothing and throw nothing after set-up, run a
// bounded number of Newton iterations (DescribedModel's), return a KinCode and leave their outputs
// unchanged on failure. Each is seeded with its own previous solution (a controller's moves are
// small), extrapolated along the previous step when that was small, and falls back to the
// previous solution itself and then to the home configuration when a seed fails. The seeds make a
// compensator stateful: one compensator per thread (a controller's servo thread).
#pragma once
#include <string>

#include "pdcal/described_calibration.hpp"
#include "pdcal/described_kinematics.hpp"
#include "pdcal/kinematics.hpp"

namespace pdcal {

struct DescribedCompensationOptions {
  bool check_limits = true;   // readings outside pdcal.actuator_limits -> KinCode::ActuatorLimit
  bool seed_previous = true;  // seed each call with the previous solution (else always home)
  // The calibration's second stage (pdcal/described_second_stage.hpp), when it has one: the field
  // aims the identified machine at T - r(T) (fixed-point steps, at most 30), the tables command
  // a - e(a, dir) with the approach directions of the calls' order (the first move from the lower
  // limits; reset_approach). Without a stage both are no-ops: the compensation is the geometric one.
  bool apply_tables = true;
  bool apply_field = true;
};

// The details of one call.
struct DescribedCompensationDetail {
  int iterations = 0;    // Newton iterations, both attempts together
  double residual = 0;   // final max residual (mm, or rad x 100 mm)
  bool from_home = false;  // the previous solution's seed failed (or was not used): solved from home
};

// The described calibration file `path` for `nominal`'s description: Error naming the file when it
// is not a described calibration (a reference mechanism's, say) or was made for another
// description (check_calibration_for: the message names both).
DescribedCalibration read_calibration_for(const DescribedModel& nominal, const std::string& path);

class DescribedCompensator {
 public:
  // The identified machine of a calibration: Error unless it was made for `nominal`'s description
  // (check_calibration_for: the message names both and `source`).
  DescribedCompensator(const DescribedModel& nominal, const DescribedCalibration& c, const std::string& source,
                       const DescribedCompensationOptions& o = {});
  // Any machine given by its errors (one per described_errors(), engine units; empty: the nominal
  // machine). Error on a size mismatch, a non-finite value or loops that no longer assemble.
  DescribedCompensator(const DescribedModel& nominal, const Eigen::VectorXd& errors,
                       const DescribedCompensationOptions& o = {});

  // The controller call: commanded coordinates (num_commanded(), description().commanded's order,
  // mm and rad) -> actuator readings (num_actuators(), mm or rad). 0 (KinCode::Ok) or another
  // KinCode value: InvalidInput (not finite), NotConverged, ActuatorLimit (status actuator 1-based).
  int compensate(const double* commanded, double* actuators) noexcept;
  KinStatus solve(const double* commanded, double* actuators, DescribedCompensationDetail* detail = nullptr) noexcept;
  // Forward kinematics of the identified machine: actuator readings -> the commanded coordinates
  // the tool reaches (no limit check).
  KinStatus forward(const double* actuators, double* commanded, DescribedCompensationDetail* detail = nullptr) noexcept;
  // Both seeds back to home (the approach directions kept).
  void reset() noexcept;
  // The approach directions back to the start: every actuator last at its lower limit.
  void reset_approach() noexcept;

  // N x commanded targets -> N x actuators readings, each row solved from home; the geometric
  // result does not depend on the rows' order, a second stage's lost motion does (the approach
  // directions follow the rows from the lower limits); Error naming `what` and the first failing
  // row (1-based).
  MatrixXdR compensate_batch(const Eigen::Ref<const MatrixXdR>& targets, const std::string& what = "targets");

  const DescribedModel& model() const { return model_; }  // the identified machine
  const Eigen::VectorXd& errors() const { return errors_; }
  int num_actuators() const { return model_.num_actuators(); }
  int num_commanded() const { return model_.num_commanded(); }
  const DescribedCompensationOptions& options() const { return o_; }
  const DescribedSecondStage& second_stage() const { return stage_; }
  // The home configuration's commanded coordinates and actuator readings (identified machine).
  const Eigen::VectorXd& home_commanded() const { return home_x_; }
  const Eigen::VectorXd& home_actuators() const { return home_a_; }

 private:
  struct Identified {};  // the private constructor's tag: `identified` has the errors folded in
  DescribedCompensator(Identified, DescribedModel identified, Eigen::VectorXd errors,
                       const DescribedCompensationOptions& o);
  // A call's seed: the last solution, extrapolated along the step from the one before when that
  // step was small (a controller's path: Newton then starts within the step's second order).
  struct Seed {
    Eigen::VectorXd last, before;
    bool has_before = false;
    void reset(const Eigen::VectorXd& home) noexcept;
    bool predict(Eigen::VectorXd& q) const noexcept;  // true when extrapolated
    void accept(const Eigen::VectorXd& q) noexcept;
  };
  template <class Solve>
  DescribedSolve seeded_solve(Seed& seed, const Solve& solve, DescribedCompensationDetail& det) noexcept;
  void commanded_of(double* commanded) const noexcept;  // of data_'s last placements
  void actuators_of(const Eigen::VectorXd& q, double* actuators) const noexcept;
  void aim_field() noexcept;     // x_: the target -> the aim T - r(aim)
  void apply_tables() noexcept;  // a_: the geometric readings -> the commands; dir_try_ their directions

  DescribedModel model_;
  Eigen::VectorXd errors_;
  DescribedCompensationOptions o_;
  DescribedData data_;
  Seed ik_seed_, fk_seed_;         // all joints
  Eigen::VectorXd q_, x_, a_;      // work: the joints, the commanded coordinates, the readings
  Eigen::VectorXd home_x_, home_a_;
  DescribedSecondStage stage_;
  Eigen::VectorXd aim_, r_, last_a_, a_geo_;  // the field's work; the approach's last (geometric) readings
  Eigen::VectorXi dir_, dir_try_;     // the approach directions
};

}  // namespace pdcal
