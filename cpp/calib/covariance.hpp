// Least squares with its normal-matrix inverse, and the covariance of a calibration: the
// errors' standard deviations and correlations, and the covariance propagated to each
// configuration's predicted tool pose (internal to cpp/calib).
#pragma once
#include "calib/problem.hpp"

namespace pdcal {
namespace detail {

// E|x| of a zero-mean Gaussian 3-vector with covariance C (exact integral, fixed quadrature).
double expected_norm(const Eigen::Matrix3d& C);

// Column-scaled least squares min |J x - r|; also (J^T J)^-1 through the same factorisation.
Eigen::VectorXd least_squares(const Eigen::MatrixXd& J, const Eigen::VectorXd& r, Eigen::MatrixXd* inv_normal);

// Stores r's errors, flags, covariance, standard deviations, correlations and T in cal.
// Throws Error when a value is not finite.
void store_result(const MethodResult& r, Calibration* cal);

// cal->predicted_sd: the covariance of r propagated to the predicted tool pose of every
// configuration (fin: the identified machine at all of them, with sensitivities).
void predict_sd(const Prepared& p, const MethodResult& r, const MachineEval& fin, Calibration* cal);

}  // namespace detail
}  // namespace pdcal
