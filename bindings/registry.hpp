// Each bindings/*.cpp registers its Bind<Area>(module&) here at static-initialisation time,
// so that adding an area never needs an edit of module.cpp. Areas bind in `order`.
#pragma once
#include <pybind11/pybind11.h>

#include <functional>
#include <map>
#include <string>

namespace pdcal_py {
namespace py = pybind11;
using BindFn = void (*)(py::module_&);
inline std::multimap<int, BindFn>& registry() {
  static std::multimap<int, BindFn> r;
  return r;
}
struct Register {
  Register(int order, BindFn f) { registry().emplace(order, f); }
};
}  // namespace pdcal_py
