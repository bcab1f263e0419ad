// Conversions shared by the bindings (one place each).
#pragma once
#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include <string>

#include "pdcal/identification.hpp"

namespace pdcal_py {
namespace py = pybind11;

// A 44-vector from Python, checked.
inline pdcal::ErrorVector to_errors(const Eigen::VectorXd& e) {
  if (e.size() != pdcal::kNumErrors)
    throw pdcal::Error("errors: expected 44 values, got " + std::to_string(e.size()));
  return e;
}

// PoseErrors as the dict pdcal.identification.PoseErrors.from_dict reads.
inline py::dict pose_errors_dict(const pdcal::PoseErrors& e) {
  py::dict d;
  d["set"] = e.set;
  d["config"] = e.config;
  d["position_mm"] = e.position_mm;
  d["orientation_deg"] = e.orientation_deg;
  d["alpha_beta_deg"] = e.alpha_beta_deg;
  return d;
}
}  // namespace pdcal_py
