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

// The default isotropic tracker noise: 15 um + 0.5 um per metre of distance, each coordinate.
constexpr double kTrackerNoiseA_mm = 0.015, kTrackerNoiseB_mm_per_m = 0.0005;
// The default anisotropic noise, a typical tracker's specification: across the line of sight
// (angles) 15 um + 6 um/m, along it (interferometer / ADM range) 5 um + 0.5 um/m.
constexpr double kTrackerTransverseA_mm = 0.015, kTrackerTransverseB_mm_per_m = 0.006;
constexpr double kTrackerRadialA_mm = 0.005, kTrackerRadialB_mm_per_m = 0.0005;

// The shape of the tracker's point noise: the same sigma on each coordinate, or an ellipsoid
// with a radial (range) and a transverse (angle) sigma.
enum class NoiseModelKind { Isotropic, Anisotropic };
std::string to_string(NoiseModelKind k);                           // "isotropic" | "anisotropic"
NoiseModelKind noise_model_from_string(const std::string& s);      // throws Error on other names

// The laser tracker's point noise model, at a point x in the tracker frame (d = |x|, u = x/d):
// isotropic: sigma = a + b*d on each coordinate; anisotropic: Sigma(x) = s_r^2 u u^T +
// s_t^2 (I - u u^T) with s_r = radial_a + radial_b*d and s_t = transverse_a + transverse_b*d.
struct TrackerNoise {
  NoiseModelKind kind = NoiseModelKind::Anisotropic;
  double a_mm = kTrackerNoiseA_mm;            // isotropic: constant part (mm)
  double b_mm_per_m = kTrackerNoiseB_mm_per_m;  // isotropic: part per metre of distance (mm/m)
  double transverse_a_mm = kTrackerTransverseA_mm, transverse_b_mm_per_m = kTrackerTransverseB_mm_per_m;
  double radial_a_mm = kTrackerRadialA_mm, radial_b_mm_per_m = kTrackerRadialB_mm_per_m;
  // The RMS sigma of one coordinate at a distance: a + b*d, or sqrt((s_r^2 + 2 s_t^2) / 3).
  double sigma(double distance_mm) const;
  double radial_sigma(double distance_mm) const;      // s_r (isotropic: a + b*d)
  double transverse_sigma(double distance_mm) const;  // s_t (isotropic: a + b*d)
  Mat3 covariance(const Vec3& x_tracker) const;       // Sigma(x), mm^2
  Mat3 sqrt_covariance(const Vec3& x_tracker) const;  // the symmetric L with L L = Sigma(x)
  Mat3 whitening(const Vec3& x_tracker) const;        // L^-1: whitened residual = L^-1 (predicted - measured)
};

// Which errors the structural model's identifiable set may fit (see docs/models.md).
enum class ParameterSet {
  Auto,      // per method: Physical for bundle, Paper for linear and paper-linear (what each does best)
  Physical,  // what the physics identifies: under the paper model x0, z0, tx, tz, c0 are held
             // (only its nominal-h gamma of Eq. 16 separates them); the joint-axes model as is
  Paper,     // the paper model's whole rank-35 set (reproduces the paper)
};
// "auto", "physical" or "paper".
std::string to_string(ParameterSet f);
// The parameter set named "auto", "physical" or "paper"; throws Error otherwise.
ParameterSet parameter_set_from_string(const std::string& s);
// The set a method fits: Auto resolved (Physical for the bundle, Paper for the pose-level methods).
ParameterSet effective_fit(ParameterSet f, IdentifyMethod m);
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
  ParameterSet fit = ParameterSet::Auto;
  ErrorPrior prior;  // bundle: maximum a posteriori with this prior (empty: plain least squares)
  TrackerNoise noise;  // the datasheet: the model used when fixed, else the start and prior of the estimate
  // The bundle estimates the noise's radial and transverse components from the campaign
  // (Calibration::noise; docs/measurements.md); false: `noise` is used as given (--noise-model fixed).
  bool estimate_noise = true;
  std::string robust_loss = "none";  // "none" | "huber" | "cauchy"
  double robust_scale = 3.0;         // in units of sigma
  // Gross outliers (bundle): points whose normalised residual exceeds the chi (3 dof) quantile
  // of 1 - outlier_p after a Cauchy-robust solve are rejected and the bundle solved again.
  bool reject_outliers = true;
  double outlier_p = 1e-6;
  double triangle_tolerance_mm = 0.5;
  bool drop_bad_triangles = false;
  int max_iterations = 50;
  bool compute_covariance = true;  // false: the calibration is written with covariance null (faster)
  double step_tolerance = 1e-10;  // Gauss-Newton: stop when the scaled step is below this
  // Identifiable set: by default from the QR analysis of the problem as posed; or the names
  // given here (the rest fixed at zero).
  std::vector<std::string> identify_only;
  int threads = 0;
  DriftOptions drift;  // the tracker's drift, estimated from a drift set and removed (issue 11b)
};

// The noise model as a JSON object: {"kind", and its a/b or transverse/radial a/b}.
std::string tracker_noise_json(const TrackerNoise& n);
// One line for the terminal: "transverse 0.015 mm + 0.006 mm/m, radial ..." or "isotropic ...".
std::string describe_tracker_noise(const TrackerNoise& n);
// The tracker noise a calibration was identified with (its noise_model: the estimate, by
// default); throws Error naming `source` when the file has none or it is malformed.
TrackerNoise calibration_noise_model(const Calibration& c, const std::string& source);
// Throws Error ("<what> <field>: ...") unless every part is finite, the constants > 0, the slopes >= 0.
void validate_tracker_noise(const TrackerNoise& n, const std::string& what);

// "tracker noise: radial 14.8 um (datasheet 6.2), transverse 15.3 um (datasheet 28.1); global
// test passed (variance factor 1.00 on 780 dof)": the summary line of Calibration::noise.
std::string describe_noise_estimate(const NoiseEstimate& n);

// The outlier threshold in sigmas: sqrt of the chi-square (3 dof) quantile of 1 - p (5.54 for 1e-6).
double outlier_threshold(double p);

// Identifies from a measurement table (rows of set "identify" only are used to identify;
// rows of set "verify" only to report the verification errors; rows of set "drift" give the
// tracker's drift, removed from the others first: Calibration::drift).
Calibration identify(const Mechanism& m, const MeasurementTable& table, const IdentifyOptions& o);

}  // namespace pdcal
