// Measurement planning: observability indices, the search over candidate blocks and the plan
// on the real mechanism (planning.py wraps these). Long calls release the GIL; progress
// callbacks come from the engine on the calling thread and take the GIL back.
#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include "app/commands_plan.hpp"
#include "pdcal/design.hpp"
#include "pdcal/planning.hpp"
#include "convert.hpp"
#include "registry.hpp"

namespace py = pybind11;
using namespace pdcal;
using namespace pdcal_py;

namespace {

// progress(cycle, set_size, index_value, action) and stage(stage, detail) from Python.
std::function<void(const PlanProgress&)> progress_fn(const py::object& cb) {
  const auto f = pdcal_py::gil_callback<int, int, double, std::string>(cb);
  if (!f) return nullptr;
  return [f](const PlanProgress& p) { f(p.cycle, p.set_size, p.index_value, p.action); };
}
PlanStageFn stage_fn(const py::object& cb) { return pdcal_py::gil_callback<const std::string&, const std::string&>(cb); }

void BindPlanChoices(py::module_& m) {
  pdcal_py::bind_choice<ObservabilityIndex>(
      m, "ObservabilityIndex", "OT = smax/smin (minimised); O1..O5 (maximised); I = trace(W M^-1) (minimised).",
      {{"OT", ObservabilityIndex::OT}, {"O1", ObservabilityIndex::O1}, {"O2", ObservabilityIndex::O2},
       {"O3", ObservabilityIndex::O3}, {"O4", ObservabilityIndex::O4}, {"O5", ObservabilityIndex::O5},
       {"I", ObservabilityIndex::I}},
      &observability_index_from_string);
  pdcal_py::bind_choice<PlanMethod>(
      m, "PlanMethod", "The search: SFFS, greedy forward selection or exchange.",
      {{"SFFS", PlanMethod::SFFS}, {"Greedy", PlanMethod::Greedy}, {"Exchange", PlanMethod::Exchange}},
      &plan_method_from_string);
  pdcal_py::bind_choice<PlanScaling>(
      m, "PlanScaling", "Column scaling of a plan: none (mm, rad), rms (each column by its RMS), expected sizes.",
      {{"None_", PlanScaling::None}, {"Rms", PlanScaling::Rms}, {"Expected", PlanScaling::Expected}},
      &plan_scaling_from_string);
  py::class_<SetScore>(m, "SetScore", "A set's rank and index.")
      .def_readonly("rank", &SetScore::rank, "number of nonzero singular values")
      .def_readonly("value", &SetScore::value, "the index on those values");
}

void BindPlanOptions(py::module_& m) {
  using O = PlanOptions;
  py::class_<O>(m, "PlanOptions", "Options of the search over candidate blocks (defaults: the engine's).")
      .def(py::init<>())
      .def_readwrite("n", &O::n, "configurations to select")
      .def_readwrite("index", &O::index, "observability index")
      .def_readwrite("method", &O::method, "the search")
      .def_readwrite("threads", &O::threads, "<= 0: all hardware threads")
      .def_readwrite("rank_tol", &O::rank_tol, "sigma > rank_tol * sigma_max counts as nonzero")
      .def_readwrite("max_cycles", &O::max_cycles, "SFFS: cycles; Exchange: exchange steps")
      .def_readwrite("initial", &O::initial, "Exchange: start set (size n); empty: the greedy result")
      .def_readwrite("weight", &O::weight, "index I: the k x k weight W of trace(W M^-1)")
      .def_readwrite("exact_search", &O::exact_search,
                     "True: the reference search of every candidate each step (same selection as the default "
                     "lazy search, slower)");
  using D = DesignModel;
  py::class_<D>(m, "DesignModel", "How the campaign is measured, for the I index and the predicted error.")
      .def(py::init<>())
      .def_readwrite("noise", &D::noise, "the tracker's noise model")
      .def_readwrite("repeats", &D::repeats, "measurements per configuration")
      .def_readwrite("lever_mm", &D::lever_mm, "orientation weighted into mm by this lever")
      .def_readwrite("workspace_n", &D::workspace_n, "grid configurations the error is averaged over")
      .def_readwrite("workspace_seed", &D::workspace_seed, "their seed");
  using S = PlanSetup;
  py::class_<S>(m, "PlanSetup", "Options of a plan on the mechanism (defaults: the engine's).")
      .def(py::init<>())
      .def_readwrite("n", &S::n, "configurations to choose")
      .def_readwrite("index", &S::index, "observability index")
      .def_readwrite("method", &S::method, "the search")
      .def_readwrite("model", &S::model, "structural model")
      .def_readwrite("jacobian", &S::jacobian, "auto (paper for the paper model, exact otherwise), paper or exact")
      .def_readwrite("scaling", &S::scaling, "column scaling: none, rms or expected")
      .def_readwrite("threads", &S::threads, "0 = all cores")
      .def_readwrite("identifiability_n", &S::identifiability_n, "configurations of the identifiability analysis")
      .def_readwrite("identifiability_seed", &S::identifiability_seed, "their seed")
      .def_readwrite("max_cycles", &S::max_cycles, "of the search")
      .def_readwrite("random", &S::random, "the baseline: n candidates drawn with `seed` instead of a search")
      .def_readwrite("seed", &S::seed, "of the random baseline")
      .def_readwrite("candidates_source", &S::candidates_source, "for the report")
      .def_readwrite("design", &S::design, "the I index's measurement model and the prediction's")
      .def_readwrite("certificate", &S::certificate, "O1 and I: solve the relaxation, report the efficiency")
      .def_readwrite("certificate_tolerance", &S::certificate_tolerance, "the relaxation's gap tolerance")
      .def_readwrite("target_error_mm", &S::target_error_mm, "> 0 (index I): choose n for this predicted error")
      .def_readwrite("target_max_n", &S::target_max_n, "the largest n tried for the target");
}

void BindPlanResults(py::module_& m) {
  py::class_<PlanCycle>(m, "PlanCycle", "One cycle of the search.")
      .def_readonly("cycle", &PlanCycle::cycle)
      .def_readonly("set_size", &PlanCycle::set_size, "after the cycle")
      .def_readonly("index_after_add", &PlanCycle::index_after_add, "O(Q_k) after the add (exchange: the exchange)")
      .def_readonly("index_best_delete", &PlanCycle::index_best_delete, "O(Q_k \\ X-) of the best deletion, NaN if none")
      .def_readonly("deleted", &PlanCycle::deleted, "a deletion was made");
  py::class_<PlanResult>(m, "PlanResult", "The search's result.")
      .def_readonly("selected", &PlanResult::selected, "candidate indices in order of selection")
      .def_readonly("index_value", &PlanResult::index_value, "of the selected set (full SVD)")
      .def_readonly("rank", &PlanResult::rank)
      .def_readonly("cycles", &PlanResult::cycles)
      .def_readonly("exact_evaluations", &PlanResult::exact_evaluations)
      .def_readonly("pruned", &PlanResult::pruned, "candidate sets discarded by bounds alone");
  py::class_<PlanRun>(m, "PlanRun", "A plan on the mechanism, in the order to run it.")
      .def_readonly("index", &PlanRun::index)
      .def_readonly("method", &PlanRun::method)
      .def_readonly("model", &PlanRun::model)
      .def_readonly("jacobian", &PlanRun::jacobian)
      .def_readonly("scaling", &PlanRun::scaling)
      .def_readonly("candidates_source", &PlanRun::candidates_source)
      .def_readonly("n_candidates", &PlanRun::n_candidates)
      .def_readonly("columns", &PlanRun::columns, "identifiable errors (0-based)")
      .def_readonly("column_keys", &PlanRun::column_keys)
      .def_readonly("redundant", &PlanRun::redundant)
      .def_readonly("column_scales", &PlanRun::column_scales)
      .def_readonly("result", &PlanRun::result)
      .def_readonly("run_order", &PlanRun::run_order, "positions in result.selected, in the order to run")
      .def_readonly("candidate", &PlanRun::candidate, "candidate index of each row (run order)")
      .def_readonly("poses", &PlanRun::poses, "n x 5 (mm, rad), run order")
      .def_readonly("ik", &PlanRun::ik, "n x 6 [gamma, g1..g5], run order")
      .def_readonly("index_value_unscaled", &PlanRun::index_value_unscaled)
      .def_readonly("travel_run_order_mm", &PlanRun::travel_run_order_mm)
      .def_readonly("travel_selection_order_mm", &PlanRun::travel_selection_order_mm)
      .def_property_readonly("timings", [](const PlanRun& r) {
        return std::map<std::string, double>{{"identifiability_s", r.time_identifiability_s}, {"ik_s", r.time_ik_s},
                                             {"jacobians_s", r.time_jacobians_s}, {"search_s", r.time_search_s},
                                             {"order_s", r.time_order_s}, {"certificate_s", r.time_certificate_s},
                                             {"total_s", r.time_total_s}};
      }, "seconds per stage")
      .def_property_readonly("predicted_position_mm", [](const PlanRun& r) { return r.predicted.position_mm; },
                             "predicted mean position error after calibration (workspace RMS)")
      .def_property_readonly("predicted_orientation_deg", [](const PlanRun& r) { return r.predicted.orientation_deg; },
                             "predicted mean orientation error after calibration (workspace RMS)")
      .def_property_readonly("csv", &plan_to_csv, "PLAN.csv")
      .def_property_readonly("json", &plan_to_json, "the summary JSON")
      .def_property_readonly("text", &format_plan_summary, "for the terminal");
}

void BindPlanSearch(py::module_& m) {
  const double tol = PlanOptions().rank_tol;
  m.def("observability", &observability, py::arg("singular_values"), py::arg("index") = ObservabilityIndex::OT,
        py::arg("tol") = tol, "Observability index of the nonzero singular values.");
  m.def("set_observability", &set_score_svd, py::arg("blocks"), py::arg("set"),
        py::arg("index") = ObservabilityIndex::OT, py::arg("tol") = tol, py::call_guard<py::gil_scoped_release>(),
        "Rank and index of the stacked blocks of `set` by a full SVD.");
  m.def("i_index", &i_index, py::arg("blocks"), py::arg("weight"), py::arg("set"),
        py::call_guard<py::gil_scoped_release>(), "trace(W M(S)^-1) of the set (NaN when M(S) is singular).");
  m.def("plan_configurations",
        [](const RowsRef& blocks, PlanOptions o, const py::object& progress, bool naive) {
          o.progress = progress_fn(progress);
          py::gil_scoped_release nogil;
          return naive ? plan_configurations_naive(blocks, o) : plan_configurations(blocks, o);
        },
        py::arg("blocks"), py::arg("options") = PlanOptions(), py::arg("progress") = py::none(),
        py::arg("naive") = false, "The search over a row-major (6N x k) block matrix (C-ordered float64: no copy).");
  m.def("plan_with_drift_checks", &plan_with_drift_checks, py::arg("plan_csv"), py::arg("mechanism"), py::arg("every"),
        "The plan CSV with the home pose (drift_check 1) inserted every K configurations, first and last.");
  m.def("plan",
        [](const Mechanism& mech, const std::optional<MatrixXdR>& candidates, const PlanSetup& s,
           const py::object& progress, const py::object& stage) {
          if (candidates) pdcal_py::rows(*candidates, 5, "candidates");
          const auto pf = progress_fn(progress);
          const auto sf = stage_fn(stage);
          py::gil_scoped_release nogil;
          return plan_measurements(mech, candidates ? &*candidates : nullptr, s, pf, sf);
        },
        py::arg("mechanism"), py::arg("candidates") = py::none(), py::arg("setup") = PlanSetup(),
        py::arg("progress") = py::none(), py::arg("stage") = py::none(),
        "Plan on the mechanism: candidates N x 5 (mm, rad; None: the workspace grid).");
}

void BindPlanning(py::module_& m) {
  BindPlanChoices(m);
  BindPlanOptions(m);
  BindPlanResults(m);
  BindPlanSearch(m);
}
pdcal_py::Register reg(70, &BindPlanning);
}  // namespace
