// Described mechanisms (URDF + closures YAML, docs/mechanisms.md): DescribedMechanism with its
// FK and IK over N rows, and what the Pinocchio cross-check needs (names, closures, placements).
#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include "pdcal/described_kinematics.hpp"
#include "convert.hpp"
#include "registry.hpp"

namespace py = pybind11;
using namespace pdcal;

namespace {

// Per velocity index: the joint's name (a spherical joint's three: <joint>_0, _1, _2).
std::vector<std::string> dof_names(const Description& d) {
  std::vector<std::string> names(d.nv);
  for (const auto& j : d.joints)
    for (int k = 0; k < j.ndof(); ++k) names[j.dof + k] = j.ndof() == 1 ? j.name : j.name + "_" + std::to_string(k);
  return names;
}

py::tuple result(const DescribedBatch& b) {
  return py::make_tuple(b.poses, b.actuators, b.q, b.converged);
}

void BindDescribed(py::module_& m) {
  py::class_<DescribedModel>(m, "DescribedMechanism",
                             "A mechanism described by a URDF file and its closures' YAML file (docs/mechanisms.md).")
      .def_static("from_file", &load_described, py::arg("path"), py::arg("closures") = "",
                  "Reads a description: a URDF path or a shipped short name (reference, hexapod, ur5, 5bar_linkage).")
      .def_property_readonly("name", [](const DescribedModel& d) { return d.description().name; })
      .def_property_readonly("urdf_path", [](const DescribedModel& d) { return d.description().urdf_path; })
      .def_property_readonly("nv", &DescribedModel::nv)
      .def_property_readonly("num_closure_equations", &DescribedModel::num_closure_equations)
      .def_property_readonly("home", [](const DescribedModel& d) { return Eigen::VectorXd(d.home()); })
      .def_property_readonly("dof_names", [](const DescribedModel& d) { return dof_names(d.description()); })
      .def_property_readonly("link_names", [](const DescribedModel& d) { return d.description().links; })
      .def_property_readonly("tool_frame", [](const DescribedModel& d) { return d.description().tool_frame; })
      .def_property_readonly("commanded", [](const DescribedModel& d) {
        std::vector<std::string> v;
        for (int c : d.description().commanded) v.push_back(pose_coordinate_names()[c]);
        return v;
      })
      .def_property_readonly("pose_columns", [](const DescribedModel& d) {
        std::vector<std::string> v;
        for (int c : d.description().commanded) v.push_back(pose_column(c));
        return v;
      })
      .def_property_readonly("actuator_columns", [](const DescribedModel& d) {
        std::vector<std::string> v;
        for (int a = 0; a < d.num_actuators(); ++a) v.push_back(actuator_column(d.description(), a));
        return v;
      })
      .def_property_readonly("closures", [](const DescribedModel& d) {
        std::vector<std::tuple<std::string, std::string, std::string>> v;
        for (const auto& c : d.description().closures) v.emplace_back(c.frame_a, c.frame_b, c.six_d ? "6d" : "3d");
        return v;
      })
      .def_property_readonly("reflectors", [](const DescribedModel& d) {
        Eigen::MatrixXd r(d.description().reflectors.size(), 3);
        for (std::size_t k = 0; k < d.description().reflectors.size(); ++k) r.row(k) = d.description().reflectors[k];
        return r;
      })
      .def("link_placements", [](const DescribedModel& d, const Eigen::VectorXd& q) {
        if (q.size() != d.nv()) throw Error("q: expected " + std::to_string(d.nv()) + " values");
        DescribedData data = d.make_data();
        d.placements(q, data);
        std::vector<Eigen::Matrix4d> v;
        for (const auto& T : data.oMl) v.push_back(T.matrix());
        return v;
      }, py::arg("q"), "The 4 x 4 placement (mm) of every link (link_names' order) at q.")
      .def("fk", [](const DescribedModel& d, const pdcal_py::RowsRef& a) { return result(described_fk(d, a)); },
           py::arg("actuators"),
           "N x actuators (mm, rad) -> (poses N x commanded, actuators, q N x nv, converged), seeded at home.")
      .def("ik", [](const DescribedModel& d, const pdcal_py::RowsRef& x) { return result(described_ik(d, x)); },
           py::arg("poses"),
           "N x commanded (mm, rad) -> (poses reached, actuators N x actuators, q N x nv, converged), seeded at home.")
      .def_property_readonly("actuator_limits", [](const DescribedModel& d) {
        Eigen::MatrixXd l(d.num_actuators(), 2);
        for (int a = 0; a < d.num_actuators(); ++a)
          l.row(a) << d.description().actuator_limits[a][0], d.description().actuator_limits[a][1];
        return l;
      }, "actuators x 2: [min, max] (mm, rad); 0, 0 where no limit was given.")
      .def("workspace_grid", &described_workspace_grid,
           "The pdcal.workspace grid: N x commanded (mm, rad), the last coordinate varying fastest.")
      .def("check_workspace", [](const DescribedModel& d) {
        const DescribedWorkspaceCheck w = check_described_workspace(d);
        py::dict out;
        out["n"] = w.n;
        out["reachable"] = w.reachable;
        out["within_limits"] = w.within_limits;
        out["failed"] = w.failed;
        out["singular"] = w.singular;
        out["actuator_min"] = w.actuator_min;
        out["actuator_max"] = w.actuator_max;
        out["cond_min"] = w.cond_min;
        out["cond_median"] = w.cond_median;
        out["cond_max"] = w.cond_max;
        out["first_failure"] = w.first_failure;
        out["table"] = w.table;
        return out;
      }, "Every grid configuration by IK from home: a dict of the counts, the actuator ranges, the condition "
         "numbers and the table (N x commanded + actuators + 2: pose, actuators, condition, status 0 ok, 1 "
         "outside the limits, 2 unreachable, 3 singular; mm, rad).");
}

pdcal_py::Register reg(12, &BindDescribed);
}  // namespace
