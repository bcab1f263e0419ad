// Identification of a described mechanism's generic errors (pdcal/described_errors.hpp) from the
// laser tracker's reflector points (pdcal/described_measurement.hpp): a bundle adjustment on Ceres
// with the tracker's SE(3) pose and the errors identifiable from the campaign (the identifiability
// analysis of pdcal/described_identifiability.hpp on its identify configurations, over the chosen
// error set), each point whitened by the tracker's noise model (default anisotropic), repeats as
// separate observations, points not observed left out, gross outliers rejected, the noise's scale
// estimated from the residuals, an optional tolerance prior (MAP), the covariance and the predicted
// accuracy. The result is a DescribedCalibration (pdcal/described_calibration.hpp).
//
// The verification's point: the tool frame's origin with three reflectors or more (its pose fitted to
// them), else the first reflector (one reflector gives no orientation: the point is what it calibrates).
//
// The start (the "linear start"): the tracker pose registered (SVD) on the nominal machine's
// reflector positions, every error 0, then one linear least-squares step on the stacked point
// Jacobian; the bundle refines from there.
#pragma once
#include <string>
#include <vector>

#include "pdcal/described_calibration.hpp"
#include "pdcal/described_kinematics.hpp"
#include "pdcal/described_measurement.hpp"
#include "pdcal/drift.hpp"
#include "pdcal/identification.hpp"

namespace pdcal {

struct DescribedIdentifyOptions {
  std::string error_set = "full";  // "full" or one of the description's pdcal.error_sets
  TrackerNoise noise;              // the datasheet: the model used when fixed, else the start of the estimate
  // Scale the noise model by the a posteriori variance factor (its shape kept) and solve again:
  // the covariance is then the data's; false: the datasheet as given.
  bool estimate_noise = true;
  bool reject_outliers = true;
  double outlier_p = 1e-6;         // points beyond the chi (3 dof) quantile of 1 - p
  int max_iterations = 50;
  bool compute_covariance = true;
  int threads = 1;
  Eigen::VectorXd prior_sigma;     // per described_errors() (DescribedPrior); empty: none
  std::string prior_source;
  DriftOptions drift;              // the tracker's drift from the drift set (pdcal/drift.hpp), when there is one
};

// What identify_described found beside the calibration.
struct DescribedIdentifyReport {
  std::vector<std::string> redundant;  // the set's errors held (not identifiable from the data)
  std::vector<std::string> outliers;   // "identify config C repeat R reflector K (S sigmas)"
  double variance_factor = 1;          // of the datasheet model: sum of squared whitened residuals / redundancy
  double noise_scale = 1;              // the datasheet's sigmas times this are the model used
  double redundancy = 0;
  double time_s = 0;
};

// Identifies from the table's identify rows; reports the verification on its verify rows. Error on
// a configuration whose repeats disagree on the actuators, one the nominal FK cannot reach, too few
// points for the unknowns, or a failed solve.
DescribedCalibration identify_described(const DescribedModel& model, const DescribedMeasurementTable& table,
                                        const DescribedIdentifyOptions& o, DescribedIdentifyReport* report = nullptr);
// The terminal summary.
std::string described_identify_summary(const DescribedCalibration& c, const DescribedIdentifyReport& r);

}  // namespace pdcal
