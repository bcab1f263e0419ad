// The virtual prototype of a described mechanism: a machine with given or random generic errors
// (pdcal/described_errors.hpp) is commanded to target poses (the commanded coordinates) with the
// nominal inverse kinematics; the exact FK of the true machine (apply_described_errors) gives where
// its reflectors are; a laser tracker placed where the user says sees them with its point noise
// (TrackerNoise: the default anisotropic model), or none. The output is the description's
// measurement table (pdcal/described_measurement.hpp) and the truth. Deterministic for a seed.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "pdcal/described_calibration.hpp"
#include "pdcal/described_kinematics.hpp"
#include "pdcal/described_measurement.hpp"
#include "pdcal/identification.hpp"
#include "pdcal/nongeometric.hpp"
#include "pdcal/simulation.hpp"

namespace pdcal {

// A non-geometric error of one actuated joint (the actuator's engine units: mm, or rad for a
// revolute one): when the machine moves, its reading a becomes a + e(a, dir) with
//   e = scale_ppm 1e-6 (a - lower limit) + amplitude sin(2 pi a / period + phase) - dir backlash / 2
// (lead_screw_error; period 0: no periodic error; the lower limit 0 without limits), dir +1 when it
// approaches from below (described_approach_move: the row order, the first move from the lower
// limits), as the reference's non-geometric actuators (pdcal/nongeometric.hpp).
struct DescribedActuatorError {
  double scale_ppm = 0, amplitude = 0, period = 0, phase_rad = 0, backlash = 0;
};
double described_actuator_error(const DescribedActuatorError& e, double a, double lower, int dir);
// The actuator errors of a JSON text {"actuators": {"leg1_mm": {"scale_ppm": 100, "amplitude":
// 0.005, "period": 5, "phase_deg": 0, "backlash": 0.01}, ...}} (file units of each column: mm or
// deg; actuators not named have none); Error naming `source` and the key.
std::vector<DescribedActuatorError> described_actuator_errors_from_json(const Description& d, const std::string& text,
                                                                        const std::string& source);

struct DescribedSimulationOptions {
  NoiseKind noise = NoiseKind::Point;  // none or point (the pose-level noise is the reference's)
  TrackerNoise tracker;
  int repeats = kDefaultRepeats;
  std::uint64_t seed = 1;              // the noise's stream
  Eigen::Isometry3d tracker_pose_in_base = default_tracker_pose();  // x_base = T x_tracker
  double missing_fraction = 0;         // identify set: each reflector point left empty with this probability
  int outliers = 0;                    // identify set: points displaced by outlier_mm in a random direction
  double outlier_mm = 1.0;
  // The campaign's clock (time stamps when either is > 0) and the tracker's drift, a rigid motion
  // linear in time (a point x seen at x + t (w x x + u), t in hours, tracker frame), with the home
  // configuration measured (set drift) every drift_check_every configurations (drift_check_positions).
  double seconds_per_config = 0, seconds_per_repeat = 0;
  Vec3 drift_translation_mm_per_h = Vec3::Zero(), drift_rotation_rad_per_h = Vec3::Zero();
  int drift_check_every = 0;
  std::vector<DescribedActuatorError> actuator_errors;  // empty: none; else one per actuated joint
};

struct DescribedSimulation {
  DescribedMeasurementTable table;   // identify configurations, then verify, repeat-minor
  Eigen::VectorXd errors;            // the true machine's (engine units)
  std::vector<std::string> set;      // per configuration
  std::vector<int> config;
  Eigen::MatrixXd targets, reached;  // N x commanded: commanded, and the true machine's tool pose there
  Eigen::MatrixXd actuators;         // N x actuators: the nominal IK's readings
  DescribedErrorStats identify_before, verify_before;  // reached against targets
  DescribedSimulationOptions options;
  int n_missing = 0;
  std::vector<std::string> outliers;  // "identify config C repeat R reflector K"
};

// n distinct reachable configurations of the description's workspace grid, seeded (N x commanded,
// engine units); Error when the grid has fewer.
Eigen::MatrixXd random_described_configurations(const DescribedModel& m, int n, std::uint64_t seed);
// The study's tolerances over an error set ("full" or one of pdcal.error_sets): 0.2 mm on every joint
// origin's translation and every prismatic offset, 0.02 deg on every revolute offset, 0 on the
// origins' rotations, outside the set and on the errors the closures cannot take up
// (DescribedErrorJacobian::breaks_closure at home: a planar loop's out-of-plane errors), engine units,
// one per described_errors().
Eigen::VectorXd default_described_tolerances(const DescribedModel& m, const std::string& error_set);
// Errors drawn uniformly in [-tolerance, tolerance] (one per described_errors(), engine units), seeded.
Eigen::VectorXd random_described_errors(const Eigen::VectorXd& tolerance, std::uint64_t seed);

// Simulates the campaign; identify / verify: N x commanded targets. Error naming the set and the
// configuration when a target is unreachable, outside the actuator limits, or the true machine's FK
// fails there.
DescribedSimulation simulate_described(const DescribedModel& nominal, const Eigen::VectorXd& errors,
                                       const Eigen::MatrixXd& identify, const Eigen::MatrixXd& verify,
                                       const DescribedSimulationOptions& o);
// Where a machine (its errors folded in: `truth`) with actuator errors takes the tool when moved
// through the readings in order (N x actuators, rows in the order moved): N x commanded. Error
// naming the row when its FK does not converge.
Eigen::MatrixXd described_machine_reached(const DescribedModel& truth, const std::vector<DescribedActuatorError>& ae,
                                          const Eigen::MatrixXd& readings);

// The truth file: mechanism (fingerprint), seed, noise, repeats, errors by name (file units), the
// tracker pose (4 x 4), and per configuration the target and the reached pose.
std::string described_truth_to_json(const DescribedModel& nominal, const DescribedSimulation& s);

}  // namespace pdcal
