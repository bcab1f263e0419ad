// Measurement planning on the real mechanism, behind one entry (plan_measurements: a PlanSetup
// in, a PlanRun out) for both CLIs (pdcal_cpp plan and the Python pdcal plan) and the Python API:
// the candidate configurations (the workspace grid or a CSV), their identification Jacobians at
// the nominal machine on the identifiable errors only (or, for the I index, the design model's
// blocks: design_model.hpp), an optional column scaling, the search (planning.hpp), the
// certificate (design.hpp), and the plan in the order to run it (tour.hpp).
//
// Steps of plan_measurements:
//  1. identifiable set: model_identifiability on `identifiability_n` seeded random grid
//     configurations in the paper's reordered column order (paper_reordered_names(); for the
//     paper model 35 errors: all 44 but b1y, b2y, l2, l3, b3y, l6, l7, ty, y0), no scaling;
//  2. the candidates' nominal IK with the actuator limits checked (a plan must be runnable);
//  3. their 6 x k Jacobians straight into one row-major (6N x k) matrix (k identifiable
//     columns, in the 44-error order; no 44-column copy: 304,920 x 6 x 35 doubles = 512 MB);
//  4. column scaling, in place (PlanScaling, planning.hpp): none (mm and rad, as the paper),
//     rms (every column divided by its RMS norm per configuration over the candidates: the
//     stacked candidate matrix gets columns of norm sqrt(N)), expected (every column times its
//     parameter's expected size, IdentifiabilityOptions' 0.2 mm or 0.02 deg in rad);
//  5. plan_configurations;
//  6. the run order: a nearest-neighbour tour in actuator space (Euclidean norm of the
//     command change, mm) from the home pose's commands, improved by 2-opt with the start
//     fixed (an open path: the machine is not sent back home).
#pragma once
#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include "pdcal/design.hpp"
#include "pdcal/errormodel.hpp"
#include "pdcal/identifiability.hpp"
#include "pdcal/planning.hpp"
#include "plan/design_model.hpp"
#include "plan/tour.hpp"

