// Conversions shared by the bindings (one place each): array inputs, the 44 errors, rigid
// transforms, the engine's choices as py::enum_, and Python callbacks called by the engine.
#pragma once
#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <cctype>
#include <functional>
#include <initializer_list>
#include <string>
#include <utility>
#include <vector>

#include "pdcal/mechanism.hpp"

namespace pdcal_py {
namespace py = pybind11;

// An N x k input array: a C-ordered float64 array is read in place, anything else is
// converted once by pybind11.
using RowsRef = Eigen::Ref<const pdcal::MatrixXdR>;

// The one shape check of array inputs: k columns (an empty array is 0 x k); throws
// pdcal::Error naming `what`.
inline RowsRef rows(const RowsRef& a, Eigen::Index k, const std::string& what) {
  if (a.size() == 0) return Eigen::Map<const pdcal::MatrixXdR>(nullptr, 0, k);
  if (a.cols() != k)
    throw pdcal::Error(what + ": expected an N x " + std::to_string(k) + " array, got " + std::to_string(a.rows()) +
                       " x " + std::to_string(a.cols()));
  return a;
}

// A 44-vector from Python, checked.
inline pdcal::ErrorVector to_errors(const Eigen::VectorXd& e) {
  if (e.size() != pdcal::kNumErrors)
    throw pdcal::Error("errors: expected 44 values, got " + std::to_string(e.size()));
  return e;
}

// A 4x4 rigid transform from Python, checked (rotation, translation, last row 0 0 0 1).
inline Eigen::Isometry3d to_pose(const Eigen::Matrix4d& M, const std::string& what) {
  const pdcal::Mat3 R = M.topLeftCorner<3, 3>();
  if (!M.allFinite() || (R.transpose() * R - pdcal::Mat3::Identity()).norm() > 1e-9 || R.determinant() < 0 ||
      (M.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-12)
    throw pdcal::Error(what + ": expected a 4x4 rigid transform (rotation, translation, last row 0 0 0 1)");
  Eigen::Isometry3d T;
  T.matrix() = M;
  return T;
}

inline std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

// A choice of the engine as a py::enum_. `.name` is the C++ name (JointAxes); str() is the
// engine's spelling ("joint-axes"); parse() reads that spelling, case-insensitively, and
// raises the engine's error (from_string) for an unknown one. The Python API converts the
// strings users pass with parse() (pdcal._choices).
template <class E, class FromString>
py::enum_<E> bind_choice(py::module_& m, const char* name, const char* doc,
                         std::initializer_list<std::pair<const char*, E>> values, FromString from_string) {
  py::enum_<E> e(m, name, doc);
  std::vector<E> all;
  for (const auto& [n, v] : values) {
    e.value(n, v);
    all.push_back(v);
  }
  auto spelling = [](E v) { return std::string(to_string(v)); };
  e.attr("__str__") = py::cpp_function(spelling, py::name("__str__"), py::is_method(e));
  e.def_static(
      "parse",
      [all, spelling, from_string](const std::string& s) -> E {
        for (E v : all)
          if (lower(spelling(v)) == lower(s)) return v;
        return from_string(s);
      },
      py::arg("text"), "The choice by the engine's spelling (case-insensitive); raises PdcalError naming it.");
  return e;
}

// A Python callable for the engine, which may copy it and call it with the GIL released: it
// takes the GIL back; only a raw pointer is captured, so the caller keeps `cb` alive for the
// duration of the call. None gives an empty function.
template <class... Args>
std::function<void(Args...)> gil_callback(const py::object& cb) {
  if (cb.is_none()) return nullptr;
  PyObject* raw = cb.ptr();
  return [raw](Args... a) {
    py::gil_scoped_acquire gil;
    py::handle h(raw);
    h(a...);
  };
}
}  // namespace pdcal_py
