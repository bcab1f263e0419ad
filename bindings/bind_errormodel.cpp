// The identification Jacobians and the exact sensitivities.
#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include "pdcal/errormodel.hpp"
#include "convert.hpp"
#include "registry.hpp"

namespace py = pybind11;
using namespace pdcal;
using namespace pdcal_py;

namespace {
void BindExactSensitivity(py::module_& m) {
  using S = ExactSensitivity;
  py::class_<S>(m, "ExactSensitivity", "Exact derivatives at an assembled configuration (engine units).")
      .def_readonly("X", &S::X, "pose of {O2} in {O1}")
      .def_readonly("P", &S::P, "tool position in the base frame")
      .def_readonly("R", &S::R, "tool orientation in the base frame")
      .def_readonly("tool", &S::tool, "[P, Euler X-Y-Z of R]")
      .def_readonly("dX", &S::dX, "d X / d e (6 x 44)")
      .def_readonly("dtool", &S::dtool, "d tool / d e (6 x 44, Euler-angle differences)")
      .def_readonly("dTheta", &S::dTheta, "R(e + de) = exp([dTheta de]x) R, base frame (3 x 44)");
  m.def("exact_sensitivity",
        [](const Mechanism& mech, const Eigen::VectorXd& e, const Vec6& X, const Vec5& q, StructuralModel model) {
          return exact_sensitivity(mech.nominal(), pdcal_py::to_errors(e), X, q, model);
        },
        py::arg("mechanism"), py::arg("errors"), py::arg("X"), py::arg("q"), py::arg("model") = StructuralModel::Paper);
}

void BindErrorModel(py::module_& m) {
  pdcal_py::bind_choice<JacobianMethod>(m, "JacobianMethod", "The identification Jacobian: the paper's or the exact one.",
                                        {{"Paper", JacobianMethod::Paper}, {"Exact", JacobianMethod::Exact}},
                                        &jacobian_method_from_string);
  m.def("identification_jacobians",
        [](const Mechanism& mech, const RowsRef& poses, StructuralModel model, JacobianMethod method,
           const std::vector<int>& columns, int threads) {
          const RowsRef p = pdcal_py::rows(poses, 5, "poses");
          py::gil_scoped_release nogil;
          return identification_jacobians(mech, p, model, method, columns, threads);
        },
        py::arg("mechanism"), py::arg("poses"), py::arg("model") = StructuralModel::Paper,
        py::arg("method") = JacobianMethod::Paper, py::arg("columns") = std::vector<int>{}, py::arg("threads") = 0,
        "Stacked (6N x k) identification Jacobians at the nominal machine for N x 5 target poses.");
  BindExactSensitivity(m);
}
pdcal_py::Register reg(20, &BindErrorModel);
}  // namespace
