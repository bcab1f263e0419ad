// The bundle adjustment of a described mechanism on Ceres (internal to cpp/calib;
// described_bundle.cpp): the reflector points seen by the tracker, x_t = R_bt x_b(e) + t_bt, with
// x_b(e) the reflector's base-frame position on the machine with errors e at the configuration's
// actuator readings (exact FK of apply_described_errors), whitened by the tracker's noise model;
// unknowns the tracker's pose (a quaternion and a translation: an SE(3) block) and the free errors;
// a Gaussian prior on the errors with a tolerance (ceres::NormalPrior).
#pragma once
#include <string>
#include <vector>

#include "pdcal/described_kinematics.hpp"
#include "pdcal/identification.hpp"

namespace pdcal {
namespace detail {

struct DescribedBundleConfig {
  int config = 0;
  Eigen::VectorXd actuators, q0;          // readings; a solution of the nominal machine there (FK's seed)
  std::vector<Eigen::Matrix3Xd> repeats;  // 3 x K tracker points; a NaN column: not observed (or rejected)
  std::vector<int> repeat_ids, lines;
};

struct DescribedBundleInput {
  const DescribedModel* nominal = nullptr;
  std::vector<DescribedBundleConfig> configs;
  Eigen::VectorXd e0;           // every error: the start, and the held errors' values
  std::vector<int> free;        // ascending indices into described_errors()
  Eigen::VectorXd prior_sigma;  // every error; 0 (or empty): no prior (the prior's mean is 0)
  // The gauge: rows G over the free block with G e = 0 held (weighted kGaugeWeight), the minimum-norm
  // choice among the solutions that a rigid motion of the base and the tracker's pose leave alike.
  Eigen::MatrixXd gauge;
  Eigen::Isometry3d base_to_tracker0 = Eigen::Isometry3d::Identity();
  TrackerNoise noise;
  std::string robust_loss = "none";  // none | cauchy
  double robust_scale = 3.0;
  int max_iterations = 50;
  int threads = 1;
  bool compute_covariance = true;
};

// The gauge rows' weight: a residual of 1e-6 mm along them counts as one sigma.
constexpr double kGaugeWeight = 1e6;

struct DescribedBundleOutput {
  Eigen::VectorXd e;
  Eigen::Isometry3d base_to_tracker = Eigen::Isometry3d::Identity();
  // [free errors, tracker tangent: the left rotation vector (rad), the translation (mm)]
  Eigen::MatrixXd joint_covariance;
  std::string covariance_failure;
  int iterations = 0;
  bool converged = false;
  std::string termination;
  double initial_cost = 0, final_cost = 0;  // 1/2 sum of squared whitened residuals (prior included)
  int n_points = 0, n_prior = 0;
  double rms_mm = 0;                          // RMS point residual (mm)
  // |whitened residual| of every point, [config][repeat](k); NaN where not observed.
  std::vector<std::vector<Eigen::VectorXd>> normalised;
};

// Solves; Error when the solve fails (not when it stops before convergence: converged says so).
DescribedBundleOutput run_described_bundle(const DescribedBundleInput& in);

}  // namespace detail
}  // namespace pdcal
