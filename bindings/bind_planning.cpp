// Measurement planning: observability indices, the search over candidate blocks and the plan
// on the real mechanism (planning.py wraps these). Long calls release the GIL; progress
// callbacks come from the engine on the calling thread and take the GIL back.
#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include "app/commands_plan.hpp"
#include "pdcal/planning.hpp"
#include "registry.hpp"

namespace py = pybind11;
using namespace pdcal;

namespace {

// The engine may copy the std::function with the GIL released: capture only a raw pointer;
// the caller keeps the Python object alive for the duration of the call.
std::function<void(const PlanProgress&)> progress_fn(const py::object& cb) {
  if (cb.is_none()) return nullptr;
  PyObject* raw = cb.ptr();
  return [raw](const PlanProgress& p) {
    py::gil_scoped_acquire gil;
    py::handle h(raw);
    h(p.cycle, p.set_size, p.index_value, p.action);
  };
}
PlanStageFn stage_fn(const py::object& cb) {
  if (cb.is_none()) return nullptr;
  PyObject* raw = cb.ptr();
  return [raw](const std::string& stage, const std::string& detail) {
    py::gil_scoped_acquire gil;
    py::handle h(raw);
    h(stage, detail);
  };
}

// Index and method by name (case-insensitive, as on the CLIs).
PlanSetup names_setup(const std::string& index, const std::string& method, const std::string& model = "paper",
                      const std::string& scaling = "none", const std::string& jacobian = "auto") {
  CommonOptions o;
  o.model = model;
  PlanArgs a;
  a.index = index;
  a.method = method;
  a.scaling = scaling;
  a.jacobian = jacobian;
  return plan_setup(o, a);
}

py::list cycles_list(const std::vector<PlanCycle>& cycles) {
  py::list l;
  for (const PlanCycle& c : cycles) {
    py::dict d;
    d["cycle"] = c.cycle;
    d["set_size"] = c.set_size;
    d["index_after_add"] = c.index_after_add;
    d["index_best_delete"] = c.index_best_delete;
    d["deleted"] = c.deleted;
    l.append(d);
  }
  return l;
}

py::dict result_dict(const PlanResult& r) {
  py::dict d;
  d["selected"] = r.selected;
  d["index_value"] = r.index_value;
  d["rank"] = r.rank;
  d["cycles"] = cycles_list(r.cycles);
  d["exact_evaluations"] = r.exact_evaluations;
  d["pruned"] = r.pruned;
  return d;
}

py::dict run_dict(const PlanRun& r) {
  py::dict d = result_dict(r.result);
  d["index"] = r.index;
  d["method"] = r.method;
  d["model"] = r.model;
  d["jacobian"] = r.jacobian;
  d["scaling"] = r.scaling;
  d["candidates"] = r.candidates_source;
  d["n_candidates"] = r.n_candidates;
  d["columns"] = r.columns;
  d["column_keys"] = r.column_keys;
  d["redundant"] = r.redundant;
  d["column_scales"] = r.column_scales;
  d["run_order"] = r.run_order;
  d["candidate"] = r.candidate;
  d["poses"] = r.poses;
  d["ik"] = r.ik;
  d["index_value_unscaled"] = r.index_value_unscaled;
  d["travel_run_order_mm"] = r.travel_run_order_mm;
  d["travel_selection_order_mm"] = r.travel_selection_order_mm;
  py::dict t;
  t["identifiability_s"] = r.time_identifiability_s;
  t["ik_s"] = r.time_ik_s;
  t["jacobians_s"] = r.time_jacobians_s;
  t["search_s"] = r.time_search_s;
  t["order_s"] = r.time_order_s;
  t["total_s"] = r.time_total_s;
  d["timings"] = t;
  d["csv"] = plan_to_csv(r);
  d["json"] = plan_to_json(r);
  d["text"] = format_plan_summary(r);
  return d;
}

void BindPlanning(py::module_& m) {
  m.def("observability",
        [](const Eigen::VectorXd& s, const std::string& index, double tol) {
          return observability(s, names_setup(index, "sffs").index, tol);
        },
        py::arg("singular_values"), py::arg("index") = "OT", py::arg("tol") = 1e-10,
        "Observability index (OT, O1..O5) of the nonzero singular values.");
  m.def("set_observability",
        [](const Eigen::Ref<const MatrixXdR>& blocks, const std::vector<int>& set, const std::string& index,
           double tol) {
          const ObservabilityIndex ix = names_setup(index, "sffs").index;
          SetScore s;
          {
            py::gil_scoped_release nogil;
            s = set_score_svd(blocks, set, ix, tol);
          }
          return py::make_tuple(s.rank, s.value);
        },
        py::arg("blocks"), py::arg("set"), py::arg("index") = "OT", py::arg("tol") = 1e-10,
        "(rank, index) of the stacked blocks of `set` by a full SVD.");
  m.def("plan_configurations",
        [](const Eigen::Ref<const MatrixXdR>& blocks, int n, const std::string& index, const std::string& method,
           int threads, double rank_tol, int max_cycles, const std::vector<int>& initial, const py::object& progress,
           bool naive) {
          const PlanSetup s = names_setup(index, method);
          if (s.random) throw Error("method: random is a plan baseline (pdcal plan / plan()), not a search");
          PlanOptions o;
          o.n = n;
          o.index = s.index;
          o.method = s.method;
          o.threads = threads;
          o.rank_tol = rank_tol;
          o.max_cycles = max_cycles;
          o.initial = initial;
          o.progress = progress_fn(progress);
          PlanResult r;
          {
            py::gil_scoped_release nogil;
            r = naive ? plan_configurations_naive(blocks, o) : plan_configurations(blocks, o);
          }
          return result_dict(r);
        },
        py::arg("blocks"), py::arg("n") = 30, py::arg("index") = "OT", py::arg("method") = "sffs",
        py::arg("threads") = 0, py::arg("rank_tol") = 1e-10, py::arg("max_cycles") = 1000,
        py::arg("initial") = std::vector<int>{}, py::arg("progress") = py::none(), py::arg("naive") = false,
        "The search over a row-major (6N x k) block matrix (C-ordered float64: no copy).");
  m.def("plan",
        [](const Mechanism& mech, const std::optional<MatrixXdR>& candidates, int n, const std::string& index,
           const std::string& method, const std::string& model, const std::string& scaling,
           const std::string& jacobian, int threads, const std::string& source, unsigned seed,
           const py::object& progress, const py::object& stage) {
          PlanSetup s = names_setup(index, method, model, scaling, jacobian);
          s.n = n;
          s.seed = seed;
          s.threads = threads;
          s.candidates_source = candidates ? (source.empty() ? std::string("candidates") : source) : "workspace grid";
          const auto pf = progress_fn(progress);
          const auto sf = stage_fn(stage);
          PlanRun r;
          {
            py::gil_scoped_release nogil;
            r = plan_measurements(mech, candidates ? &*candidates : nullptr, s, pf, sf);
          }
          return run_dict(r);
        },
        py::arg("mechanism"), py::arg("candidates") = py::none(), py::arg("n") = 30, py::arg("index") = "OT",
        py::arg("method") = "sffs", py::arg("model") = "paper", py::arg("scaling") = "none",
        py::arg("jacobian") = "auto", py::arg("threads") = 0, py::arg("source") = "", py::arg("seed") = 1,
        py::arg("progress") = py::none(), py::arg("stage") = py::none(),
        "Plan on the mechanism: candidates N x 5 (mm, rad; None: the workspace grid).");
  m.def("command_plan",
        [](const std::string& mechanism, const std::string& model, int threads, int n, const std::string& index,
           const std::string& method, const std::string& candidates, const std::string& scaling,
           const std::string& jacobian, const std::string& output, const std::string& summary, unsigned seed,
           const py::object& progress, const py::object& stage) {
          CommonOptions o;
          o.mechanism = mechanism;
          o.model = model;
          o.threads = threads;
          PlanArgs a;
          a.n = n;
          a.index = index;
          a.method = method;
          a.candidates = candidates;
          a.scaling = scaling;
          a.jacobian = jacobian;
          a.output = output;
          a.summary = summary;
          a.seed = seed;
          const auto pf = progress_fn(progress);
          const auto sf = stage_fn(stage);
          PlanRun r;
          {
            py::gil_scoped_release nogil;
            r = run_plan_command(o, a, pf, sf);
          }
          py::dict d = run_dict(r);
          const std::string sp = plan_summary_path(a);
          d["summary_path"] = sp;
          d["text"] = format_plan_summary(r) + "  wrote " + output + (sp.empty() ? "" : " and " + sp) + "\n";
          return d;
        },
        py::arg("mechanism"), py::arg("model"), py::arg("threads"), py::arg("n"), py::arg("index"),
        py::arg("method"), py::arg("candidates"), py::arg("scaling"), py::arg("jacobian"), py::arg("output"),
        py::arg("summary"), py::arg("seed") = 1, py::arg("progress") = py::none(), py::arg("stage") = py::none());
}
pdcal_py::Register reg(70, &BindPlanning);
}  // namespace
