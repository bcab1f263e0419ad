// The files of a plan on the mechanism (plan_measurements.hpp): PLAN.csv, the configurations in
// the order to run them, and the summary JSON.
#pragma once
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "plan/plan_measurements.hpp"

namespace pdcal {

// PLAN.csv: step, selection_order (1-based), candidate (0-based row of the candidate set),
// x_mm, y_mm, z_mm, alpha_deg, beta_deg, gamma_deg, g1_mm..g5_mm; rows in run order.
std::string plan_to_csv(const PlanRun& r);
// The summary JSON: index, value, rank, method, scaling and column scales, identifiable and
// redundant errors, n_candidates, per-cycle history, timings, the selection and run order.
std::string plan_to_json(const PlanRun& r);

// The parts of the summary JSON any plan shares (a described mechanism's too): a finite number
// or null; "predicted_error" and "certificate" into j; the search's per-cycle "history".
nlohmann::ordered_json finite_or_null(double v);
void plan_design_json(const PredictedError& predicted, double lever_mm, int repeats, const TrackerNoise& noise,
                      const std::vector<std::string>& unknowns, const PlanCertificate& c, nlohmann::ordered_json& j);
nlohmann::ordered_json plan_history_json(const PlanResult& res);

}  // namespace pdcal
