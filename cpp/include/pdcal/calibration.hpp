// The calibration: the identified machine (44 errors with flags, uncertainties, structural
// model, tracker registration), its residual statistics and provenance, and its file
// (JSON, format "pdcal-calibration"). Part of the runtime library.
#pragma once
#include <array>
#include <string>
#include <vector>

#include "pdcal/mechanism.hpp"
#include "pdcal/second_stage.hpp"

namespace pdcal {

// Per-configuration errors of the tool pose against its target (base frame).
struct PoseErrors {
  std::vector<std::string> set;  // per configuration
  std::vector<int> config;
  Eigen::VectorXd position_mm;      // |dp|
  Eigen::VectorXd orientation_deg;  // the paper's |dOmega| (Euler-angle differences incl. gamma)
  Eigen::VectorXd alpha_beta_deg;   // over the commanded alpha, beta alone
};
// Mean and maximum of the pose errors over one set.
struct ErrorStats {
  double mean_position_mm = 0, max_position_mm = 0;
  double mean_orientation_deg = 0, max_orientation_deg = 0;
  double mean_alpha_beta_deg = 0, max_alpha_beta_deg = 0;
};
// The statistics of e over set "identify", "verify" or "" (all).
ErrorStats error_stats(const PoseErrors& e, const std::string& set);
// The pose error of one configuration, as the paper measures it: |dp| (mm), |dOmega| over the
// X-Y-Z Euler-angle differences (deg, wrapped to (-180, 180]) and over alpha, beta alone (deg).
// Poses are [x y z alpha beta gamma] (mm, rad). The one place this formula lives.
void tool_pose_error(const Vec6& reached, const Vec6& target, double* dp_mm, double* dom_deg, double* dab_deg);

// The tracker's drift over a campaign (calib/drift.cpp; docs/tracker-import.md): a small rigid
// motion linear in time, estimated from the repeats of the reference (home-pose) configuration.
// A point fixed to the machine is seen at x(t) = x(0) + t (w x (x(0) - centre) + u) in the
// tracker frame, t in hours.
struct DriftEstimate {
  bool estimated = false;                    // the table had a drift set (else the rest is empty)
  std::string time_basis;                    // "time_s" (time stamps) or "order" (row index as seconds)
  Vec3 rotation_rad_per_h = Vec3::Zero();    // w
  Vec3 translation_mm_per_h = Vec3::Zero();  // u: rate at the reference's centre
  Vec3 centre_mm = Vec3::Zero();             // the reference reflectors' centroid, tracker frame
  double max_displacement_mm = 0;            // of the reference over the campaign's time span
  std::vector<double> time_s;                // per reference repeat, in time order
  std::vector<double> displacement_mm;       // |centroid(t) - centroid(0)| measured
  std::vector<double> residual_mm;           // |centroid(t) - model(t)| after the fit
  double warning_mm = 0;                     // threshold of max_displacement_mm
  bool warning = false;                      // max_displacement_mm > warning_mm
};

// The tracker's noise estimated from the campaign (variance component estimation, calib/variance.cpp;
// docs/measurements.md) and the global test of the adjustment. Sigmas in mm at the campaign's
// mean distance from the tracker unless said otherwise.
struct NoiseEstimate {
  bool available = false;  // false: not the bundle (nothing below is set)
  bool estimated = false;  // the components were estimated (default); false: the model was fixed
  std::string datasheet_json;  // the given model: the start and the prior (tracker_noise_json)
  // The estimated model: s_r = radial_a + radial_b d, s_t = transverse_a + transverse_b d (d in m).
  double radial_a_mm = 0, radial_b_mm_per_m = 0, transverse_a_mm = 0, transverse_b_mm_per_m = 0;
  bool per_metre = false;  // constant and per-metre parts estimated apart (else one scale of the datasheet's shape)
  int iterations = 0;      // bundle solves of the estimation
  double min_distance_mm = 0, mean_distance_mm = 0, max_distance_mm = 0;
  double radial_mm = 0, transverse_mm = 0;                      // the model used, at the mean distance
  double datasheet_radial_mm = 0, datasheet_transverse_mm = 0;  // the datasheet's, at the mean distance
  double redundancy_radial = 0, redundancy_transverse = 0;      // sums of the redundancy numbers
  // Repeatability: the scatter of the repeats of each configuration about their mean (pooled).
  double repeat_radial_mm = 0, repeat_transverse_mm = 0;
  int repeat_dof = 0;  // degrees of freedom of the radial part (transverse: twice)
  // The global test: Omega = sum of squared whitened residuals (prior terms included) against
  // chi2(redundancy), two-sided at 5 %; variance factor Omega / redundancy.
  double omega = 0, redundancy = 0, variance_factor = 0, chi2_lower = 0, chi2_upper = 0;
  bool global_test_passed = false;
  double datasheet_variance_factor = 0;  // the same with the datasheet model (its first solve)
  bool datasheet_test_passed = false;
  bool datasheet_off = false;  // the datasheet off by more than 1.5x in a component
};

// What the solver of an identification did.
struct SolverSummary {
  std::string method;
  int iterations = 0;
  double initial_cost = 0, final_cost = 0;
  std::string termination;  // e.g. "CONVERGENCE"
  bool converged = false;
  double time_s = 0;
};

// What of the campaign was observed (identify set): rows, points, and what each method left out.
struct Observations {
  int rows = 0;                      // measurement rows of the identify set
  int rows_incomplete = 0;           // rows with at least one reflector not observed
  int points_expected = 0;           // 3 per row
  int points_observed = 0;           // reflector points given
  int configs_without_triangle = 0;  // configurations with no complete repeat
  std::vector<std::string> notes;    // one line per thing left out and why
};
// A reflector point the identification rejected as a gross outlier.
struct OutlierPoint {
  std::string set = "identify";
  int config = 0, repeat = 0, reflector = 1;  // reflector 1..3
  int line = 0;                               // line in the measurement file (0: unknown)
  double sigmas = 0;                          // normalised residual |L^-1 r| at the robust solution
};
// A linear combination of errors that the data determine (an eigenvector of the covariance in
// units of the tolerances): sigma in tolerances, its largest terms by bare name.
struct ErrorCombination {
  double sigma = 0;
  std::vector<std::pair<std::string, double>> terms;
  std::string text;  // e.g. "0.71 g1 - 0.70 b1x"
};
// An identified error whose 95 % interval lies entirely beyond its tolerance (engine units).
struct ToleranceFlag {
  int index = 0;
  double value = 0, stddev = 0, tolerance = 0;
};

// The result, also the calibration file (JSON, format "pdcal-calibration", version 1):
// all 44 errors with identified/fixed flags and standard deviations, the structural model,
// tracker_to_base as a 4x4 matrix (x_base = T x_tracker), residual statistics, the solver
// summary, and provenance (input sha256, pdcal version, options).
struct Calibration {
  StructuralModel model = StructuralModel::Paper;
  std::string method;
  ErrorVector errors = ErrorVector::Zero();  // engine units
  std::array<bool, kNumErrors> identified{};
  // Per fixed (not identified) error, where its value comes from; "" for an identified one
  // (or a file that does not say): fixed_source_names(). Not an estimate of this calibration.
  std::array<std::string, kNumErrors> fixed_source{};
  ErrorVector stddev = ErrorVector::Zero();  // engine units; 0 where fixed
  Eigen::MatrixXd covariance;                // over the identified errors, in index order
  Eigen::MatrixXd correlation;
  std::vector<int> identified_indices;
  Eigen::Isometry3d tracker_to_base = Eigen::Isometry3d::Identity();
  // Residuals on the identification set after calibration, and statistics.
  Eigen::MatrixXd point_residuals_mm;  // (n_config*3) x 3 rows: config-major, reflector M1..M3 (bundle)
  double rms_point_residual_mm = 0;
  PoseErrors before, after;            // vs targets, both sets (after: predicted by the identified model)
  SolverSummary summary;
  std::string input_sha256;
  std::string options_json;
  std::string mechanism_json;
  double registration_rms_mm = 0;  // SVD registration of measured to nominal tool positions (identify set)
  int rank = 0;                    // rank of the identification problem as posed (incl. the pose block: bundle)
  Eigen::VectorXd repeat_spread_mm;  // per configuration (order of before.set/config): max repeat spread
  int n_rejected = 0;                // repeats left out for a failed triangle check
  // The covariance propagated to each configuration's predicted tool pose (same layout as
  // before/after): sqrt(trace) of the position (mm), Euler-angle (deg) and alpha-beta (deg)
  // covariances. For Gaussian errors E|dp| ~ 0.92 of this (isotropic case).
  PoseErrors predicted_sd;
  // False when the covariance could not be computed (or was not asked for): the file then has
  // covariance null, null standard deviations for the identified errors and a warning.
  bool covariance_available = true;
  std::vector<std::string> warnings;  // what the user should know about this calibration (file key warnings)
  // Partial observations, gross outliers and the noise model (optional keys of the file).
  Observations observations;
  std::vector<OutlierPoint> outliers;
  double outlier_threshold_sigmas = 0;  // 0: no rejection (--keep-outliers or not the bundle)
  std::string noise_model_json;         // the tracker noise model used, as a JSON object
  NoiseEstimate noise;                  // the noise estimated and the global test (file key noise_estimation)
  // Issue 11b: the tracker's drift, estimated and removed before identifying (optional in the file).
  DriftEstimate drift;
  // Prior, combinations, predicted accuracy and tolerance check (file keys prior, combinations,
  // predicted_accuracy, tolerance_check; optional on reading).
  std::string prior_source;                      // tolerances file of a MAP bundle ("": none)
  ErrorVector prior_sigma = ErrorVector::Zero();  // engine units; 0 = no prior on it
  ErrorVector prior_mean = ErrorVector::Zero();
  int scaled_rank = 0;                            // rank with columns scaled by the tolerances
  std::vector<ErrorCombination> combinations;     // best determined first
  std::vector<ToleranceFlag> tolerance_check;     // what to fix mechanically
  PoseErrors predicted_mean;  // per configuration: E|dp|, E|dOmega|, E|dab| of the Gaussian prediction
  // The second compensation stage (second_stage.hpp); empty for a geometric calibration. A
  // calibration with one is written as version 2 (key "second_stage"), else as version 1.
  SecondStage second_stage;
  std::vector<std::string> identified_names() const;  // bare names ("c1x") of the identified errors
  std::vector<std::string> fixed_names() const;
};

// Where a fixed error's value comes from (Calibration::fixed_source, file key "fixed"):
//   "registration": a base-frame error x0..c0, set by the registration that defines the base
//     frame (Eq. 39; the bundle registers its identified model again): a frame convention;
//   "linear": the bundle's, taken over from its linear start (which had the tracker pose fixed
//     by the registration), because the bundle cannot tell it from the tracker pose;
//   "nominal": held at 0 (not identifiable from the data, or held by --fit physical).
const std::vector<std::string>& fixed_source_names();

// The calibration file's text (JSON, format "pdcal-calibration", version 1; version 2 with a
// second stage). The reader takes both versions.
std::string calibration_to_json(const Calibration& c);
// Parses a calibration file's text; throws Error naming `source` and the key.
Calibration calibration_from_json(const std::string& text, const std::string& source);
// read_file + calibration_from_json, with the path as the source.
Calibration read_calibration(const std::string& path);

}  // namespace pdcal
