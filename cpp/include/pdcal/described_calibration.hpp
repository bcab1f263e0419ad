// The calibration of a described mechanism (pdcal/description.hpp): its generic errors
// (pdcal/described_errors.hpp) identified from laser-tracker points, with their uncertainties,
// the tracker's pose, the noise model and the verification, in a file of its own (JSON, format
// "pdcal-described-calibration", version 1). The file records the description it was made for by
// name and the sha256 of its URDF and YAML texts; whatever applies a calibration (compensate, the
// runtime, the C API, LinuxCNC) refuses one made for another description (check_calibration_for).
// Part of the runtime library: JSON only, no Ceres.
#pragma once
#include <string>
#include <vector>

#include "pdcal/described_second_stage.hpp"
#include "pdcal/description.hpp"

namespace pdcal {

// Which description: its name (the URDF's stem) and the sha256 of its two files' texts.
struct DescriptionFingerprint {
  std::string name, urdf_sha256, yaml_sha256;
  bool operator==(const DescriptionFingerprint& o) const {
    return name == o.name && urdf_sha256 == o.urdf_sha256 && yaml_sha256 == o.yaml_sha256;
  }
};
DescriptionFingerprint description_fingerprint(const Description& d);
// "hexapod (urdf sha256 1a2b3c4d..., yaml sha256 ...)": for messages.
std::string describe_fingerprint(const DescriptionFingerprint& f);

// Pose-error statistics of one set of configurations (position |dp| mm, orientation |dOmega| deg
// over the commanded angles).
struct DescribedErrorStats {
  int n = 0;
  double mean_position_mm = 0, max_position_mm = 0, mean_orientation_deg = 0, max_orientation_deg = 0;
};

// The pose error of a reached pose against its target, both in the commanded coordinates
// (description().commanded's order, engine units): |dp| over the commanded positions (mm) and
// |dOmega| over the commanded angles (deg, each difference wrapped).
void described_pose_error(const Description& d, const Eigen::VectorXd& reached, const Eigen::VectorXd& target,
                          double* dp_mm, double* dom_deg);
// The statistics of per-configuration errors.
DescribedErrorStats described_error_stats(const std::vector<double>& dp_mm, const std::vector<double>& dom_deg);

struct DescribedCalibration {
  DescriptionFingerprint mechanism;
  std::string method = "bundle";
  std::string error_set = "full";          // the set the identification was asked for
  std::vector<std::string> error_names;    // every described_errors() name, in its order
  Eigen::VectorXd errors;                  // one per name, engine units (mm, rad); 0 where not identified
  std::vector<int> identified;             // 1 identified, 0 held (at its prior mean or 0)
  Eigen::VectorXd stddev;                  // engine units; 0 where held or not computed
  Eigen::MatrixXd covariance;              // over the identified errors in index order; empty: not computed
  Eigen::Isometry3d tracker_to_base = Eigen::Isometry3d::Identity();  // x_base = T x_tracker
  Eigen::Matrix<double, 6, 6> tracker_covariance = Eigen::Matrix<double, 6, 6>::Zero();
  // ^ of the estimate of the base-to-tracker transform: its translation (mm), then its left rotation (rad)
  std::string noise_model_json;            // the tracker noise model used (tracker_noise_json)
  double rms_point_residual_mm = 0;        // identify set, after
  int n_points = 0, n_rejected_points = 0;  // points used; rejected as outliers
  // Reached against target poses: before (the nominal machine) and after (the identified one) on
  // each set; predicted: the covariance's mean position error on the verify set (mm).
  DescribedErrorStats identify_before, identify_after, verify_before, verify_after;
  double predicted_verify_position_mm = 0;
  // The tracker's drift, estimated from the drift set (the home configuration's repeats) and removed
  // from every point before identifying (pdcal/drift.hpp); file key "drift", absent without one.
  bool drift_estimated = false;
  Vec3 drift_translation_mm_per_h = Vec3::Zero(), drift_rotation_rad_per_h = Vec3::Zero();
  double drift_max_displacement_mm = 0;
  bool drift_warning = false;
  std::string input_sha256;                // of the measurement file's rows
  std::string options_json;                // the options as a JSON object
  std::vector<std::string> warnings;
  int iterations = 0;
  bool converged = false;
  // The second compensation stage (pdcal/described_second_stage.hpp; key "second_stage", written
  // when not empty); check_calibration_for checks its actuators and coordinates.
  DescribedSecondStage second_stage;
  // The identified errors' names.
  std::vector<std::string> identified_names() const;
};

// The file's text; the reader checks every key (Error naming `source` and the key).
std::string described_calibration_to_json(const DescribedCalibration& c);
DescribedCalibration described_calibration_from_json(const std::string& text, const std::string& source);
DescribedCalibration read_described_calibration(const std::string& path);
// True when the text is a described calibration (its "format"), for commands that take either kind.
bool is_described_calibration(const std::string& text);

// Error unless `c` was made for `d` (the same name and both sha256): the message names both, the
// calibration's `source` and the description's files.
void check_calibration_for(const DescribedCalibration& c, const Description& d, const std::string& source);
// The errors of `c` over `d`'s described_errors() (engine units): c.errors, after the check above.
Eigen::VectorXd calibration_errors_for(const DescribedCalibration& c, const Description& d, const std::string& source);

}  // namespace pdcal
