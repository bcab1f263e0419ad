// The virtual prototype (simulation), compensation and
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
using pdcal_py::pose_errors_dict;
using pdcal_py::to_errors;

namespace {

MatrixXdR rows5(const MatrixXdR& a, const std::string& what) {
  if (a.cols() != 5 && !(a.rows() == 0)) throw Error(what + ": expected an N x 5 array, got " + std::to_string(a.cols()) + " columns");
  if (a.rows() == 0) return MatrixXdR(0, 5);
  return a;
}
Eigen::Isometry3d to_pose(const Eigen::Matrix4d& M, const std::string& what) {
  const Mat3 R = M.topLeftCorner<3, 3>();
  if (!M.allFinite() || (R.transpose() * R - Mat3::Identity()).norm() > 1e-9 || R.determinant() < 0 ||
      (M.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-12)
    throw Error(what + ": expected a 4x4 rigid transform (rotation, translation, last row 0 0 0 1)");
  Eigen::Isometry3d T;
  T.matrix() = M;
  return T;
}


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

void BindCampaign(py::module_& m) {
  m.def("random_grid_configurations", &random_grid_configurations, py::arg("mechanism"), py::arg("n"), py::arg("seed"),
        "n distinct configurations drawn from the workspace grid (N x 5, mm and rad), seeded");
  m.def("default_tracker_pose", [] { return Eigen::Matrix4d(default_tracker_pose().matrix()); },
        "the default tracker frame in the base frame (4x4, mm)");
  m.def("parse_tracker_pose", [](const std::string& s) { return Eigen::Matrix4d(parse_tracker_pose(s).matrix()); },
        py::arg("text"));

  py::class_<SimulationResult>(m, "SimulationResult")
      .def_property_readonly("measurements_csv", [](const SimulationResult& r) { return format_measurements(r.table); })
      .def_property_readonly("truth_json", [](const SimulationResult& r) { return truth_to_json(r); })
      .def_property_readonly("errors", [](const SimulationResult& r) { return Eigen::VectorXd(r.errors); })
      .def_property_readonly("targets", [](const SimulationResult& r) { return collect(r, 0); })
      .def_property_readonly("q", [](const SimulationResult& r) { return collect(r, 1); })
      .def_property_readonly("X", [](const SimulationResult& r) { return collect(r, 2); })
      .def_property_readonly("tool", [](const SimulationResult& r) { return collect(r, 3); })
      .def_property_readonly("target_tool", [](const SimulationResult& r) { return collect(r, 4); })
      .def_property_readonly("sets", [](const SimulationResult& r) {
        std::vector<std::string> v;
        for (auto& p : r.poses) v.push_back(p.set);
        return v;
      })
      .def_property_readonly("configs", [](const SimulationResult& r) {
        std::vector<int> v;
        for (auto& p : r.poses) v.push_back(p.config);
        return v;
      })
      .def_property_readonly("before", [](const SimulationResult& r) { return pose_errors_dict(r.before); })
      .def_property_readonly("tracker_pose_in_base",
                             [](const SimulationResult& r) { return Eigen::Matrix4d(r.options.tracker_pose_in_base.matrix()); })
      .def_property_readonly("noise", [](const SimulationResult& r) { return to_string(r.options.noise); })
      .def_property_readonly("model", [](const SimulationResult& r) { return to_string(r.options.model); })
      .def_property_readonly("seed", [](const SimulationResult& r) { return r.options.seed; })
      .def_property_readonly("repeats", [](const SimulationResult& r) { return r.options.repeats; });

  m.def("simulate_campaign",
        [](const Mechanism& mech, const Eigen::VectorXd& errors, const MatrixXdR& identify, const MatrixXdR& verify,
           const std::string& model, const std::string& noise, int repeats, std::uint64_t seed,
           std::optional<Eigen::Matrix4d> tracker_pose, double point_a_mm, double point_b_mm_per_m, double pose_sigma_mm,
           double pose_sigma_rad, bool check_limits) {
          SimulationOptions o;
          o.model = structural_model_from_string(model);
          o.noise = noise_kind_from_string(noise);
          o.repeats = repeats;
          o.seed = seed;
          if (tracker_pose) o.tracker_pose_in_base = to_pose(*tracker_pose, "tracker_pose");
          o.tracker.a_mm = point_a_mm;
          o.tracker.b_mm_per_m = point_b_mm_per_m;
          o.pose_sigma_mm = pose_sigma_mm;
          o.pose_sigma_rad = pose_sigma_rad;
          o.check_limits = check_limits;
          const ErrorVector e = to_errors(errors);
          const MatrixXdR id = rows5(identify, "identify"), ve = rows5(verify, "verify");
          py::gil_scoped_release nogil;
          return simulate_campaign(mech, e, id, ve, o);
        },
        py::arg("mechanism"), py::arg("errors"), py::arg("identify"), py::arg("verify"), py::arg("model") = "paper",
        py::arg("noise") = "point", py::arg("repeats") = 3, py::arg("seed") = 1, py::arg("tracker_pose") = py::none(),
        py::arg("point_a_mm") = 0.015, py::arg("point_b_mm_per_m") = 0.0005, py::arg("pose_sigma_mm") = 0.020,
        py::arg("pose_sigma_rad") = 0.02 * kDeg, py::arg("check_limits") = true);

  py::class_<Compensator>(m, "Compensator")
      .def(py::init([](const Mechanism& mech, const Eigen::VectorXd& errors, const std::string& model,
                       const std::string& method, bool check_limits, int max_iterations) {
             CompensationOptions o;
             o.method = compensation_method_from_string(method);
             o.check_limits = check_limits;
             o.max_iterations = max_iterations;
             return Compensator(mech, to_errors(errors), structural_model_from_string(model), o);
           }),
           py::arg("mechanism"), py::arg("errors"), py::arg("model") = "paper", py::arg("method") = "model",
           py::arg("check_limits") = true, py::arg("max_iterations") = 20)
      .def_static("from_calibration",
                  [](const std::string& path, std::optional<Mechanism> mech, const std::string& method, bool check_limits) {
                    CompensationOptions o;
                    o.method = compensation_method_from_string(method);
                    o.check_limits = check_limits;
                    Calibration c = read_calibration(path);
                    Mechanism mm = mech ? *mech
                                        : (!c.mechanism_json.empty()
                                               ? Mechanism::from_json(c.mechanism_json, path + ": mechanism")
                                               : Mechanism::reference());
                    return Compensator(mm, c, o);
                  },
                  py::arg("path"), py::arg("mechanism") = py::none(), py::arg("method") = "model",
                  py::arg("check_limits") = true)
      .def("compensate",
           [](const Compensator& c, const MatrixXdR& targets) {
             const MatrixXdR t = rows5(targets, "targets");
             py::gil_scoped_release nogil;
             return c.compensate_batch(t);
           },
           py::arg("targets"), "N x 5 tool targets (mm, rad) -> N x 6 [g1..g5, gamma]; raises naming the failing row")
      .def("compensate_status",
           [](const Compensator& c, const MatrixXdR& targets) {
             const MatrixXdR t = rows5(targets, "targets");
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
           },
           py::arg("targets"), "the controller call per row: (N x 6 with NaN where it failed, status codes)")
      .def_property_readonly("model", [](const Compensator& c) { return to_string(c.model()); })
      .def_property_readonly("method", [](const Compensator& c) { return to_string(c.options().method); });

  m.def("nominal_tool_targets",
        [](const Mechanism& mech, const std::string& model, const MatrixXdR& targets) {
          return nominal_tool_targets(mech, structural_model_from_string(model), rows5(targets, "targets"));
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

  m.def("study_case",
        [](const Mechanism& mech, const SimulationResult& sim, const std::string& method, const std::string& model,
           double point_a_mm, double point_b_mm_per_m, int threads) {
          IdentifyOptions io;
          io.method = identify_method_from_string(method);
          io.model = structural_model_from_string(model);
          io.noise.a_mm = point_a_mm;
          io.noise.b_mm_per_m = point_b_mm_per_m;
          io.threads = threads;
          StudyCaseResult r;
          {
            py::gil_scoped_release nogil;
            r = run_study_case(mech, sim, io);
          }
          py::dict d;
          d["before"] = pose_errors_dict(r.before);
          d["after_model"] = pose_errors_dict(r.after_model);
          d["after_paper"] = pose_errors_dict(r.after_paper);
          d["predicted_after"] = pose_errors_dict(r.calibration.after);
          d["identify_time_s"] = r.identify_time_s;
          d["calibration_json"] = calibration_to_json(r.calibration);
          d["identified_errors"] = Eigen::VectorXd(r.calibration.errors);
          d["stddev"] = Eigen::VectorXd(r.calibration.stddev);
          d["identified"] = std::vector<bool>(r.calibration.identified.begin(), r.calibration.identified.end());
          d["converged"] = r.calibration.summary.converged;
          d["iterations"] = r.calibration.summary.iterations;
          return d;
        },
        py::arg("mechanism"), py::arg("simulation"), py::arg("method"), py::arg("model") = "paper",
        py::arg("point_a_mm") = 0.015, py::arg("point_b_mm_per_m") = 0.0005, py::arg("threads") = 0,
        "identify from the simulation, compensate (model and paper), command on the true machine");
}

pdcal_py::Register reg(60, &BindCampaign);
}  // namespace
