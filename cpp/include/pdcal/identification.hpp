// Identification of the geometric errors from laser-tracker measurements (paper Section 5,
// and past it): the paper's linear least squares (Eq. 36), iterated Gauss-Newton on the
// exact model, and a nonlinear bundle-style calibration on Ceres on the raw reflector points.
#pragma once
#include <string>
#include <vector>

#include "pdcal/calibration.hpp"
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

// Which errors the structural model's identifiable set may fit (see docs/models.md).
enum class ParameterSet {
  Physical,  // what the physics identifies: under the paper model x0, z0, tx, tz, c0 are held
             // (only its nominal-h gamma of Eq. 16 separates them); the joint-axes model as is
  Paper,     // the paper model's whole rank-35 set (reproduces the paper)
};
// "physical" or "paper".
std::string to_string(ParameterSet f);
// The parameter set named "physical" or "paper"; throws Error otherwise.
ParameterSet parameter_set_from_string(const std::string& s);
// The errors ParameterSet::Physical holds under the paper model: x0, z0, tx, tz, c0.
std::vector<int> paper_model_only_errors();

// A Gaussian prior on errors (manufacturing tolerances): one sigma and mean per error, in
// engine units; sigma 0 = no prior on that error.
struct ErrorPrior {
  ErrorVector sigma = ErrorVector::Zero();
  ErrorVector mean = ErrorVector::Zero();
  std::string source;  // the tolerances file, for provenance
  bool empty() const { return !(sigma.array() > 0).any(); }
};
// Reads a tolerances file (JSON, format "pdcal-tolerances", version 1: "tolerances" {"g1_mm":
// 0.2, ..., "phi1_deg": 0.02}, optional "mean" {...}); names not given carry no prior; throws
// Error naming the file and key.
ErrorPrior read_tolerances(const std::string& path);
// Parses a tolerances file's text; `source` names it in errors.
ErrorPrior tolerances_from_json(const std::string& text, const std::string& source);

// Options of identify().
struct IdentifyOptions {
  StructuralModel model = StructuralModel::Paper;
  IdentifyMethod method = IdentifyMethod::Bundle;
  // The parameter set of linear and bundle (paper-linear, the paper's method, always fits the paper's).
  ParameterSet fit = ParameterSet::Physical;
  ErrorPrior prior;  // bundle: maximum a posteriori with this prior (empty: plain least squares)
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
};

// Identifies from a measurement table (rows of set "identify" only are used to identify;
// rows of set "verify" only to report the verification errors).
Calibration identify(const Mechanism& m, const MeasurementTable& table, const IdentifyOptions& o);

}  // namespace pdcal
