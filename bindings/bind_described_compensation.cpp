// Compensation of a described mechanism (pdcal/described_compensation.hpp) and the described
// calibration file a controller reads (pdcal/described_calibration.hpp): methods added to
// DescribedMechanism, and the calibration file of given errors.
#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include "pdcal/described_compensation.hpp"
#include "pdcal/described_errors.hpp"
#include "convert.hpp"
#include "registry.hpp"

namespace py = pybind11;
using namespace pdcal;

namespace {

DescribedCompensator make(const DescribedModel& d, const std::string& calibration, const Eigen::VectorXd& errors) {
  if (!calibration.empty() && errors.size())
    throw Error("compensate: give a calibration file or errors, not both");
  DescribedCompensationOptions o;
  if (!calibration.empty()) return DescribedCompensator(d, read_calibration_for(d, calibration), calibration, o);
  return DescribedCompensator(d, errors, o);
}

// The readings of N targets (the commanded coordinates, mm and rad), each solved from home.
MatrixXdR compensate(const DescribedModel& d, const pdcal_py::RowsRef& targets, const std::string& calibration,
                     const Eigen::VectorXd& errors) {
  DescribedCompensator c = make(d, calibration, errors);
  return c.compensate_batch(pdcal_py::rows(targets, d.num_commanded(), "targets"), "targets");
}

// FK of the identified machine over N rows of readings: (poses N x commanded, converged).
py::tuple compensated_fk(const DescribedModel& d, const pdcal_py::RowsRef& actuators, const std::string& calibration,
                         const Eigen::VectorXd& errors) {
  DescribedCompensator c = make(d, calibration, errors);
  const auto a = pdcal_py::rows(actuators, d.num_actuators(), "actuators");
  MatrixXdR poses = MatrixXdR::Zero(a.rows(), d.num_commanded());
  std::vector<int> ok(static_cast<std::size_t>(a.rows()), 0);
  Eigen::VectorXd row(d.num_actuators());
  for (Eigen::Index i = 0; i < a.rows(); ++i) {
    row = a.row(i).transpose();
    c.reset();
    ok[static_cast<std::size_t>(i)] = c.forward(row.data(), poses.row(i).data()).ok();
  }
  return py::make_tuple(poses, ok);
}

// A described calibration whose identified errors are given (one per error_names(), mm and rad):
// its JSON text, the description's fingerprint in it.
std::string calibration_json(const DescribedModel& d, const Eigen::VectorXd& errors, const std::string& error_set) {
  const auto names = described_error_names(d.description());
  if (errors.size() != static_cast<Eigen::Index>(names.size()))
    throw Error("errors: expected " + std::to_string(names.size()) + " values (error_names()), got " +
                std::to_string(errors.size()));
  DescribedCalibration c;
  c.mechanism = description_fingerprint(d.description());
  c.method = "given";
  c.error_set = error_set;
  c.error_names = names;
  c.errors = errors;
  c.identified.assign(names.size(), 0);
  for (int i : described_error_set(d.description(), error_set)) c.identified[static_cast<std::size_t>(i)] = 1;
  for (std::size_t i = 0; i < names.size(); ++i)
    if (!c.identified[i] && errors[static_cast<Eigen::Index>(i)] != 0)
      throw Error("errors: " + names[i] + " is not in the error set " + error_set + " but is not 0");
  c.stddev.setZero(errors.size());
  c.converged = true;
  return described_calibration_to_json(c);
}

void BindDescribedCompensation(py::module_& m) {
  auto cls = py::reinterpret_borrow<py::class_<DescribedModel>>(m.attr("DescribedMechanism"));
  cls.def("compensate", &compensate, py::arg("targets"), py::arg("calibration") = "",
          py::arg("errors") = Eigen::VectorXd(),
          "The actuator readings (N x actuators, mm and rad) that bring the tool to the targets (N x commanded "
          "coordinates, mm and rad, the base frame) on the machine of a described calibration file, or of errors "
          "(one per error_names()), or the nominal machine; each row solved from home; PdcalError naming the row "
          "that cannot be compensated, or a calibration made for another description.")
      .def("compensated_fk", &compensated_fk, py::arg("actuators"), py::arg("calibration") = "",
           py::arg("errors") = Eigen::VectorXd(),
           "Forward kinematics of that machine: readings (N x actuators) -> (poses N x commanded, converged).");
  cls.def_property_readonly("closures_path", [](const DescribedModel& d) { return d.description().yaml_path; },
                            "The closures YAML file the description was read with.")
      .def_property_readonly("home_commanded", [](const DescribedModel& d) {
        return Eigen::VectorXd(DescribedCompensator(d, Eigen::VectorXd()).home_commanded());
      }, "The commanded coordinates of the home configuration (mm, rad).")
      .def_property_readonly("home_actuators", [](const DescribedModel& d) { return d.actuators(d.home()); },
                             "The actuator readings of the home configuration (mm, rad).")
      .def_property_readonly("actuator_is_angular", [](const DescribedModel& d) {
        std::vector<bool> v;
        for (int a : d.description().actuated) v.push_back(d.description().joints[a].type != JointType::Prismatic);
        return v;
      }, "Per actuator: True for a revolute joint (rad; its file column <joint>_deg), False for a prismatic one (mm).");
  m.def("described_calibration_json", &calibration_json, py::arg("mechanism"), py::arg("errors"),
        py::arg("error_set") = "full",
        "The text of a described calibration file (pdcal-described-calibration) for `mechanism` whose errors "
        "(one per error_names(), mm and rad) are given: those of error_set identified, the others 0.");
}

pdcal_py::Register reg(14, &BindDescribedCompensation);
}  // namespace
