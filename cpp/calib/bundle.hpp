// The bundle-style calibration on Ceres (internal to cpp/calib; bundle.cpp): the point-level
// Jacobian of the problem as posed and the solver's input and output.
#pragma once
#include <cmath>
#include <vector>

#include "pdcal/identification.hpp"

namespace pdcal {
namespace detail {

// The identification Jacobian of the problem as the bundle poses it, at one configuration:
// the 9 coordinates of the reflector points M1..M3 in the tracker frame
// (x_t = R_bt (P + R M_k) + t_bt, base_to_tracker = [R_bt, t_bt]) with respect to
// [rotation of base_to_tracker (left perturbation, 3), its translation (3), the 44 errors].
Eigen::Matrix<double, 9, 6 + kNumErrors> point_jacobian(const ExactSensitivity& s, const Mat3& layout,
                                                        const Eigen::Isometry3d& base_to_tracker);

// One identification configuration of the bundle.
struct BundleConfig {
  Vec5 q = Vec5::Zero();
  Vec6 X0 = Vec6::Zero();          // start of forward kinematics
  std::vector<Mat3> repeats;       // raw reflector points (tracker frame) of the used repeats; NaN column: not observed
  int config = 0;                  // the configuration's number (identify set)
  std::vector<int> repeat_ids, lines;  // per repeat: its number and file line
  // Per repeat (empty: none in the configuration): each point's own per-axis sigma (mm, tracker
  // frame; NaN column: none), added to the noise model's covariance (point_whitening).
  std::vector<Mat3> sigmas;
  Vec3 sigma(std::size_t repeat, int k) const {
    return repeat < sigmas.size() ? Vec3(sigmas[repeat].col(k)) : Vec3::Constant(std::nan(""));
  }
};

// The whitening L^-1 of a point: L L^T = the noise model's covariance at x plus diag(own^2)
// when its own sigma is given (finite), else n.whitening(x).
Mat3 point_whitening(const TrackerNoise& n, const Vec3& x, const Vec3& own);

// The bundle's problem: machine, start, free errors and the configurations.
struct BundleInput {
  const Mechanism* mechanism = nullptr;
  StructuralModel model = StructuralModel::Paper;
  Mat3 layout = Mat3::Zero();
  IdentifyOptions options;
  std::vector<BundleConfig> configs;  // identify set
  ErrorVector e0 = ErrorVector::Zero();  // start; entries not free are held at these values
  std::vector<int> free;                 // indices of the errors solved for
  Eigen::Isometry3d base_to_tracker0 = Eigen::Isometry3d::Identity();
};

// The bundle's solution and its covariance.
struct BundleOutput {
  ErrorVector e = ErrorVector::Zero();
  Eigen::Isometry3d base_to_tracker = Eigen::Isometry3d::Identity();
  Eigen::MatrixXd covariance;    // over `free`, engine units
  Eigen::Matrix<double, 6, 6> pose_covariance = Eigen::Matrix<double, 6, 6>::Zero();  // tangent (rot, trans)
  Eigen::MatrixXd joint_covariance;  // [free errors, pose tangent (left rotation, translation)]
  SolverSummary summary;
  std::string covariance_failure;  // why the covariance does not exist ("": it does; else the matrices are empty)
};

// Solves the bundle adjustment; throws Error when it fails. When its covariance does not exist,
// the covariances are empty and covariance_failure says why.
BundleOutput run_bundle(const BundleInput& in);

// Normalised residual |L^-1 (predicted - measured)| of every point of `in` at the solution
// `out`, as in.configs[j].repeats[r] column k -> [j][r][k] (NaN where not observed).
std::vector<std::vector<Vec3>> normalised_residuals(const BundleInput& in, const BundleOutput& out);

// The bundle with gross-outlier rejection (outliers.cpp): solve; when a point's normalised
// residual exceeds outlier_threshold(p), solve again with a Cauchy loss, reject the points
// beyond the threshold there, solve without a robust loss, and once more if new ones appear.
// Rejected points are removed from *in (NaN) and listed in *outliers.
BundleOutput run_bundle_rejecting(BundleInput* in, std::vector<OutlierPoint>* outliers);

}  // namespace detail
}  // namespace pdcal
