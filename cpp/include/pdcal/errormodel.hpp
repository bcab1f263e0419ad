// The error model: the 6 x 44 identification Jacobian of the tool-pose error
// dX_mO3 = [dp_mO3; dOmega_mO3] (position in the base frame, X-Y-Z Euler-angle differences)
// with respect to the 44 geometric errors, at a configuration.
//  - paper_identification_jacobian: the paper's analytic model, Eqs. (4)-(30).
//  - exact_sensitivity: implicit differentiation of the six constraint equations at the
//    solved pose (Ceres Jets), for either structural model and any errors.
#pragma once
#include <memory>
#include <vector>

#include "pdcal/kinematics.hpp"

namespace pdcal {

using IdJacobian = Eigen::Matrix<double, 6, kNumErrors>;

// The paper's J_mO3 (Eq. 30) at the configuration (X, q) of the machine g. With g the
// nominal machine this is the paper's linear model; its base-orientation columns use
// Eq. (29) as printed (exact only at alpha = beta = 0).
IdJacobian paper_identification_jacobian(const Geometry& g, const Vec6& X, const Vec5& q);

// Exact derivatives at the assembled configuration of commands q on the machine with
// errors e (X: the solved pose of {O2}).
struct ExactSensitivity {
  Vec6 X;                                       // pose of {O2} in {O1}
  Vec3 P;                                       // tool position in the base frame
  Mat3 R;                                       // tool orientation in the base frame
  Vec6 tool;                                    // [P, Euler X-Y-Z of R]
  Eigen::Matrix<double, 6, kNumErrors> dX;      // d X / d e
  Eigen::Matrix<double, 6, kNumErrors> dtool;   // d tool / d e (Euler-angle differences)
  Eigen::Matrix<double, 3, kNumErrors> dTheta;  // R(e + de) = exp([dTheta de]x) R (base frame)
};
ExactSensitivity exact_sensitivity(const Nominal& n, const ErrorVector& e, const Vec6& X, const Vec5& q,
                                   StructuralModel model);

// exact_sensitivity at many configurations of one machine: the geometry and its derivatives
// with respect to the 44 errors (which do not depend on the configuration) formed once.
// Thread-safe: the call is const.
class SensitivityModel {
 public:
  SensitivityModel(const Nominal& n, const ErrorVector& e, StructuralModel model);
  ~SensitivityModel();
  SensitivityModel(SensitivityModel&&) noexcept;
  ExactSensitivity operator()(const Vec6& X, const Vec5& q) const;

 private:
  struct Impl;
  std::unique_ptr<const Impl> impl_;
};

enum class JacobianMethod { Paper, Exact };
std::string to_string(JacobianMethod m);
JacobianMethod jacobian_method_from_string(const std::string& s);

// The identification Jacobian at the nominal machine for each target pose X' (N x 5), as
// a stacked (6N x columns.size()) matrix (columns: 0-based error indices; empty = all 44).
// The configuration is the nominal inverse kinematics of X'. Multithreaded.
MatrixXdR identification_jacobians(const Mechanism& m, const MatrixXdR& poses, StructuralModel model,
                                   JacobianMethod method, const std::vector<int>& columns = {}, int threads = 0);

}  // namespace pdcal
