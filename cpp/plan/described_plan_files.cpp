// The files of a plan on a described mechanism (described_plan.hpp): PLAN.csv and the summary JSON.
#include <nlohmann/json.hpp>

#include "core/table.hpp"
#include "plan/described_plan.hpp"
#include "plan/plan_files.hpp"

namespace pdcal {

std::string described_plan_to_csv(const DescribedPlanRun& r) {
  Table t;
  t.source = "plan";
  const int n = static_cast<int>(r.run_order.size());
  MatrixXdR idx(n, 3);
  for (int i = 0; i < n; ++i) {
    idx(i, 0) = i + 1;
    idx(i, 1) = r.run_order[i] + 1;
    idx(i, 2) = r.candidate[i];
  }
  set_table_columns(&t, {"step", "selection_order", "candidate"}, idx);
  set_table_columns(&t, r.pose_columns, MatrixXdR(r.poses));  // *_deg columns in degrees
  set_table_columns(&t, r.actuator_columns, MatrixXdR(r.actuators));
  return format_table(t);
}

std::string described_plan_to_json(const DescribedPlanRun& r) {
  nlohmann::ordered_json j;
  j["mechanism"] = r.mechanism;
  j["index"] = r.index;
  j["value"] = finite_or_null(r.result.index_value);
  j["rank"] = r.result.rank;
  j["n"] = static_cast<int>(r.result.selected.size());
  j["method"] = r.method;
  j["error_set"] = r.error_set;
  j["candidates"] = r.candidates_source;
  j["n_candidates"] = r.n_candidates;
  j["identifiable"] = r.error_names;
  j["redundant"] = r.redundant;
  j["breaks_closure"] = r.breaks_closure;
  j["pose_columns"] = r.pose_columns;
  j["actuator_columns"] = r.actuator_columns;
  j["history"] = plan_history_json(r.result);
  j["selected"] = r.result.selected;
  j["run_order"] = r.run_order;
  j["source_rows"] = r.source_row;
  j["travel_unit"] = "mm and deg (the actuator columns' units)";
  j["travel_run_order"] = r.travel_run_order_mm;
  j["travel_selection_order"] = r.travel_selection_order_mm;
  j["exact_evaluations"] = r.result.exact_evaluations;
  j["pruned"] = r.result.pruned;
  plan_design_json(r.predicted, r.lever_mm, r.repeats, r.noise, r.design_columns, r.certificate, j);
  nlohmann::ordered_json tm;
  tm["identifiability_s"] = r.time_identifiability_s;
  tm["candidates_s"] = r.time_candidates_s;
  tm["jacobians_s"] = r.time_jacobians_s;
  tm["search_s"] = r.time_search_s;
  tm["certificate_s"] = r.time_certificate_s;
  tm["order_s"] = r.time_order_s;
  tm["total_s"] = r.time_total_s;
  j["timings"] = tm;
  return j.dump(2) + "\n";
}

}  // namespace pdcal
