// The virtual prototype (simulation), compensation, the simulate/compensate commands and
// one case of the paper's study (simulate -> identify -> compensate -> true machine).
#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include <limits>
#include <optional>

#include "app/commands_campaign.hpp"
#include "pdcal/compensation.hpp"
#include "pdcal/simulation.hpp"
#include "core/table.hpp"
#include "convert.hpp"
#include "registry.hpp"

namespace py = pybind11;
using namespace pdcal;
using namespace pdcal_py;

namespace {

MatrixXdR collect(const SimulationResult& r, int what) {
  const Eigen::Index n = static_cast<Eigen::Index>(r.poses.size());
  const int w = (what == 0 || what == 1) ? 5 : 6;
  MatrixXdR out(n, w);
  for (Eigen::Index i = 0; i < n; ++i) {
    const TruthPose& p = r.poses[static_cast<size_t>(i)];
    switch (what) {
      case 0: out.row(i) = p.target.transpose(); break;
      case 1: out.row(i) = p.q.transpose(); break;
      case 2: out.row(i) = p.X.transpose(); break;
      case 3: out.row(i) = p.tool.transpose(); break;
      default: out.row(i) = p.target_tool.transpose(); break;
    }
  }
  return out;
}

void BindSimulationOptions(py::module_& m) {
  pdcal_py::bind_choice<NoiseKind>(m, "NoiseKind", "Measurement noise of the simulation.",
                                   {{"None_", NoiseKind::None}, {"Pose", NoiseKind::Pose}, {"Point", NoiseKind::Point}},
                                   &noise_kind_from_string);
  using O = SimulationOptions;
  py::class_<O>(m, "SimulationOptions", "Options of the virtual prototype (defaults: the engine's).")
      .def(py::init<>())
      .def_readwrite("model", &O::model, "structural model of the simulated machine")
      .def_readwrite("noise", &O::noise, "none, pose (the paper's) or point (the tracker's)")
      .def_readwrite("tracker", &O::tracker, "point noise model (isotropic or radial/transverse)")
      .def_readwrite("missing_fraction", &O::missing_fraction, "identify set: probability a point is not observed")
      .def_readwrite("outliers", &O::outliers, "identify set: number of gross outliers")
      .def_readwrite("outlier_mm", &O::outlier_mm, "size of a gross outlier (mm)")
      .def_readwrite("pose_sigma_mm", &O::pose_sigma_mm, "pose noise: sigma of each position coordinate (mm)")
      .def_readwrite("pose_sigma_rad", &O::pose_sigma_rad, "pose noise: sigma of each Euler angle (rad)")
      .def_readwrite("repeats", &O::repeats, "measurements of each configuration")
      .def_readwrite("seed", &O::seed, "noise stream; reported in the truth file")
      .def_property("tracker_pose_in_base", [](const O& o) { return Eigen::Matrix4d(o.tracker_pose_in_base.matrix()); },
                    [](O& o, const Eigen::Matrix4d& T) { o.tracker_pose_in_base = pdcal_py::to_pose(T, "tracker_pose"); },
                    "4 x 4: x_base = T x_tracker")
      .def_readwrite("check_limits", &O::check_limits, "commands must be within the strokes")
      .def_readwrite("seconds_per_config", &O::seconds_per_config, "campaign clock: from one configuration to the next (s); None: the non-geometric file's minutes_per_configuration, else 0")
      .def_readwrite("seconds_per_repeat", &O::seconds_per_repeat, "campaign clock: between repeats (s)")
      .def_readwrite("drift_translation_mm_per_h", &O::drift_translation_mm_per_h, "tracker drift u (mm/h)")
      .def_readwrite("drift_rotation_rad_per_h", &O::drift_rotation_rad_per_h, "tracker drift w about its origin (rad/h)")
      .def_readwrite("drift_check_every", &O::drift_check_every, "the home pose (set drift) every K configurations; 0: none");
}

void BindSimulationResult(py::module_& m) {
  using R = SimulationResult;
  py::class_<R>(m, "SimulationResult", "A simulated campaign: the measurement table and the truth.")
      .def_property_readonly("measurements_csv", [](const R& r) { return format_measurements(r.table); })
      .def_readonly("table", &R::table, "the measurements")
      .def_property_readonly("truth_json", &truth_to_json)
      .def_readonly("errors", &R::errors, "the true 44 errors")
      .def_property_readonly("targets", [](const R& r) { return collect(r, 0); }, "N x 5 targets X' of {O2}")
      .def_property_readonly("q", [](const R& r) { return collect(r, 1); }, "N x 5 commands")
      .def_property_readonly("X", [](const R& r) { return collect(r, 2); }, "N x 6 reached poses of {O2}")
      .def_property_readonly("tool", [](const R& r) { return collect(r, 3); }, "N x 6 reached tool poses, base frame")
      .def_property_readonly("target_tool", [](const R& r) { return collect(r, 4); }, "N x 6 nominal tool poses")
      .def_property_readonly("sets", [](const R& r) {
        std::vector<std::string> v;
        for (auto& p : r.poses) v.push_back(p.set);
        return v;
      })
      .def_property_readonly("configs", [](const R& r) {
        std::vector<int> v;
        for (auto& p : r.poses) v.push_back(p.config);
        return v;
      })
      .def_readonly("before", &R::before, "reached vs target tool poses (noise-free)")
      .def_property_readonly(
          "tracker_pose_in_base", [](const R& r) { return Eigen::Matrix4d(r.options.tracker_pose_in_base.matrix()); },
          "4 x 4: x_base = T x_tracker, the simulated tracker's pose")
      .def_readonly("options", &R::options)
      .def_readonly("outliers", &R::outliers, "the displaced points (truth)")
      .def_readonly("n_missing", &R::n_missing, "points left empty");
}

void BindSimulate(py::module_& m) {
  m.def("random_grid_configurations", &random_grid_configurations, py::arg("mechanism"), py::arg("n"), py::arg("seed"),
        "n distinct configurations drawn from the workspace grid (N x 5, mm and rad), seeded");
  m.def("default_tracker_pose", [] { return Eigen::Matrix4d(default_tracker_pose().matrix()); },
        "the default tracker frame in the base frame (4x4, mm)");
  m.def("parse_tracker_pose", [](const std::string& s) { return Eigen::Matrix4d(parse_tracker_pose(s).matrix()); },
        py::arg("text"));
  m.def("simulate_campaign",
        [](const Mechanism& mech, const Eigen::VectorXd& errors, const RowsRef& identify, const RowsRef& verify,
           const SimulationOptions& o) {
          const ErrorVector e = to_errors(errors);
          const RowsRef id = rows(identify, 5, "identify"), ve = rows(verify, 5, "verify");
          py::gil_scoped_release nogil;
          return simulate_campaign(mech, e, id, ve, o);
        },
        py::arg("mechanism"), py::arg("errors"), py::arg("identify"), py::arg("verify"),
        py::arg("options") = SimulationOptions());
}

// The controller call per row: N x 6 with NaN where it failed, and the status codes.
py::tuple compensate_status(const Compensator& c, const RowsRef& targets) {
  const RowsRef t = rows(targets, 5, "targets");
  MatrixXdR out = MatrixXdR::Constant(t.rows(), 6, std::numeric_limits<double>::quiet_NaN());
  Eigen::VectorXi codes(t.rows());
  {
    py::gil_scoped_release nogil;
    for (Eigen::Index i = 0; i < t.rows(); ++i) {
      double q[5], g = 0;
      codes[i] = c.compensate(t.row(i).data(), q, &g);
      if (codes[i] == 0) {
        for (int k = 0; k < 5; ++k) out(i, k) = q[k];
        out(i, 5) = g;
      }
    }
  }
  return py::make_tuple(out, codes);
}

Compensator compensator_from_calibration(const std::string& path, std::optional<Mechanism> mech,
                                         const CompensationOptions& o) {
  Calibration c = read_calibration(path);
  Mechanism mm = mech ? *mech
                      : (!c.mechanism_json.empty() ? Mechanism::from_json(c.mechanism_json, path + ": mechanism")
                                                   : Mechanism::reference());
  return Compensator(mm, c, o);
}

void BindCompensationOptions(py::module_& m) {
  pdcal_py::bind_choice<CompensationMethod>(
      m, "CompensationMethod", "Compensation: the identified model's exact inverse or the paper's Q_a = Q_n - dQ'_n.",
      {{"Model", CompensationMethod::Model}, {"Paper", CompensationMethod::Paper}}, &compensation_method_from_string);
  using O = CompensationOptions;
  py::class_<O>(m, "CompensationOptions", "Options of the compensation (defaults: the engine's).")
      .def(py::init<>())
      .def_readwrite("method", &O::method, "model or paper")
      .def_readwrite("max_iterations", &O::max_iterations, "Newton iterations (capped at 100): the time bound")
      .def_readwrite("tolerance_mm", &O::tolerance_mm, "on the tool position residual")
      .def_readwrite("tolerance_rad", &O::tolerance_rad, "on the alpha, beta residuals")
      .def_readwrite("check_limits", &O::check_limits, "commands outside the strokes fail (ActuatorLimit)");
}

void BindCompensator(py::module_& m) {
  py::class_<Compensator>(m, "Compensator")
      .def(py::init([](const Mechanism& mech, const Eigen::VectorXd& errors, StructuralModel model,
                       const CompensationOptions& o) { return Compensator(mech, to_errors(errors), model, o); }),
           py::arg("mechanism"), py::arg("errors"), py::arg("model") = StructuralModel::Paper,
           py::arg("options") = CompensationOptions())
      .def_static("from_calibration", &compensator_from_calibration, py::arg("path"), py::arg("mechanism") = py::none(),
                  py::arg("options") = CompensationOptions(),
                  "the calibration's machine; mechanism: given, else the calibration's, else the reference")
      .def("compensate",
           [](const Compensator& c, const RowsRef& targets) {
             const RowsRef t = rows(targets, 5, "targets");
             py::gil_scoped_release nogil;
             return c.compensate_batch(t);
           },
           py::arg("targets"), "N x 5 tool targets (mm, rad) -> N x 6 [g1..g5, gamma]; raises naming the failing row")
      .def("compensate_status", &compensate_status, py::arg("targets"),
           "the controller call per row: (N x 6 with NaN where it failed, status codes)")
      .def_property_readonly("model", &Compensator::model)
      .def_property_readonly("options", &Compensator::options);
  m.def("nominal_tool_targets",
        [](const Mechanism& mech, StructuralModel model, const RowsRef& targets) {
          return nominal_tool_targets(mech, model, rows(targets, 5, "targets"));
        },
        py::arg("mechanism"), py::arg("model"), py::arg("targets"));
  m.def("read_pose_targets",
        [](const std::string& path) {
          Table t = read_table(path);
          if (t.data.rows() == 0) throw Error(path + ": no data rows");
          return table_columns(t, pose5_columns());
        },
        py::arg("path"), "x_mm..beta_deg of a CSV -> N x 5 (mm, rad)");
  m.def("kin_code_name", [](int code) { return std::string(to_string(static_cast<KinCode>(code))); }, py::arg("code"));
}

void BindStudyCase(py::module_& m) {
  using R = StudyCaseResult;
  py::class_<R>(m, "StudyCaseResult", "One case of the study: identified, compensated, measured on the true machine.")
      .def_readonly("calibration", &R::calibration)
      .def_readonly("before", &R::before, "the simulation's (nominal commands)")
      .def_readonly("after_model", &R::after_model, "model-based compensation")
      .def_readonly("after_paper", &R::after_paper, "the paper's Q_a = Q_n - dQ'_n")
      .def_readonly("identify_time_s", &R::identify_time_s);
  m.def("study_case", &run_study_case, py::arg("mechanism"), py::arg("simulation"),
        py::arg("options") = IdentifyOptions(), py::call_guard<py::gil_scoped_release>(),
        "identify from the simulation, compensate (model and paper), command on the true machine");
}

void BindCampaign(py::module_& m) {
  BindSimulationOptions(m);
  BindSimulationResult(m);
  BindSimulate(m);
  BindCompensationOptions(m);
  BindCompensator(m);
  BindStudyCase(m);
}

pdcal_py::Register reg(60, &BindCampaign);
}  // namespace
