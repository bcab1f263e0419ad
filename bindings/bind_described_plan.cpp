// Measurement planning on a described mechanism (plan/described_plan.hpp): DescribedMechanism.plan,
// the options parsed as the CLI's `plan --mechanism M` parses them, and its result DescribedPlanRun.
#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include <map>
#include <optional>

#include "app/commands_plan.hpp"
#include "convert.hpp"
#include "registry.hpp"

namespace py = pybind11;
using namespace pdcal;

namespace {

void BindDescribedPlanRun(py::module_& m) {
  using R = DescribedPlanRun;
  py::class_<R>(m, "DescribedPlanRun", "A plan on a described mechanism, in the order to run it.")
      .def_readonly("mechanism", &R::mechanism)
      .def_readonly("index", &R::index)
      .def_readonly("method", &R::method)
      .def_readonly("error_set", &R::error_set)
      .def_readonly("candidates_source", &R::candidates_source)
      .def_readonly("n_candidates", &R::n_candidates)
      .def_readonly("errors", &R::errors, "identifiable errors (indices into error_names('full'))")
      .def_readonly("error_names", &R::error_names, "their names")
      .def_readonly("redundant", &R::redundant)
      .def_readonly("breaks_closure", &R::breaks_closure)
      .def_readonly("design_columns", &R::design_columns, "the unknowns of the I index: the tracker pose, the errors")
      .def_readonly("result", &R::result, "the search: selected are candidate indices, in order of selection")
      .def_readonly("run_order", &R::run_order, "positions in result.selected, in the order to run")
      .def_readonly("candidate", &R::candidate, "candidate index of each row (run order)")
      .def_readonly("source_row", &R::source_row, "its row in the workspace grid or the candidates (0-based)")
      .def_readonly("poses", &R::poses, "n x commanded (mm, rad), run order")
      .def_readonly("actuators", &R::actuators, "n x actuators (mm, rad), run order")
      .def_readonly("pose_columns", &R::pose_columns)
      .def_readonly("actuator_columns", &R::actuator_columns)
      .def_readonly("travel_run_order", &R::travel_run_order_mm, "actuator-space path from home (mm and deg)")
      .def_readonly("travel_selection_order", &R::travel_selection_order_mm)
      .def_property_readonly("predicted_position_mm", [](const R& r) { return r.predicted.position_mm; },
                             "predicted mean position error after calibration (workspace RMS)")
      .def_property_readonly("predicted_orientation_deg", [](const R& r) { return r.predicted.orientation_deg; },
                             "predicted mean orientation error after calibration (workspace RMS)")
      .def_property_readonly("timings", [](const R& r) {
        return std::map<std::string, double>{{"identifiability_s", r.time_identifiability_s},
                                             {"candidates_s", r.time_candidates_s}, {"jacobians_s", r.time_jacobians_s},
                                             {"search_s", r.time_search_s}, {"certificate_s", r.time_certificate_s},
                                             {"order_s", r.time_order_s}, {"total_s", r.time_total_s}};
      }, "seconds per stage")
      .def_property_readonly("csv", &described_plan_to_csv, "PLAN.csv")
      .def_property_readonly("json", &described_plan_to_json, "the summary JSON")
      .def_property_readonly("text", &format_described_plan_summary, "for the terminal");
}

DescribedPlanRun plan(const DescribedModel& d, int n, const std::string& index, const std::string& method,
                      const std::string& error_set, const std::optional<MatrixXdR>& candidates, unsigned seed,
                      int repeats, double lever_mm, int workspace_n, const std::string& noise_model, bool certificate,
                      int threads) {
  CommonOptions o;
  o.mechanism = d.description().urdf_path;
  o.threads = threads;
  PlanArgs a;
  a.n = n;
  a.index = index;
  a.method = method;
  a.error_set = error_set;
  a.seed = seed;
  a.design.repeats = repeats;
  a.design.lever_mm = lever_mm;
  a.design.workspace_n = workspace_n;
  a.noise_model = noise_model;
  a.certificate = certificate;
  DescribedPlanSetup s = described_plan_setup(o, a);
  if (candidates) {
    pdcal_py::rows(*candidates, d.num_commanded(), "candidates");
    s.candidates_source = "candidates";
  }
  const Eigen::MatrixXd cand = candidates ? Eigen::MatrixXd(*candidates) : Eigen::MatrixXd();
  py::gil_scoped_release nogil;
  return plan_described(d, candidates ? &cand : nullptr, s);
}

void BindDescribedPlan(py::module_& m) {
  BindDescribedPlanRun(m);
  auto cls = py::reinterpret_borrow<py::class_<DescribedModel>>(m.attr("DescribedMechanism"));
  cls.def("plan", &plan, py::arg("n") = 30, py::arg("index") = "OT", py::arg("method") = "sffs",
          py::arg("error_set") = "full", py::arg("candidates") = py::none(), py::arg("seed") = 1,
          py::arg("repeats") = DesignModel().repeats, py::arg("lever_mm") = DesignModel().lever_mm,
          py::arg("workspace_n") = DesignModel().workspace_n, py::arg("noise_model") = "anisotropic",
          py::arg("certificate") = true, py::arg("threads") = 0,
          "Plans n measurement configurations as `pdcal plan --mechanism M` does: index OT, O1..O5 or I; method "
          "sffs, greedy, exchange or random (the seeded baseline); the identifiable errors of error_set; candidates "
          "N x commanded (mm, rad; None: the workspace grid's runnable configurations). A DescribedPlanRun (its csv "
          "and json are the CLI's files).");
}

pdcal_py::Register reg(71, &BindDescribedPlan);
}  // namespace
