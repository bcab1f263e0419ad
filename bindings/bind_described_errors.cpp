// The generic error model of described mechanisms (pdcal/described_errors.hpp) and its
// identifiability (pdcal/described_identifiability.hpp): methods added to DescribedMechanism.
#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include "pdcal/described_identifiability.hpp"
#include "pdcal/described_validation.hpp"
#include "convert.hpp"
#include "registry.hpp"

namespace py = pybind11;
using namespace pdcal;

namespace {

std::vector<std::string> set_names(const DescribedModel& d, const std::string& set) {
  const auto all = described_error_names(d.description());
  std::vector<std::string> v;
  for (int i : described_error_set(d.description(), set)) v.push_back(all[i]);
  return v;
}

py::dict jacobian_dict(const DescribedModel& d, const Eigen::VectorXd& actuators) {
  const DescribedErrorJacobian J = described_error_jacobian_at(d, actuators);
  const auto names = described_error_names(d.description());
  std::vector<std::string> breaks;
  for (int i : J.breaks_closure) breaks.push_back(names[i]);
  using namespace pybind11::literals;
  return py::dict("names"_a = names, "tool"_a = J.tool, "points"_a = J.points, "closure_gap"_a = J.closure_gap,
                  "breaks_closure"_a = breaks);
}

py::dict identifiability_dict(const DescribedModel& d, const std::string& set, int n, unsigned seed,
                              const std::string& scaling, double rtol, const std::string& prior) {
  DescribedIdentifiabilityOptions o;
  o.error_set = set;
  o.n = n;
  o.seed = seed;
  o.analysis.scaling = column_scaling_from_string(scaling);
  o.analysis.relative_tolerance = rtol;
  if (!prior.empty()) {
    o.prior_sigma = read_described_tolerances(d.description(), prior).sigma;
    o.prior_source = prior;
  }
  const DescribedIdentifiability r = described_identifiability(d, o);
  using namespace pybind11::literals;
  py::list redundant;
  for (const auto& red : r.redundant) {
    py::list deps;
    for (const auto& dep : red.depends_on) deps.append(py::make_tuple(dep.name, dep.weight));
    redundant.append(py::dict("name"_a = red.name, "reason"_a = red.reason(), "zero_column"_a = red.zero_column,
                              "classic"_a = red.classic, "depends_on"_a = deps));
  }
  py::dict held;
  for (const auto& [name, sigma] : r.held_by_prior) held[py::str(name)] = sigma;
  return py::dict("mechanism"_a = r.mechanism, "error_set"_a = r.error_set, "n_configurations"_a = r.n_configurations,
                  "errors"_a = r.errors, "identifiable"_a = r.identifiable, "redundant"_a = redundant,
                  "breaks_closure"_a = r.breaks_closure, "configurations"_a = r.configurations, "rank"_a = r.result.rank,
                  "singular_values"_a = r.result.singular_values, "held_by_prior"_a = held, "undetermined"_a = r.undetermined,
                  "summary"_a = described_identifiability_summary(r));
}

py::dict validation_dict(const DescribedModel& d, const std::string& set, int n, unsigned seed) {
  DescribedValidationOptions o;
  o.error_set = set;
  o.n = n;
  o.seed = seed;
  const DescribedValidation v = validate_described_model(d, o);
  Eigen::MatrixXd exact(v.rows.size(), 6), linear(v.rows.size(), 6);
  for (std::size_t i = 0; i < v.rows.size(); ++i) {
    exact.row(i) = v.rows[i].exact.transpose();
    linear.row(i) = v.rows[i].linear.transpose();
  }
  using namespace pybind11::literals;
  return py::dict("mechanism"_a = v.mechanism, "error_set"_a = v.error_set, "error_names"_a = v.error_names,
                  "errors"_a = v.errors, "not_drawn"_a = v.left_out, "poses"_a = v.poses, "exact"_a = exact,
                  "linear"_a = linear, "max_dp_percent"_a = v.max_dp_percent, "max_dOmega_percent"_a = v.max_dOmega_percent,
                  "max_dp_vector_deviation_mm"_a = v.max_dp_vector_deviation,
                  "max_dOmega_vector_deviation_rad"_a = v.max_dOmega_vector_deviation,
                  "summary"_a = described_validation_summary(v));
}

void BindDescribedErrors(py::module_& m) {
  auto cls = py::reinterpret_borrow<py::class_<DescribedModel>>(m.attr("DescribedMechanism"));
  cls.def("error_names", &set_names, py::arg("error_set") = "full",
          "The generic errors' names (docs/mechanisms.md): 'full' (every joint origin's 6, then the actuators' "
          "offsets) or one of the description's pdcal.error_sets.")
      .def_property_readonly("error_sets", [](const DescribedModel& d) {
        std::vector<std::string> v{"full"};
        for (const auto& s : d.description().error_sets) v.push_back(s.name);
        return v;
      }, "The error sets: full, then the description's pdcal.error_sets.")
      .def("error_jacobian", &jacobian_dict, py::arg("actuators"),
           "At actuator readings (mm, rad; FK from home): a dict of names, tool (6 x n: d(x y z alpha beta gamma)/"
           "d(errors)), points (3K x n: the reflectors' base-frame positions), closure_gap (n) and breaks_closure "
           "(the errors the loops cannot take up); mm and rad.")
      .def("with_errors", [](const DescribedModel& d, const Eigen::VectorXd& values) {
        return DescribedModel(apply_described_errors(d.description(), values));
      }, py::arg("values"),
           "The true machine: every error of error_names() given (mm, rad), folded into the joint origins.")
      .def("identifiability", &identifiability_dict, py::arg("error_set") = "full", py::arg("n") = 60,
           py::arg("seed") = 1, py::arg("scaling") = "none", py::arg("relative_tolerance") = 0.0, py::arg("prior") = "",
           "The generic errors' identifiability from the reflector points over n reachable workspace-grid "
           "configurations, the tracker's pose first: a dict of mechanism, error_set, n_configurations, errors, "
           "identifiable, redundant (dicts of name, reason, zero_column, classic, depends_on), breaks_closure, "
           "configurations, rank, singular_values, held_by_prior and undetermined (with a prior: a tolerances file "
           "over the generic names, the redundant errors a tolerance holds, name -> sigma in mm or deg, and the "
           "others) and summary (the CLI's text).")
      .def("validate_model", &validation_dict, py::arg("error_set") = "full", py::arg("n") = 60, py::arg("seed") = 1,
           "The generic error model against the exact perturbed kinematics: errors of the set drawn in +-0.2 mm / "
           "+-0.02 deg (seed), over n reachable workspace-grid configurations; a dict of mechanism, error_set, "
           "error_names, errors, not_drawn (those the loops cannot take up), poses, exact and linear (N x 6 tool-pose "
           "errors, mm and rad), max_dp_percent, max_dOmega_percent, the vector deviations and summary.");
}

pdcal_py::Register reg(13, &BindDescribedErrors);
}  // namespace
