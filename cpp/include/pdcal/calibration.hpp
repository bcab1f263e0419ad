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

// What the solver of an identification did.
struct SolverSummary {
  std::string method;
  int iterations = 0;
  double initial_cost = 0, final_cost = 0;
  std::string termination;  // e.g. "CONVERGENCE"
  bool converged = false;
  double time_s = 0;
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
  // The second compensation stage (second_stage.hpp); empty for a geometric calibration. A
  // calibration with one is written as version 2 (key "second_stage"), else as version 1.
  SecondStage second_stage;
  std::vector<std::string> identified_names() const;  // bare names ("c1x") of the identified errors
  std::vector<std::string> fixed_names() const;
};

// The calibration file's text (JSON, format "pdcal-calibration", version 1; version 2 with a
// second stage). The reader takes both versions.
std::string calibration_to_json(const Calibration& c);
// Parses a calibration file's text; throws Error naming `source` and the key.
Calibration calibration_from_json(const std::string& text, const std::string& source);
// read_file + calibration_from_json, with the path as the source.
Calibration read_calibration(const std::string& path);

}  // namespace pdcal
