// pdcal._core: the pybind11 module. Areas register themselves (registry.hpp).
#include <pybind11/pybind11.h>

#include <exception>
#include <new>
#include <string>

#include "app/build_info.hpp"
#include "pdcal/common.hpp"
#include "registry.hpp"

namespace py = pybind11;

namespace {

// Every C++ exception that reaches Python is a PdcalError (a ValueError) with one clear line:
// bad input as the engine words it, a library's exception named as such, never a crash.
PyObject* pdcal_error = nullptr;  // the module's PdcalError (the module keeps it alive)

void translate(std::exception_ptr p) {
  try {
    if (p) std::rethrow_exception(p);
  } catch (const pdcal::Error&) {
    throw;  // register_exception's translator answers
  } catch (const py::builtin_exception&) {
    throw;  // pybind11's own (TypeError, IndexError ...): its translator answers
  } catch (const py::error_already_set&) {
    throw;
  } catch (const std::bad_alloc&) {
    PyErr_SetString(pdcal_error, "out of memory (an input or a count too large?)");
  } catch (const std::exception& e) {
    PyErr_SetString(pdcal_error, (std::string("internal error: ") + e.what()).c_str());
  }
}

}  // namespace

PYBIND11_MODULE(_core, m) {
  m.doc() = "pdcal engine: kinematic calibration of the PUU-2PR(RPRR)S parallel mechanism";
  m.attr("__version__") = PDCAL_VERSION;
  // The git commit of the build (configure time; "unknown" outside a checkout): --version prints both.
  m.attr("__git_commit__") = pdcal::git_commit();
  // pdcal::Error reaches Python as PdcalError, a subclass of ValueError.
  pdcal_error = py::register_exception<pdcal::Error>(m, "PdcalError", PyExc_ValueError).ptr();
  py::register_exception_translator(&translate);
  for (auto& [order, bind] : pdcal_py::registry()) bind(m);
}
