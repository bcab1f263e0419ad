// Mechanism, errors, kinematics (options, results), workspace and the ik/fk/workspace commands.
#include <pybind11/eigen.h>
#include <pybind11/functional.h>
#include <pybind11/stl.h>

#include "app/commands.hpp"
#include "pdcal/described_kinematics.hpp"
#include "pdcal/kinematics.hpp"
#include "convert.hpp"
#include "registry.hpp"

namespace py = pybind11;
using namespace pdcal;
using namespace pdcal_py;

namespace {


void BindMechanism(py::module_& m) {
  pdcal_py::bind_choice<StructuralModel>(m, "StructuralModel", "Structural model of the PUU limb.",
                                         {{"Paper", StructuralModel::Paper}, {"JointAxes", StructuralModel::JointAxes}},
                                         &structural_model_from_string);
  py::class_<Mechanism>(m, "Mechanism")
      .def(py::init<>(), "The embedded reference mechanism.")
      .def_static("reference", &Mechanism::reference)
      .def_static("from_file", [](const std::string& path) {
        // a description (FILE.urdf or a shipped name) is a DescribedMechanism, as --mechanism reads it
        return is_description(path) ? py::cast(load_described(path)) : py::cast(Mechanism::from_file(path));
      }, py::arg("path"),
           "A mechanism JSON file, or a description (FILE.urdf with its closures' YAML beside it, or a shipped "
           "name: reference, hexapod, ur5, 5bar_linkage) as a DescribedMechanism.")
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
}

void BindErrors(py::module_& m) {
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
}

void BindKinematicsOptions(py::module_& m) {
  py::class_<KinematicsOptions>(m, "KinematicsOptions", "Options of the kinematics (defaults: the engine's).")
      .def(py::init<>())
      .def_readwrite("model", &KinematicsOptions::model, "structural model of the PUU limb")
      .def_readwrite("check_limits", &KinematicsOptions::check_limits, "commands must be within the strokes")
      .def_readwrite("threads", &KinematicsOptions::threads, "batch calls: 0 = all cores")
      .def_readwrite("max_iterations", &KinematicsOptions::max_iterations, "forward kinematics: Newton iterations")
      .def_readwrite("tolerance", &KinematicsOptions::tolerance, "forward kinematics: on max |F| (mm, rad)");
  py::class_<Kinematics::FkResult>(m, "FkSolution", "One forward kinematics solve.")
      .def_readonly("X", &Kinematics::FkResult::X, "pose of {O2} in {O1}: x y z (mm), alpha beta gamma (rad)")
      .def_readonly("iterations", &Kinematics::FkResult::iterations, "Newton iterations")
      .def_readonly("residual", &Kinematics::FkResult::residual, "final max |F| (mm, rad)");
}

void BindKinematicsClass(py::module_& m) {
  py::class_<Kinematics>(m, "Kinematics")
      .def(py::init([](const Mechanism& mech, const Eigen::VectorXd& e, const KinematicsOptions& o) {
             return Kinematics(mech, to_errors(e), o);
           }),
           py::arg("mechanism"), py::arg("errors"), py::arg("options") = KinematicsOptions())
      .def("ik", [](const Kinematics& k, const RowsRef& poses) {
             const RowsRef p = rows(poses, 5, "poses");
             py::gil_scoped_release nogil;
             return k.ik_batch(p);
           }, py::arg("poses"), "N x 5 poses [x y z alpha beta] (mm, rad) -> N x 6 [gamma, g1..g5]")
      .def("fk", [](const Kinematics& k, const RowsRef& q, std::optional<MatrixXdR> starts) {
             const RowsRef c = rows(q, 5, "q");
             if (starts) rows(*starts, 6, "starts");
             py::gil_scoped_release nogil;
             return k.fk_batch(c, starts ? &*starts : nullptr);
           }, py::arg("q"), py::arg("starts") = py::none(), "N x 5 commands -> N x 6 poses of {O2}")
      .def("fk_detail", [](const Kinematics& k, const Vec5& q) { return k.fk(q); }, py::arg("q"))
      .def("tool_pose", [](const Kinematics& k, const RowsRef& X) {
             const RowsRef x = rows(X, 6, "X");
             py::gil_scoped_release nogil;
             return k.tool_pose_batch(x);
           }, py::arg("X"), "N x 6 poses of {O2} -> N x 6 tool poses in the base frame")
      .def("constraint_jacobian", [](const Kinematics& k, const Vec6& X, const Vec5& q) {
             Vec6 F;
             Mat6 J = constraint_jacobian(k.geometry(), X, q.data(), k.options().model, &F);
             return py::make_tuple(J, F);
           }, py::arg("X"), py::arg("q"), "(dF/dX 6 x 6, F) at the pose X and commands q")
      .def_property_readonly("options", &Kinematics::options);
}

void BindWorkspace(py::module_& m) {
  py::class_<WorkspaceSummary>(m, "WorkspaceSummary", "The workspace check over the grid.")
      .def_readonly("n", &WorkspaceSummary::n, "configurations")
      .def_readonly("reachable", &WorkspaceSummary::reachable, "configurations every limb reaches")
      .def_readonly("within_limits", &WorkspaceSummary::within_limits, "reachable and within the strokes")
      .def_readonly("failed", &WorkspaceSummary::failed, "configurations that failed")
      .def_readonly("q_min", &WorkspaceSummary::q_min, "smallest command of each actuator (mm)")
      .def_readonly("q_max", &WorkspaceSummary::q_max, "largest command of each actuator (mm)")
      .def_readonly("subloop_angle_min", &WorkspaceSummary::subloop_angle_min, "sub-loop angles, limbs 2, 3 (rad)")
      .def_readonly("subloop_angle_max", &WorkspaceSummary::subloop_angle_max, "sub-loop angles, limbs 2, 3 (rad)")
      .def_readonly("gamma_min", &WorkspaceSummary::gamma_min, "parasitic rotation (rad)")
      .def_readonly("gamma_max", &WorkspaceSummary::gamma_max, "parasitic rotation (rad)")
      .def_readonly("cond_min", &WorkspaceSummary::cond_min, "condition number of the constraint Jacobian")
      .def_readonly("cond_median", &WorkspaceSummary::cond_median, "condition number of the constraint Jacobian")
      .def_readonly("cond_max", &WorkspaceSummary::cond_max, "condition number of the constraint Jacobian")
      .def_readonly("first_failure", &WorkspaceSummary::first_failure, "message of the first failure, if any")
      .def_property_readonly("text", &format_workspace_summary, "the summary for the terminal");
  py::class_<WorkspaceCheck>(m, "WorkspaceCheck")
      .def_readonly("summary", &WorkspaceCheck::summary)
      .def_readonly("table", &WorkspaceCheck::table, "N x 15: pose(5) gamma q(5) edf2 edf3 condition status");
  m.def("workspace_grid", &workspace_grid, py::arg("mechanism"));
  m.def("check_workspace", [](const Mechanism& mech, StructuralModel model, int threads, const py::object& progress) {
        const auto cb = pdcal_py::gil_callback<double>(progress);
        py::gil_scoped_release nogil;
        return check_workspace(mech, model, threads, cb);
      }, py::arg("mechanism"), py::arg("model") = StructuralModel::Paper, py::arg("threads") = 0,
      py::arg("progress") = py::none());
}

void BindKinematics(py::module_& m) {
  BindMechanism(m);
  BindErrors(m);
  BindKinematicsOptions(m);
  BindKinematicsClass(m);
  BindWorkspace(m);
}

pdcal_py::Register reg(10, &BindKinematics);
}  // namespace
