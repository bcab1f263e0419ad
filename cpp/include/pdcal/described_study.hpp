// The accuracy study of a described mechanism (the virtual prototype's Monte Carlo): per seed, a
// machine with errors drawn within the tolerances, a simulated campaign (identify configurations
// from the grid or a plan, verify configurations drawn from the grid), the identification, and the
// verification error judged on the simulated true machine: where the identified model puts the tool
// at each verify configuration against where the true machine's tool is, seen through the tracker
// and expressed in the calibration's base frame (the frame its tracker pose defines). Compared
// with the covariance's prediction of that error (DescribedCalibration::predicted_verify_position_mm).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "pdcal/described_compensation.hpp"
#include "pdcal/described_identification.hpp"
#include "pdcal/described_simulation.hpp"

namespace pdcal {

// One case: the calibration and its verification on the truth.
struct DescribedStudyCase {
  std::uint64_t seed = 0;
  DescribedCalibration calibration;
  DescribedIdentifyReport report;
  double before_mm = 0;     // the simulation's mean verify-set position error (nominal commands)
  double verify_mm = 0;     // mean over the verify set of |identified model's tool - true tool| (commanded positions)
  double predicted_mm = 0;  // the covariance's prediction of verify_mm
};
// Identifies from the simulation and judges the calibration on its truth.
DescribedStudyCase described_study_case(const DescribedModel& nominal, const DescribedSimulation& sim,
                                        const DescribedIdentifyOptions& io);

// A calibration's compensation judged on the simulated true machine: each target of `set` compensated
// (DescribedCompensator on the calibration), the readings commanded on the true machine, its tool seen
// through the tracker and expressed in the calibration's base frame, against the target (the
// verification's point: the tool frame with three reflectors or more, else the first reflector,
// position only). Before: the nominal machine's commands (the simulation's readings) on the true
// machine, in its own base frame.
struct DescribedCompensationCheck {
  std::vector<int> config;
  std::vector<double> before_mm, after_mm, before_deg, after_deg;
  DescribedErrorStats before, after;
};
DescribedCompensationCheck described_compensation_check(const DescribedModel& nominal, const DescribedSimulation& sim,
                                                        const DescribedCalibration& c, const std::string& set = "verify");

struct DescribedStudyOptions {
  int seeds = 20;
  std::uint64_t first_seed = 1;
  int n_identify = 40, n_verify = 20;
  Eigen::MatrixXd identify;          // N x commanded identify targets (a plan); empty: drawn per seed
  Eigen::VectorXd tolerance;         // per described_errors(); empty: default_described_tolerances(error_set)
  std::string error_set = "full";    // the draw's (when no tolerance) and the identification's
  DescribedSimulationOptions simulation;  // noise, repeats, tracker pose (the seed is the case's)
  DescribedIdentifyOptions identification;
};
struct DescribedStudy {
  std::string mechanism;
  std::vector<DescribedStudyCase> cases;
  double mean_before_mm = 0, mean_verify_mm = 0, mean_predicted_mm = 0;
  double ratio = 0;  // mean_verify_mm / mean_predicted_mm
};
DescribedStudy run_described_study(const DescribedModel& nominal, const DescribedStudyOptions& o);
std::string described_study_summary(const DescribedStudy& s);
std::string described_study_to_json(const DescribedStudy& s);

}  // namespace pdcal
