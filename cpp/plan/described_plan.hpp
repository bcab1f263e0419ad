// Measurement planning on a described mechanism (URDF + closures YAML, docs/mechanisms.md): the
// same search (planning.hpp), relaxation and certificate (design.hpp) and run order (tour.hpp) as
// the reference mechanism's plan_measurements, on the description's own candidates, errors and
// design model. One entry, plan_described: a DescribedPlanSetup in, a DescribedPlanRun out.
//
// Steps of plan_described:
//  1. the candidates: the workspace grid's configurations that IK reaches from home within the
//     actuator limits and away from a singularity (status 0 of check_described_workspace), or the
//     rows of a CSV (each must be: Error naming the row);
//  2. the identifiable errors: described_identifiability on the error set (default full), the
//     tracker's SE(3) pose first, on identifiability_n seeded reachable grid configurations;
//  3. their blocks: for OT and O1..O5 the 6 x k tool-pose Jacobians (DescribedErrorJacobian::tool
//     at the k identifiable errors); for I the design model's 6 x p information blocks (p = 6 + k:
//     the tracker pose, then the errors) from the K reflectors' points in the tracker frame,
//     whitened by the tracker noise, times the repeats (information_block, design_model.hpp);
//  4. the workspace weight W (mean over design.workspace_n seeded reachable grid configurations of
//     J^T diag(1, 1, 1, L^2, L^2, L^2) J, J the tool's position and rotation-vector error in the
//     unknowns; the orientation counts only when the description commands an angle);
//  5. plan_configurations (or the seeded random baseline), the full-rank check, the predicted
//     error (I(S) on W's position and orientation parts), the certificate (O1 and I);
//  6. the run order: actuator_tour from the home configuration's actuators.
#pragma once
#include <functional>
#include <string>
#include <vector>

#include "pdcal/described_identifiability.hpp"
#include "pdcal/described_kinematics.hpp"
#include "plan/plan_measurements.hpp"

namespace pdcal {

// The request. design's model is not used (a description has its joints); its noise, repeats,
// tracker pose, lever and workspace sample are.
struct DescribedPlanSetup {
  int n = 30;
  ObservabilityIndex index = ObservabilityIndex::OT;
  PlanMethod method = PlanMethod::SFFS;
  bool random = false;  // the baseline: n distinct candidates drawn with `seed` (random_plan)
  unsigned seed = 1;
  std::string error_set = "full";
  int identifiability_n = 60;
  unsigned identifiability_seed = 1;
  int threads = 0;
  int max_cycles = 1000;
  DesignModel design;
  bool certificate = true;  // O1 and I
  double certificate_tolerance = RelaxationOptions().tolerance;
  std::string candidates_source = "workspace grid";
};

// The candidate configurations: poses (N x commanded, engine units), IK from home (q, one per
// row, nv values) and the actuators (N x actuators); rows: each one's row in its source (the grid
// or the CSV, 0-based).
struct DescribedCandidates {
  Eigen::MatrixXd poses, actuators;
  std::vector<Eigen::VectorXd> q;
  std::vector<int> rows;
};
// poses nullptr: the workspace grid's runnable configurations; else every row (Error naming
// `source` and the row that IK cannot reach from home or that is outside the actuator limits).
DescribedCandidates described_plan_candidates(const DescribedModel& m, const Eigen::MatrixXd* poses,
                                              const std::string& source, int threads);

// The identifiable errors of the set (indices into described_errors(), ascending) and the
// identifiability analysis they come from.
std::vector<int> described_plan_errors(const DescribedModel& m, const DescribedPlanSetup& s,
                                       DescribedIdentifiability* analysis = nullptr);
// The blocks of the candidates (row-major 6N x k or 6N x (6 + k)): the tool-pose Jacobians at the
// errors, or (design) the information blocks of the I index.
MatrixXdR described_tool_blocks(const DescribedModel& m, const DescribedCandidates& c, const std::vector<int>& errors,
                                int threads);
MatrixXdR described_design_blocks(const DescribedModel& m, const DescribedCandidates& c,
                                  const std::vector<int>& errors, const DesignModel& d);
// The workspace weights W over the unknowns [tracker pose, errors] (design_model.hpp's DesignWeights).
DesignWeights described_design_weights(const DescribedModel& m, const std::vector<int>& errors, const DesignModel& d);

// The result: the plan in run order and the search's record.
struct DescribedPlanRun {
  std::string mechanism, index, method, error_set, candidates_source;
  int n_candidates = 0;
  std::vector<int> errors;                  // identifiable errors (indices into described_errors())
  std::vector<std::string> error_names;     // their names
  std::vector<std::string> redundant;       // the analysis' redundant errors
  std::vector<std::string> breaks_closure;  // left out (the loops cannot take them up)
  std::vector<std::string> design_columns;  // the unknowns of the I index and the prediction
  PlanResult result;                        // selected: candidate indices, in order of selection
  std::vector<int> run_order;               // run_order[r] = position in result.selected
  std::vector<int> candidate;               // candidate index of each row (run order)
  std::vector<int> source_row;              // its row in the grid or the CSV (0-based)
  Eigen::MatrixXd poses, actuators;         // n x commanded, n x actuators (mm, rad), run order
  std::vector<std::string> pose_columns, actuator_columns;
  double travel_run_order_mm = 0, travel_selection_order_mm = 0;
  PredictedError predicted{std::nan(""), std::nan("")};
  double lever_mm = 0;
  int repeats = 0;
  TrackerNoise noise;
  PlanCertificate certificate;
  double time_identifiability_s = 0, time_candidates_s = 0, time_jacobians_s = 0, time_search_s = 0,
         time_certificate_s = 0, time_order_s = 0, time_total_s = 0;
};

// Plans on `candidates` (N x commanded, engine units; nullptr: the workspace grid). Error on bad
// input: n <= 0 or larger than the candidates (naming both), an unreachable candidate row, an
// unknown error set, a set below full rank.
DescribedPlanRun plan_described(const DescribedModel& m, const Eigen::MatrixXd* candidates,
                                const DescribedPlanSetup& s,
                                const std::function<void(const PlanProgress&)>& progress = nullptr,
                                const PlanStageFn& stage = nullptr);

// PLAN.csv: step, selection_order (1-based), candidate (0-based), the commanded pose columns
// (pose_column: x_mm ... gamma_deg, file units), the actuator columns (actuator_column); rows in
// run order: a targets file for simulate --mechanism M --identify.
std::string described_plan_to_csv(const DescribedPlanRun& r);
// The summary JSON (plan_to_json's keys where they apply, and the description's):
// plan/described_plan_files.cpp.
std::string described_plan_to_json(const DescribedPlanRun& r);

}  // namespace pdcal
