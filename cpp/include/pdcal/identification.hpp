// Identification of the geometric errors from laser-tracker measurements (paper Section 5,
// and past it): the paper's linear least squares (Eq. 36), iterated Gauss-Newton on the
// exact model, and a nonlinear bundle-style calibration on Ceres on the raw reflector points.
#pragma once
#include <string>
#include <vector>

#include "pdcal/calibration.hpp"
#include "pdcal/drift.hpp"
#include "pdcal/errormodel.hpp"
#include "pdcal/measurement.hpp"

namespace pdcal {

// The identification method.
enum class IdentifyMethod {
  PaperLinear,  // one step of Eq. (36) with the paper's analytic Jacobian (the paper's method)
  Linear,       // weighted linear least squares iterated (Gauss-Newton on the exact model)
  Bundle,       // Ceres, reflector points, tracker pose as an SE(3) block (starts from Linear)
};
// "paper-linear", "linear" or "bundle".
std::string to_string(IdentifyMethod m);
// The method named "paper-linear", "linear" or "bundle"; throws Error otherwise.
IdentifyMethod identify_method_from_string(const std::string& s);

// The default tracker noise: 15 um + 0.5 um per metre of distance, each coordinate.
constexpr double kTrackerNoiseA_mm = 0.015, kTrackerNoiseB_mm_per_m = 0.0005;

// The laser tracker's point noise, one sigma on each coordinate: a + b * distance.
struct TrackerNoise {
  double a_mm = kTrackerNoiseA_mm;
  double b_mm_per_m = kTrackerNoiseB_mm_per_m;
  double sigma(double distance_mm) const { return a_mm + b_mm_per_m * distance_mm / 1000.0; }
};

// Options of identify().
struct IdentifyOptions {
  StructuralModel model = StructuralModel::Paper;
  IdentifyMethod method = IdentifyMethod::Bundle;
  TrackerNoise noise;
  std::string robust_loss = "none";  // "none" | "huber" | "cauchy"
  double robust_scale = 3.0;         // in units of sigma
  double triangle_tolerance_mm = 0.5;
  bool drop_bad_triangles = false;
  int max_iterations = 50;
  double step_tolerance = 1e-10;  // Gauss-Newton: stop when the scaled step is below this
  // Identifiable set: by default from the QR analysis of the problem as posed; or the names
  // given here (the rest fixed at zero).
  std::vector<std::string> identify_only;
  int threads = 0;
  DriftOptions drift;  // the tracker's drift, estimated from a drift set and removed (issue 11b)
};

// Identifies from a measurement table (rows of set "identify" only are used to identify;
// rows of set "verify" only to report the verification errors; rows of set "drift" give the
// tracker's drift, removed from the others first: Calibration::drift).
Calibration identify(const Mechanism& m, const MeasurementTable& table, const IdentifyOptions& o);

}  // namespace pdcal