namespace pdcal {

// The request: what to plan, and how.
struct PlanSetup {
  int n = 30;
  ObservabilityIndex index = ObservabilityIndex::OT;
  PlanMethod method = PlanMethod::SFFS;
  StructuralModel model = StructuralModel::Paper;
  std::string jacobian = "auto";  // auto (paper's analytic J for the paper model, exact otherwise) | paper | exact
  PlanScaling scaling = PlanScaling::None;
  int threads = 0;
  int identifiability_n = 60;
  unsigned identifiability_seed = 1;
  int max_cycles = 1000;
  // The baseline instead of a search: n distinct candidates drawn with the seed
  // (Rng::unmixed(seed), index = bits() % N, repeats drawn again; on the workspace grid the
  // same configurations as random_grid_poses(m, n, seed)). Reported as method "Random".
  bool random = false;
  unsigned seed = 1;
  std::string candidates_source = "workspace grid";  // for the report
  // The I index and every plan's predicted error (design_model.hpp); its model and threads
  // are those of the setup.
  DesignModel design;
  bool certificate = true;  // O1 and I: solve the relaxation, report the efficiency
  double certificate_tolerance = RelaxationOptions().tolerance;
  // > 0 (index I): the smallest n (up to target_max_n) whose predicted mean position error
  // after calibration is at most this (mm); n is then not used.
  double target_error_mm = 0;
  int target_max_n = 300;
};

// Stage messages ("identifiability", "ik", "jacobians", "search", "order") and the search's
// progress; both are called on the calling thread only.
using PlanStageFn = std::function<void(const std::string& stage, const std::string& detail)>;

// The continuous relaxation's verdict on the chosen set (design.hpp).
struct PlanCertificate {
  bool done = false;
  std::string criterion;            // "D" (index O1) or "I"
  DesignEfficiency efficiency;      // of the chosen set against the best design of n
  double best_index = 0;            // bound on the index of any n-set: O1 at most, I at least
  double bound_per_n = 0;           // O1: sqrt(n) times this bounds O1; I: this / n bounds I
  Relaxation relaxation;
};

// The result: the plan, the search's record and the timings of each step.
struct PlanRun {
  // The setup, as names.
  std::string index, method, model, jacobian, scaling, candidates_source;
  int n_candidates = 0;
  std::vector<int> columns;                // identifiable errors (0-based, 44-error order)
  std::vector<std::string> column_keys;    // their keys ("g1_mm", "phi1_deg", ...)
  std::vector<std::string> redundant;      // the identifiability analysis' redundant errors (bare names)
  std::vector<double> column_scales;       // multiplier of each column (1 for none)
  PlanResult result;                       // selected: candidate indices in order of selection
  // The plan in the order to run it: run_order[r] = position in result.selected.
  std::vector<int> run_order;
  std::vector<int> candidate;              // candidate index of each row (run order)
  MatrixXdR poses;                         // n x 5 (mm, rad), run order
  MatrixXdR ik;                            // n x 6 [gamma, g1..g5] (nominal IK), run order
  double index_value_unscaled = 0;         // the chosen set's index on the unscaled J (mm, rad)
  double travel_run_order_mm = 0;          // actuator-space path length from home, run order
  double travel_selection_order_mm = 0;    // the same in the order of selection
  std::vector<std::string> design_columns;  // the unknowns of the I index and the prediction
  PredictedError predicted{std::nan(""), std::nan("")};  // of the chosen set
  double lever_mm = 0;
  int repeats = 0;
  TrackerNoise noise;
  PlanCertificate certificate;
  double target_error_mm = 0;  // > 0: n was chosen for it
  int target_n_min = 0;        // the relaxation's lower bound on n for the target
  double time_identifiability_s = 0, time_ik_s = 0, time_jacobians_s = 0, time_search_s = 0,
         time_order_s = 0, time_certificate_s = 0, time_total_s = 0;
};

// Plans on `candidates` (N x 5, mm and rad; nullptr: the mechanism's workspace grid).
// Throws Error on bad input (n > N names both, a candidate that is unreachable or outside the
// actuator limits names its row).
PlanRun plan_measurements(const Mechanism& m, const MatrixXdR* candidates, const PlanSetup& s,
                          const std::function<void(const PlanProgress&)>& progress = nullptr,
                          const PlanStageFn& stage = nullptr);

// What any plan shares (the reference mechanism's here, a described mechanism's in
// plan/described_plan.hpp):
// - the search's options (weight: the I index's W, unused by the others);
PlanOptions plan_search_options(int n, ObservabilityIndex index, PlanMethod method, int threads, int max_cycles,
                                const std::function<void(const PlanProgress&)>& progress, const Eigen::MatrixXd& weight);
// - the seeded baseline: n distinct candidates of the blocks (Rng::unmixed(seed), index = bits() % N,
//   repeats drawn again), scored by a full SVD (index I: i_index with `weight`); method "Random";
PlanResult random_plan(const Eigen::Ref<const MatrixXdR>& blocks, ObservabilityIndex index, const Eigen::MatrixXd& weight,
                       int n, unsigned seed, double rank_tol = PlanOptions().rank_tol);
// - the relaxation of the index's own criterion (O1: D; I: I with `weight`) and the chosen set's
//   efficiency (call it for O1 and I only);
PlanCertificate plan_certificate(const Eigen::Ref<const MatrixXdR>& blocks, ObservabilityIndex index,
                                 const Eigen::MatrixXd& weight, const std::vector<int>& selected, double tolerance,
                                 int threads);
// - a chosen set below full rank is an Error in the user's terms: the equations, the unknowns (by_i:
//   the tracker pose and the errors), and how many configurations the greedy search needs.
void check_plan_full_rank(const MatrixXdR& blocks, const PlanResult& res, bool by_i, const std::string& index,
                          const std::string& candidates_source, int threads);

// The Jacobian of the setup's name: auto (the paper's analytic J for the paper model, exact
// otherwise), paper or exact; throws Error naming an unknown name.
JacobianMethod plan_jacobian(const std::string& name, StructuralModel model);

}  // namespace pdcal
