// Mechanism, errors, kinematics and the workspace.
#include <pybind11/eigen.h>
#include <pybind11/functional.h>
#include <pybind11/stl.h>

#include "app/commands.hpp"
#include "pdcal/kinematics.hpp"
#include "convert.hpp"
#include "registry.hpp"

namespace py = pybind11;
using namespace pdcal;
using pdcal_py::to_errors;

namespace {

py::dict summary_dict(const WorkspaceSummary& s) {
  py::dict d;
  d["n"] = s.n;
  d["reachable"] = s.reachable;
  d["within_limits"] = s.within_limits;
  d["failed"] = s.failed;
  d["q_min"] = s.q_min;
  d["q_max"] = s.q_max;
  d["subloop_angle_min"] = s.subloop_angle_min;
  d["subloop_angle_max"] = s.subloop_angle_max;
  d["gamma_min"] = s.gamma_min;
  d["gamma_max"] = s.gamma_max;
  d["cond_min"] = s.cond_min;
  d["cond_median"] = s.cond_median;
  d["cond_max"] = s.cond_max;
  d["first_failure"] = s.first_failure;
  d["text"] = format_workspace_summary(s);
  return d;
}

void BindKinematics(py::module_& m) {
  py::class_<Mechanism>(m, "Mechanism")
      .def(py::init<>(), "The embedded reference mechanism.")
      .def_static("reference", &Mechanism::reference)
      .def_static("from_file", &Mechanism::from_file, py::arg("path"))
      .def_static("from_json", &Mechanism::from_json, py::arg("text"), py::arg("source") = "<string>")
      .def("to_json", &Mechanism::to_json)
      .def("home", &Mechanism::home)
      .def_property_readonly("name", [](const Mechanism& mm) { return mm.nominal().name; })
      .def_property_readonly("reflectors", [](const Mechanism& mm) { return Mat3(mm.nominal().reflectors); })
      .def_property_readonly("tool_offset", [](const Mechanism& mm) { return Vec3(mm.nominal().t); })
      .def_property_readonly("q_lo", [](const Mechanism& mm) { return mm.nominal().q_lo; })
      .def_property_readonly("q_hi", [](const Mechanism& mm) { return mm.nominal().q_hi; })
      .def_property_readonly("h", [](const Mechanism& mm) { return mm.nominal().h; })
      .def_property_readonly("d", [](const Mechanism& mm) { return mm.nominal().d; })
      .def_property_readonly("lengths", [](const Mechanism& mm) { return mm.nominal().l; })
      .def_property_readonly("phi", [](const Mechanism& mm) { return mm.nominal().phi; });

  m.attr("NUM_ERRORS") = kNumErrors;
  m.def("error_names", [] {
    std::vector<std::string> v;
    for (auto& e : error_table()) v.push_back(e.name);
    return v;
  });
  m.def("error_is_angle", [] {
    std::vector<bool> v;
    for (auto& e : error_table()) v.push_back(e.angle);
    return v;
  });
  m.def("error_key", &error_key, py::arg("index"));
  m.def("error_index", &error_index, py::arg("name"));
  m.def("errors_from_json", [](const std::string& t, const std::string& s) { return Eigen::VectorXd(errors_from_json(t, s)); },
        py::arg("text"), py::arg("source") = "<string>");
  m.def("read_errors", [](const std::string& p) { return Eigen::VectorXd(read_errors(p)); }, py::arg("path"));
  m.def("errors_to_json", [](const Eigen::VectorXd& e) { return errors_to_json(to_errors(e)); }, py::arg("errors"));
  m.def("random_errors", [](unsigned seed, double l, double a) { return Eigen::VectorXd(random_errors(seed, l, a)); },
        py::arg("seed"), py::arg("length_mm") = 0.2, py::arg("angle_deg") = 0.02);

  py::class_<Kinematics>(m, "Kinematics")
      .def(py::init([](const Mechanism& mech, const Eigen::VectorXd& e, const std::string& model, bool check_limits,
                       int threads) {
             KinematicsOptions o;
             o.model = structural_model_from_string(model);
             o.check_limits = check_limits;
             o.threads = threads;
             return Kinematics(mech, to_errors(e), o);
           }),
           py::arg("mechanism"), py::arg("errors"), py::arg("model") = "paper", py::arg("check_limits") = true,
           py::arg("threads") = 0)
      .def("ik", &Kinematics::ik_batch, py::arg("poses"), py::call_guard<py::gil_scoped_release>(),
           "N x 5 poses [x y z alpha beta] (mm, rad) -> N x 6 [gamma, g1..g5]")
      .def("fk", [](const Kinematics& k, const MatrixXdR& q, std::optional<MatrixXdR> starts) {
             py::gil_scoped_release nogil;
             return k.fk_batch(q, starts ? &*starts : nullptr);
           }, py::arg("q"), py::arg("starts") = py::none(), "N x 5 commands -> N x 6 poses of {O2}")
      .def("fk_detail", [](const Kinematics& k, const Vec5& q) {
             auto r = k.fk(q);
             return py::make_tuple(r.X, r.iterations, r.residual);
           }, py::arg("q"))
      .def("tool_pose", &Kinematics::tool_pose_batch, py::arg("X"), py::call_guard<py::gil_scoped_release>(),
           "N x 6 poses of {O2} -> N x 6 tool poses in the base frame")
      .def("constraint_jacobian", [](const Kinematics& k, const Vec6& X, const Vec5& q) {
             Vec6 F;
             Mat6 J = constraint_jacobian(k.geometry(), X, q.data(), k.options().model, &F);
             return py::make_tuple(J, F);
           }, py::arg("X"), py::arg("q"));

  m.def("workspace_grid", &workspace_grid, py::arg("mechanism"));
  m.def("check_workspace", [](const Mechanism& mech, const std::string& model, int threads,
                              std::optional<std::function<void(double)>> progress) {
        WorkspaceCheck wc;
        {
          py::gil_scoped_release nogil;
          std::function<void(double)> cb;
          if (progress) cb = [&](double f) { py::gil_scoped_acquire g; (*progress)(f); };
          wc = check_workspace(mech, structural_model_from_string(model), threads, cb);
        }
        return py::make_tuple(summary_dict(wc.summary), wc.table);
      }, py::arg("mechanism"), py::arg("model") = "paper", py::arg("threads") = 0, py::arg("progress") = py::none());

}

pdcal_py::Register reg(10, &BindKinematics);
}  // namespace
