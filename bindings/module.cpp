// pdcal._core: the pybind11 module. Areas register themselves (registry.hpp).
#include <pybind11/pybind11.h>

#include "pdcal/common.hpp"
#include "registry.hpp"

namespace py = pybind11;

PYBIND11_MODULE(_core, m) {
  m.doc() = "pdcal engine: kinematic calibration of the PUU-2PR(RPRR)S parallel mechanism";
  m.attr("__version__") = PDCAL_VERSION;
  // pdcal::Error reaches Python as PdcalError, a subclass of ValueError.
  py::register_exception<pdcal::Error>(m, "PdcalError", PyExc_ValueError);
  for (auto& [order, bind] : pdcal_py::registry()) bind(m);
}
