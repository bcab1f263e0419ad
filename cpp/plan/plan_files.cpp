// The plan's files (plan_files.hpp).
#include "plan/plan_files.hpp"

#include <cmath>

#include <nlohmann/json.hpp>

#include "core/table.hpp"

namespace pdcal {

namespace {

void design_json(const PlanRun& r, nlohmann::ordered_json& j) {
  plan_design_json(r.predicted, r.lever_mm, r.repeats, r.noise, r.design_columns, r.certificate, j);
  if (r.target_error_mm > 0)
    j["target_error"] = {{"target_mm", r.target_error_mm}, {"n", r.result.selected.size()}, {"n_min", r.target_n_min}};
  else
    j["target_error"] = nullptr;
}

}  // namespace

nlohmann::ordered_json finite_or_null(double v) {
  if (std::isfinite(v)) return v;
  return nullptr;
}

void plan_design_json(const PredictedError& predicted, double lever_mm, int repeats, const TrackerNoise& noise,
                      const std::vector<std::string>& unknowns, const PlanCertificate& c, nlohmann::ordered_json& j) {
  nlohmann::ordered_json pe;
  pe["position_mm"] = finite_or_null(predicted.position_mm);
  pe["orientation_deg"] = finite_or_null(predicted.orientation_deg);
  pe["lever_mm"] = lever_mm;
  pe["repeats"] = repeats;
  pe["tracker_noise"] = nlohmann::ordered_json::parse(tracker_noise_json(noise));
  pe["unknowns"] = unknowns;
  j["predicted_error"] = pe;
  if (c.done) {
    const Relaxation& x = c.relaxation;
    nlohmann::ordered_json cj;
    cj["criterion"] = c.criterion;
    cj["efficiency"] = finite_or_null(c.efficiency.upper);
    cj["efficiency_lower"] = finite_or_null(c.efficiency.lower);
    cj["best_index"] = finite_or_null(c.best_index);
    cj["bound_per_n"] = finite_or_null(c.bound_per_n);
    cj["relaxation"] = {{"value", finite_or_null(x.value)}, {"bound", finite_or_null(x.bound)},
                        {"gap", finite_or_null(x.gap)},     {"tolerance", x.tolerance},
                        {"converged", x.converged},         {"rounds", x.rounds},
                        {"iterations", x.iterations},       {"active", x.support.size()}};
    j["certificate"] = cj;
  } else {
    j["certificate"] = nullptr;
  }
}

nlohmann::ordered_json plan_history_json(const PlanResult& res) {
  nlohmann::ordered_json hist = nlohmann::ordered_json::array();
  for (const PlanCycle& c : res.cycles) {
    nlohmann::ordered_json h;
    h["cycle"] = c.cycle;
    h["set_size"] = c.set_size;
    h["index_after_add"] = finite_or_null(c.index_after_add);
    h["index_best_delete"] = finite_or_null(c.index_best_delete);
    h["deleted"] = c.deleted;
    hist.push_back(h);
  }
  return hist;
}

std::string plan_to_csv(const PlanRun& r) {
  Table t;
  t.source = "plan";
  const int n = static_cast<int>(r.run_order.size());
  std::vector<std::string> cols{"step", "selection_order", "candidate"};
  MatrixXdR idx(n, 3);
  for (int i = 0; i < n; ++i) {
    idx(i, 0) = i + 1;
    idx(i, 1) = r.run_order[i] + 1;
    idx(i, 2) = r.candidate[i];
  }
  set_table_columns(&t, cols, idx);
  set_table_columns(&t, pose5_columns(), r.poses);
  std::vector<std::string> qc{"gamma_deg"};
  for (auto& c : q_columns()) qc.push_back(c);
  set_table_columns(&t, qc, r.ik);
  return format_table(t);
}

std::string plan_to_json(const PlanRun& r) {
  nlohmann::ordered_json j;
  j["index"] = r.index;
  j["value"] = finite_or_null(r.result.index_value);
  j["value_unscaled"] = finite_or_null(r.index_value_unscaled);
  j["rank"] = r.result.rank;
  j["n"] = static_cast<int>(r.result.selected.size());
  j["method"] = r.method;
  j["model"] = r.model;
  j["jacobian"] = r.jacobian;
  j["candidates"] = r.candidates_source;
  j["n_candidates"] = r.n_candidates;
  nlohmann::ordered_json sc;
  sc["kind"] = r.scaling;
  nlohmann::ordered_json scales = nlohmann::ordered_json::object();
  for (std::size_t i = 0; i < r.column_keys.size(); ++i) scales[r.column_keys[i]] = r.column_scales[i];
  sc["column_scales"] = scales;
  j["scaling"] = sc;
  j["identifiable"] = r.column_keys;
  j["redundant"] = r.redundant;
  j["history"] = plan_history_json(r.result);
  j["selected"] = r.result.selected;
  j["run_order"] = r.run_order;
  j["travel_run_order_mm"] = r.travel_run_order_mm;
  j["travel_selection_order_mm"] = r.travel_selection_order_mm;
  j["exact_evaluations"] = r.result.exact_evaluations;
  j["pruned"] = r.result.pruned;
  design_json(r, j);
  nlohmann::ordered_json tm;
  tm["identifiability_s"] = r.time_identifiability_s;
  tm["ik_s"] = r.time_ik_s;
  tm["jacobians_s"] = r.time_jacobians_s;
  tm["search_s"] = r.time_search_s;
  tm["order_s"] = r.time_order_s;
  tm["certificate_s"] = r.time_certificate_s;
  tm["total_s"] = r.time_total_s;
  j["timings"] = tm;
  return j.dump(2) + "\n";
}

}  // namespace pdcal
