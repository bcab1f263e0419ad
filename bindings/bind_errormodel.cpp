// The identification Jacobians.
#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include "pdcal/errormodel.hpp"
#include "convert.hpp"
#include "registry.hpp"

namespace py = pybind11;
using namespace pdcal;

namespace {
void BindErrorModel(py::module_& m) {
  m.def("identification_jacobians",
        [](const Mechanism& mech, const MatrixXdR& poses, const std::string& model, const std::string& method,
           const std::vector<int>& columns, int threads) {
          py::gil_scoped_release nogil;
          return identification_jacobians(mech, poses, structural_model_from_string(model),
                                          jacobian_method_from_string(method), columns, threads);
        },
        py::arg("mechanism"), py::arg("poses"), py::arg("model") = "paper", py::arg("method") = "paper",
        py::arg("columns") = std::vector<int>{}, py::arg("threads") = 0,
        "Stacked (6N x k) identification Jacobians at the nominal machine for N x 5 target poses.");
  m.def("exact_sensitivity",
        [](const Mechanism& mech, const Eigen::VectorXd& e, const Vec6& X, const Vec5& q, const std::string& model) {
          ExactSensitivity s = exact_sensitivity(mech.nominal(), pdcal_py::to_errors(e), X, q, structural_model_from_string(model));
          py::dict d;
          d["X"] = s.X;
          d["tool"] = s.tool;
          d["P"] = s.P;
          d["R"] = s.R;
          d["dX"] = Eigen::MatrixXd(s.dX);
          d["dtool"] = Eigen::MatrixXd(s.dtool);
          d["dTheta"] = Eigen::MatrixXd(s.dTheta);
          return d;
        },
        py::arg("mechanism"), py::arg("errors"), py::arg("X"), py::arg("q"), py::arg("model") = "paper");
}
pdcal_py::Register reg(20, &BindErrorModel);
}  // namespace
