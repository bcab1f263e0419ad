// Non-geometric errors of the virtual prototype, the second compensation stage (its fit and
// study case) and the space-filling plan (issue 12). Extends SimulationOptions,
// SimulationResult, CompensationOptions and Calibration (bound by their own areas).
#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include "pdcal/nongeometric.hpp"
#include "pdcal/second_stage.hpp"
#include "pdcal/second_stage_fit.hpp"
#include "pdcal/second_stage_study.hpp"
#include "plan/space_filling.hpp"
#include "convert.hpp"
#include "registry.hpp"

namespace py = pybind11;
using namespace pdcal;
using namespace pdcal_py;

namespace {

std::vector<std::string> effects_on(const NonGeometric& n) {
  std::vector<std::string> v;
  if (n.gravity.on) v.push_back("gravity");
  if (n.lead_screw.on) v.push_back("lead_screw");
  if (n.backlash.on) v.push_back("backlash");
  if (n.thermal.on) v.push_back("thermal");
  if (n.quantisation.on) v.push_back("quantisation");
  return v;
}

// The same parameters with only the named effect on.
NonGeometric only(const NonGeometric& n, const std::string& effect) {
  NonGeometric o = n;
  o.gravity.on = n.gravity.on && effect == "gravity";
  o.lead_screw.on = n.lead_screw.on && effect == "lead_screw";
  o.backlash.on = n.backlash.on && effect == "backlash";
  o.thermal.on = n.thermal.on && effect == "thermal";
  o.quantisation.on = n.quantisation.on && effect == "quantisation";
  if (effect != "none" && !o.any()) throw Error("nongeometric: '" + effect + "' is not an effect of " + n.source);
  return o;
}

void BindNonGeometric(py::module_& m) {
  using N = NonGeometric;
  py::class_<N>(m, "NonGeometric", "Non-geometric errors of the simulated machine (nongeometric.hpp; engine units).")
      .def(py::init<>())
      .def_readonly("source", &N::source)
      .def_readwrite("geometric_error_scale", &N::geometric_error_scale,
                     "the random geometric errors' scale of the machine (a preset's)")
      .def("random_errors", &scaled_random_errors, py::arg("seed"),
           "random_errors(seed) x geometric_error_scale")
      .def_property_readonly("effects", &effects_on, "the effects that are on")
      .def("any", &N::any)
      .def("only", &only, py::arg("effect"), "a copy with only this effect on ('none': none)")
      .def("to_json", &nongeometric_to_json);
  m.def("read_nongeometric", &read_nongeometric, py::arg("path_or_preset"),
        "a pdcal-nongeometric JSON file, or a preset name (paper-experiment)");
  m.def("nongeometric_from_json", &nongeometric_from_json, py::arg("text"), py::arg("source"));
  m.def("nongeometric_presets", &nongeometric_presets);
  m.def("nongeometric_preset_json", &nongeometric_preset_json, py::arg("name"));
  m.def("actuator_error_mm", &actuator_error_mm, py::arg("nongeometric"), py::arg("actuator"), py::arg("q"),
        py::arg("direction"), py::arg("t_s"), py::arg("lo"),
        "the actuator-level error (encoder, lead screw, thermal, backlash) of actuator 0..4 at command q");

  auto so = py::reinterpret_borrow<py::class_<SimulationOptions>>(m.attr("SimulationOptions"));
  so.def_readwrite("nongeometric", &SimulationOptions::nongeometric, "non-geometric errors (none by default)")
      .def_readwrite("identify_approach", &SimulationOptions::identify_approach,
                     "per identification configuration: +1 / -1 (approached from below / above) or 0 (run order)");
  auto sr = py::reinterpret_borrow<py::class_<SimulationResult>>(m.attr("SimulationResult"));
  sr.def_property_readonly(
        "approach",
        [](const SimulationResult& r) {
          Eigen::MatrixXi a(static_cast<Eigen::Index>(r.poses.size()), 5);
          for (std::size_t i = 0; i < r.poses.size(); ++i)
            for (int k = 0; k < 5; ++k) a(static_cast<Eigen::Index>(i), k) = r.poses[i].approach[k];
          return a;
        },
        "N x 5 approach directions (+1 from below, -1 from above)")
      .def_property_readonly(
          "time_s",
          [](const SimulationResult& r) {
            std::vector<double> t;
            for (const auto& p : r.poses) t.push_back(p.time_s);
            return t;
          },
          "the campaign's clock at each configuration (s)");
  auto co = py::reinterpret_borrow<py::class_<CompensationOptions>>(m.attr("CompensationOptions"));
  co.def_readwrite("apply_field", &CompensationOptions::apply_field, "apply the second stage's residual field")
      .def_readwrite("apply_tables", &CompensationOptions::apply_tables, "apply the second stage's actuator tables");
}

// The stage's parts (the actuator tables, the residual field) and the calibration's stage.
void BindStageTypes(py::module_& m) {
  py::class_<ActuatorTable>(m, "ActuatorTable", "Error table of one actuator: e(q, dir) = table(q) - dir b / 2.")
      .def(py::init<>())
      .def_readwrite("position_mm", &ActuatorTable::position_mm)
      .def_readwrite("error_mm", &ActuatorTable::error_mm)
      .def_readwrite("backlash_mm", &ActuatorTable::backlash_mm)
      .def("empty", &ActuatorTable::empty)
      .def("error", [](const ActuatorTable& t, double q, int dir) { return table_error(t, q, dir); }, py::arg("q"),
           py::arg("direction") = 0);
  py::class_<ResidualField>(m, "ResidualField", "Polynomial residual field of the tool pose (mm, rad).")
      .def(py::init<>())
      .def_readonly("degree", &ResidualField::degree)
      .def_readonly("center", &ResidualField::center)
      .def_readonly("scale", &ResidualField::scale)
      .def_readonly("exponents", &ResidualField::exponents)
      .def_readonly("coefficients", &ResidualField::coefficients)
      .def("empty", &ResidualField::empty)
      .def("residual",
           [](const ResidualField& f, const RowsRef& tools) {
             const RowsRef t = rows(tools, 5, "tools");
             MatrixXdR out(t.rows(), 5);
             for (Eigen::Index i = 0; i < t.rows(); ++i) out.row(i) = field_residual(f, t.row(i).transpose()).transpose();
             return out;
           },
           py::arg("tools"), "N x 5 tool poses -> N x 5 residuals r(T)");
  py::class_<SecondStage>(m, "SecondStage", "The second compensation stage: actuator tables and a residual field.")
      .def(py::init<>())
      .def_readwrite("tables", &SecondStage::tables)
      .def_readonly("field", &SecondStage::field)
      .def_readonly("fit_json", &SecondStage::fit_json)
      .def("empty", &SecondStage::empty)
      .def("has_tables", &SecondStage::has_tables);
  auto cal = py::reinterpret_borrow<py::class_<Calibration>>(m.attr("Calibration"));
  cal.def_readonly("second_stage", &Calibration::second_stage, "empty for a geometric calibration")
      .def("with_second_stage",
           [](const Calibration& c, const SecondStage& s) {
             Calibration o = c;
             o.second_stage = s;
             return o;
           },
           py::arg("stage"), "a copy with this second stage");
}

// The fit, its options and candidates, and the study's case.
void BindStageFit(py::module_& m) {
  using O = SecondStageOptions;
  py::class_<O>(m, "SecondStageOptions", "Options of the second stage's fit (defaults: the engine's).")
      .def(py::init<>())
      .def_readwrite("tables", &O::tables)
      .def_readwrite("field", &O::field)
      .def_readwrite("folds", &O::folds)
      .def_readwrite("table_nodes", &O::table_nodes)
      .def_readwrite("max_degree", &O::max_degree)
      .def_readwrite("angle_weight_mm", &O::angle_weight_mm);
  py::class_<CvCandidate>(m, "CvCandidate")
      .def_readonly("form", &CvCandidate::form)
      .def_readonly("size", &CvCandidate::size)
      .def_readonly("backlash", &CvCandidate::backlash)
      .def_readonly("parameters", &CvCandidate::parameters)
      .def_readonly("cv_rms", &CvCandidate::cv_rms)
      .def_readonly("cv_se", &CvCandidate::cv_se)
      .def_readonly("chosen", &CvCandidate::chosen);
  py::class_<SecondStageFit>(m, "SecondStageFit")
      .def_readonly("stage", &SecondStageFit::stage)
      .def_readonly("candidates", &SecondStageFit::candidates)
      .def_readonly("n_configurations", &SecondStageFit::n_configurations)
      .def_readonly("rms_before", &SecondStageFit::rms_before)
      .def_readonly("rms_after_tables", &SecondStageFit::rms_after_tables)
      .def_readonly("rms_after", &SecondStageFit::rms_after);
  m.def("fit_second_stage", &fit_second_stage, py::arg("mechanism"), py::arg("calibration"), py::arg("table"),
        py::arg("options") = O(), py::call_guard<py::gil_scoped_release>(),
        "fit the second stage on the identification rows of a measurement table");

  using C = SecondStageCase;
  py::class_<C>(m, "SecondStageCase", "One case of the second-stage study (verification set errors).")
      .def_readonly("calibration", &C::calibration)
      .def_readonly("tables_fit", &C::tables_fit)
      .def_readonly("field_fit", &C::field_fit)
      .def_readonly("both_fit", &C::both_fit)
      .def_readonly("before", &C::before)
      .def_readonly("geometric", &C::geometric)
      .def_readonly("tables", &C::tables)
      .def_readonly("field", &C::field)
      .def_readonly("both", &C::both)
      .def_readonly("identify_time_s", &C::identify_time_s)
      .def_readonly("fit_time_s", &C::fit_time_s);
  m.def("second_stage_case", &run_second_stage_case, py::arg("mechanism"), py::arg("simulation"),
        py::arg("options") = IdentifyOptions(), py::arg("second_stage") = O(), py::call_guard<py::gil_scoped_release>(),
        "identify, fit the second stage, command the verification targets on the machine with its non-geometric errors");
}

void BindSecondStage(py::module_& m) {
  BindStageTypes(m);
  BindStageFit(m);
}

void BindSpaceFilling(py::module_& m) {
  using P = SpaceFillingPlan;
  py::class_<P>(m, "SpaceFillingPlan", "A maximin-distance plan in run order.")
      .def_readonly("poses", &P::poses, "rows x 5 (mm, rad)")
      .def_readonly("ik", &P::ik, "rows x 6 [gamma, g1..g5]")
      .def_readonly("candidate", &P::candidate)
      .def_readonly("approach", &P::approach, "per row: 0 (run order), +1 or -1")
      .def_readonly("min_distance", &P::min_distance, "smallest distance of the configurations (scaled to [0, 1])")
      .def_readonly("travel_mm", &P::travel_mm)
      .def("to_csv", &space_filling_to_csv);
  m.def("plan_space_filling",
        [](const Mechanism& mech, std::optional<MatrixXdR> candidates, int n, bool both, StructuralModel model) {
          py::gil_scoped_release nogil;
          return plan_space_filling(mech, candidates ? &*candidates : nullptr, n, both, model);
        },
        py::arg("mechanism"), py::arg("candidates") = py::none(), py::arg("n") = 100, py::arg("both_directions") = true,
        py::arg("model") = StructuralModel::Paper, "maximin configurations (the workspace grid without candidates)");
}

void BindAll(py::module_& m) {
  BindNonGeometric(m);
  BindSecondStage(m);
  BindSpaceFilling(m);
}

pdcal_py::Register reg(65, &BindAll);
}  // namespace
