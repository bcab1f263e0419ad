// One case of the second-stage study (issue 12; docs/nongeometric.md): identify the geometric
// errors from a simulated campaign, fit the second stage on its identification rows (tables
// alone, field alone, both), then command the verification targets, compensated each way, on
// the simulated machine with its non-geometric errors (after the identification campaign: the
// same clock, the same last commands) and measure the tool in the calibration's base frame.
#pragma once
#include "pdcal/identification.hpp"
#include "pdcal/second_stage_fit.hpp"
#include "pdcal/simulation.hpp"

namespace pdcal {

struct SecondStageCase {
  Calibration calibration;                   // geometric, with the stage fitted on both forms
  SecondStageFit tables_fit, field_fit, both_fit;
  PoseErrors before;                         // nominal commands, the simulation's (both sets)
  PoseErrors geometric, tables, field, both; // verification set, compensated each way
  double identify_time_s = 0, fit_time_s = 0;
};

// Commands tool targets (N x 6, calibration base frame; the verify poses' target_tool) in
// order on the machine of `sim` after its identification campaign, compensated by `comp`
// (approach directions from the run order), and returns the errors against the targets.
PoseErrors check_compensation_nongeometric(const Mechanism& m, const SimulationResult& sim, const Compensator& comp,
                                           const Eigen::Isometry3d& cal_tracker_to_base, const MatrixXdR& tool_targets,
                                           const std::vector<std::string>& set, const std::vector<int>& config);

SecondStageCase run_second_stage_case(const Mechanism& m, const SimulationResult& sim, const IdentifyOptions& io,
                                      const SecondStageOptions& so = {});

}  // namespace pdcal
