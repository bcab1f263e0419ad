// The prior from manufacturing tolerances and what the calibration reports beside it
// (internal to cpp/calib; prior.cpp).
#pragma once
#include <vector>

#include "pdcal/identifiability.hpp"
#include "pdcal/identification.hpp"

namespace ceres {
class Problem;
}

namespace pdcal {
namespace detail {

// Two-sided 95 % normal quantile.
constexpr double kZ95 = 1.959963984540054;

// One parameter block of the bundle: the errors start..start+size-1 at data.
struct PriorBlock {
  int start, size;
  double* data;
};
// Adds (e - mean) / sigma for each free error with a tolerance; returns how many.
int add_prior_blocks(const ErrorPrior& prior, const std::vector<int>& free, const PriorBlock* blocks, int n_blocks,
                     ceres::Problem* problem);
// The free set with a prior: `free` and every non-base error with a tolerance (not those the
// physical parameter set holds).
std::vector<int> prior_free(const ErrorPrior& prior, const IdentifyOptions& o, const std::vector<int>& free);
// Per error: its tolerance, or the expected size (0.2 mm, 0.02 deg) where the prior has none.
ErrorVector tolerance_sizes(const ErrorPrior& prior);
// SVD rank of the bundle's point Jacobian [tracker pose (6), 44 errors] with each column times
// its parameter's size (the pose: the expected sizes; the errors: `sizes`).
int scaled_rank(const Eigen::MatrixXd& H, const ErrorVector& sizes);
// Eigenvectors of the covariance in units of `sizes`, best determined first.
std::vector<ErrorCombination> error_combinations(const Calibration& cal, const ErrorVector& sizes);
// Identified errors (not the base's) whose 95 % interval lies entirely beyond +-sizes.
std::vector<ToleranceFlag> tolerance_check(const Calibration& cal, const ErrorVector& sizes);

}  // namespace detail
}  // namespace pdcal
