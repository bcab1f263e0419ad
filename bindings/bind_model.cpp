// Identifiability analysis and the validation of the error model (model.py wraps these).
#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include "app/commands_model.hpp"
#include "pdcal/identifiability.hpp"
#include "core/table.hpp"
#include "pdcal/validation.hpp"
#include "convert.hpp"
#include "model/validation_table.hpp"
#include "registry.hpp"

namespace py = pybind11;
using namespace pdcal;
using namespace pdcal_py;

namespace {


void BindIdentifiabilityOptions(py::module_& m) {
  pdcal_py::bind_choice<ColumnScaling>(
      m, "ColumnScaling", "Column scaling before an identifiability analysis or a plan.",
      {{"None_", ColumnScaling::None}, {"Unit", ColumnScaling::Unit}, {"Expected", ColumnScaling::Expected}},
      &column_scaling_from_string);
  using O = IdentifiabilityOptions;
  py::class_<O>(m, "IdentifiabilityOptions", "Options of the analysis (defaults: the engine's).")
      .def(py::init<>())
      .def_readwrite("scaling", &O::scaling, "none (as given), unit (unit column norms) or expected")
      .def_readwrite("expected_sizes", &O::expected_sizes, "expected scaling: size per column (empty: by name)")
      .def_readwrite("expected_length_mm", &O::expected_length_mm, "expected size of a length error (mm)")
      .def_readwrite("expected_angle_deg", &O::expected_angle_deg, "expected size of an angle error (deg)")
      .def_readwrite("relative_tolerance", &O::relative_tolerance, "of the rank decisions (0: 1e-9)");
  using M = ModelIdentifiabilityOptions;
  py::class_<M>(m, "ModelIdentifiabilityOptions", "Options of the 44-error analysis (defaults: the engine's).")
      .def(py::init<>())
      .def_readwrite("model", &M::model, "structural model of the PUU limb")
      .def_readwrite("method", &M::method, "Jacobian: auto (paper for the paper model, exact otherwise), paper, exact")
      .def_readwrite("order", &M::order, "error names to put first (the rest follow in the paper's order)")
      .def_readwrite("analysis", &M::analysis, "the analysis' options")
      .def_readwrite("threads", &M::threads, "0 = all cores");
}

void BindIdentifiabilityResult(py::module_& m) {
  using R = IdentifiabilityResult;
  py::class_<R>(m, "IdentifiabilityResult", "Plain QR (order used), pivoted QR and SVD of a stacked Jacobian.")
      .def_readonly("n_rows", &R::n_rows)
      .def_readonly("n_columns", &R::n_columns)
      .def_readonly("column_names", &R::column_names, "in the order used")
      .def_readonly("scaling", &R::scaling)
      .def_readonly("column_scales", &R::column_scales)
      .def_readonly("column_norms", &R::column_norms)
      .def_readonly("rank", &R::rank, "plain QR: non-zero diagonals")
      .def_readonly("r_diagonal", &R::r_diagonal)
      .def_readonly("r_relative", &R::r_relative)
      .def_readonly("zero_diagonal_columns", &R::zero_diagonal_columns, "1-based, order used")
      .def_readonly("zero_columns", &R::zero_columns, "1-based: all-zero columns")
      .def_readonly("redundant_indices", &R::redundant_indices, "0-based")
      .def_readonly("identifiable_indices", &R::identifiable_indices, "0-based")
      .def_readonly("redundant", &R::redundant)
      .def_readonly("identifiable", &R::identifiable)
      .def_readonly("relative_tolerance", &R::relative_tolerance)
      .def_readonly("tolerance", &R::tolerance)
      .def_readonly("qr_smallest_kept", &R::qr_smallest_kept)
      .def_readonly("qr_largest_dropped", &R::qr_largest_dropped)
      .def_readonly("pivoted_rank", &R::pivoted_rank)
      .def_readonly("pivot_order", &R::pivot_order)
      .def_readonly("pivoted_diagonal", &R::pivoted_diagonal)
      .def_readonly("singular_values", &R::singular_values, "descending")
      .def_readonly("svd_rank", &R::svd_rank)
      .def_readonly("svd_tolerance", &R::svd_tolerance)
      .def_readonly("gap", &R::gap, "sigma_rank / sigma_rank+1")
      .def_readonly("condition_number", &R::condition_number)
      .def_property_readonly("text", &R::summary, "the table for the terminal");
  using M = ModelIdentifiability;
  py::class_<M>(m, "ModelIdentifiability", "The analysis of the 44-error model over configurations.")
      .def_readonly("model", &M::model)
      .def_readonly("method", &M::method, "the Jacobian used")
      .def_readonly("n_configurations", &M::n_configurations)
      .def_readonly("order", &M::order, "0-based error indices, the column order used")
      .def_readonly("result", &M::result)
      .def_property_readonly("json", &identifiability_to_json, "the JSON report");
}

void BindIdentifiability(py::module_& m) {
  BindIdentifiabilityOptions(m);
  BindIdentifiabilityResult(m);
  m.def("analyze_identifiability", &analyze_identifiability, py::arg("H"), py::arg("column_names"),
        py::arg("options") = IdentifiabilityOptions(), py::call_guard<py::gil_scoped_release>(),
        "Plain QR (given order), pivoted QR and SVD of a stacked Jacobian.");
  m.def("random_grid_poses", &random_grid_poses, py::arg("mechanism"), py::arg("n"), py::arg("seed"));
  m.def("paper_reordered_names", &paper_reordered_names);
  m.def("column_order_from_names", &column_order_from_names, py::arg("order"), py::arg("names"));
  m.def("model_identifiability",
        [](const Mechanism& mech, const pdcal_py::RowsRef& poses, const ModelIdentifiabilityOptions& o) {
          const pdcal_py::RowsRef p = pdcal_py::rows(poses, 5, "configurations");
          py::gil_scoped_release nogil;
          return model_identifiability(mech, p, o);
        },
        py::arg("mechanism"), py::arg("poses"), py::arg("options") = ModelIdentifiabilityOptions());
}

void BindValidationResults(py::module_& m) {
  using P = ValidationPoseMax;
  py::class_<P>(m, "ValidationPoseMax", "Maxima over the positions of one orientation.")
      .def_readonly("pose", &P::pose, "1-based orientation")
      .def_readonly("alpha", &P::alpha, "rad")
      .def_readonly("beta", &P::beta, "rad")
      .def_readonly("dp_deviation", &P::dp_deviation, "mm: max | |dp|_exact - |dp|_linear |")
      .def_readonly("dp_percent", &P::dp_percent)
      .def_readonly("dOmega_deviation", &P::dOmega_deviation, "rad")
      .def_readonly("dOmega_percent", &P::dOmega_percent)
      .def_readonly("dp_vector_deviation", &P::dp_vector_deviation, "mm: max |dp_exact - dp_linear|")
      .def_readonly("dOmega_vector_deviation", &P::dOmega_vector_deviation, "rad");
  using C = ValidationCase;
  py::class_<C>(m, "ValidationCase", "One exact machine against one linear model.")
      .def_readonly("name", &C::name)
      .def_readonly("description", &C::description)
      .def_readonly("machine", &C::machine, "structural model of the exact kinematics")
      .def_readonly("linear_model", &C::linear)
      .def_readonly("per_pose", &C::per_pose)
      .def_readonly("max_dp_percent", &C::max_dp_percent)
      .def_readonly("max_dOmega_percent", &C::max_dOmega_percent)
      .def_property_readonly("columns", [](const C& c) { return validation_case_table(c).columns; })
      .def_property_readonly("table", [](const C& c) { return validation_case_table(c).data; },
                             "per configuration, file units (mm, deg, percent), columns in `columns`")
      .def_property_readonly("csv", &validation_case_csv);
  using R = ValidationResult;
  py::class_<R>(m, "ValidationResult", "The paper's Section 2.4 check.")
      .def_readonly("model", &R::model)
      .def_readonly("seed", &R::seed)
      .def_readonly("errors", &R::errors, "the 44 errors used (mm, rad)")
      .def_readonly("cases", &R::cases)
      .def_property_readonly("text", &R::summary)
      .def_property_readonly("json", &validation_to_json);
}

void BindValidation(py::module_& m) {
  using O = ValidationOptions;
  py::class_<O>(m, "ValidationOptions", "Options of the validation (defaults: the engine's).")
      .def(py::init<>())
      .def_readwrite("model", &O::model, "the machine the exact kinematics simulate")
      .def_readwrite("seed", &O::seed, "of random_errors(seed, length_mm, angle_deg)")
      .def_readwrite("length_mm", &O::length_mm, "range of the length errors (mm)")
      .def_readwrite("angle_deg", &O::angle_deg, "range of the angle errors (deg)")
      .def_readwrite("orientations", &O::orientations, "[alpha, beta] (rad); empty: the paper's Poses 1-3")
      .def_readwrite("positions", &O::positions, "[x, y, z] (mm); empty: 20 over the workspace")
      .def_readwrite("threads", &O::threads, "0 = all cores");
  BindValidationResults(m);
  m.def("validate_model",
        [](const Mechanism& mech, const ValidationOptions& o) {
          if (!(o.length_mm > 0) || !(o.angle_deg > 0)) throw Error("validate-model: error ranges must be > 0");
          py::gil_scoped_release nogil;
          return validate_model(mech, o);
        },
        py::arg("mechanism"), py::arg("options") = ValidationOptions());
}

void BindModel(py::module_& m) {
  BindIdentifiability(m);
  BindValidation(m);
}
pdcal_py::Register reg(30, &BindModel);
}  // namespace
