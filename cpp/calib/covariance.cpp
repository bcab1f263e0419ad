// Least squares and the covariance of a calibration (calib/covariance.hpp).
#include "calib/covariance.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>

#include "core/decompositions.hpp"

namespace pdcal {
namespace detail {

Eigen::VectorXd least_squares(const Eigen::MatrixXd& J, const Eigen::VectorXd& r, Eigen::MatrixXd* inv_normal) {
  Eigen::VectorXd scale = J.colwise().norm().transpose();
  for (Eigen::Index i = 0; i < scale.size(); ++i)
    if (!(scale[i] > 0)) scale[i] = 1;
  const Eigen::MatrixXd Js = J * scale.cwiseInverse().asDiagonal();
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(Js);
  Eigen::VectorXd x = qr.solve(r).cwiseQuotient(scale);
  if (inv_normal) {
    const Eigen::MatrixXd Rm = qr.matrixR().topLeftCorner(J.cols(), J.cols()).triangularView<Eigen::Upper>();
    Eigen::MatrixXd Rinv = Rm.triangularView<Eigen::Upper>().solve(Eigen::MatrixXd::Identity(J.cols(), J.cols()));
    Eigen::MatrixXd C = Rinv * Rinv.transpose();  // (Js^T Js)^-1 in the permuted order
    Eigen::MatrixXd Cp = qr.colsPermutation() * C * qr.colsPermutation().transpose();
    *inv_normal = scale.cwiseInverse().asDiagonal() * Cp * scale.cwiseInverse().asDiagonal();
  }
  return x;
}

namespace {
// Where each fixed error's value comes from (pdcal/calibration.hpp, fixed_source_names).
void store_fixed_sources(const MethodResult& r, Calibration* cal) {
  for (int i = 0; i < kNumErrors; ++i) {
    if (cal->identified[i]) continue;
    const bool base = i >= err::x0 && i <= err::c0;
    const bool from_linear = std::binary_search(r.linear_free.begin(), r.linear_free.end(), i);
    cal->fixed_source[i] = base ? "registration" : from_linear ? "linear" : "nominal";
  }
}
}  // namespace

void store_result(const MethodResult& r, Calibration* cal) {
  const Eigen::MatrixXd& cov = r.cov;
  cal->errors = r.e;
  cal->identified_indices = r.free;
  for (int i : r.free) cal->identified[i] = true;
  store_fixed_sources(r, cal);
  cal->tracker_to_base = r.T;
  cal->scaled_rank = r.scaled_rank;
  if (!cal->errors.allFinite() || !r.T.matrix().allFinite())
    throw Error("identification produced non-finite values (ill-posed data)");
  const Eigen::Index nf = static_cast<Eigen::Index>(r.free.size());
  if (cov.rows() != nf || cov.cols() != nf || !cov.allFinite()) {  // no covariance: the errors stand, their sigmas do not
    cal->covariance_available = false;
    cal->covariance.resize(0, 0);
    cal->correlation.resize(0, 0);
    for (int i : r.free) cal->stddev[i] = std::nan("");
    cal->warnings.push_back((r.covariance_failure.empty() ? std::string("the covariance of the identified errors is not finite")
                                                          : r.covariance_failure) +
                            ": covariance null, no standard deviations and no predicted accuracy");
    return;
  }
  cal->covariance = cov;
  cal->correlation = cov;
  for (std::size_t a = 0; a < r.free.size(); ++a) {
    const Eigen::Index ia = static_cast<Eigen::Index>(a);
    cal->stddev[r.free[a]] = std::sqrt(std::max(0.0, cov(ia, ia)));
  }
  for (Eigen::Index a = 0; a < cov.rows(); ++a)
    for (Eigen::Index b = 0; b < cov.cols(); ++b) {
      const double d = std::sqrt(std::max(0.0, cov(a, a) * cov(b, b)));
      cal->correlation(a, b) = d > 0 ? cov(a, b) / d : 0.0;
    }
}

double expected_norm(const Eigen::Matrix3d& C) {
  // E|x| = 1/(2 sqrt(pi)) int_0^inf (1 - prod_i (1 + 2 l_i t)^-1/2) t^-3/2 dt, with t = exp(s)/l_max
  // by the trapezoid rule in s (the integrand decays like exp(-|s|/2) at both ends).
  const Eigen::Vector3d l = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(C).eigenvalues().cwiseMax(0.0);
  const double lmax = l.maxCoeff();
  if (!(lmax > 0)) return 0.0;
  const double h = 0.05;
  double sum = 0;
  for (double s = -60; s <= 40; s += h) {
    const double t = std::exp(s) / lmax;
    double prod = 1;
    for (int i = 0; i < 3; ++i) prod /= std::sqrt(1 + 2 * l[i] * t);
    sum += (1 - prod) / std::sqrt(t);  // t^-3/2 dt = t^-1/2 ds
  }
  return sum * h / (2 * std::sqrt(M_PI));
}

namespace {

// One configuration's prediction from its position and rotation covariances (mm^2, rad^2):
// sqrt(trace) into predicted_sd, the expected norm into predicted_mean.
void store_prediction(const Eigen::Matrix3d& Cp, const Eigen::Matrix3d& Cr, Eigen::Index k, Calibration* cal) {
  Eigen::Matrix3d Cab = Eigen::Matrix3d::Zero();
  Cab.topLeftCorner<2, 2>() = Cr.topLeftCorner<2, 2>();
  PoseErrors& sd = cal->predicted_sd;
  sd.position_mm[k] = std::sqrt(std::max(0.0, Cp.trace()));
  sd.orientation_deg[k] = std::sqrt(std::max(0.0, Cr.trace())) / kDeg;
  sd.alpha_beta_deg[k] = std::sqrt(std::max(0.0, Cab.trace())) / kDeg;
  PoseErrors& mean = cal->predicted_mean;
  mean.position_mm[k] = expected_norm(Cp);
  mean.orientation_deg[k] = expected_norm(Cr) / kDeg;
  mean.alpha_beta_deg[k] = expected_norm(Cab) / kDeg;
}

// Pose-level methods: the base frame is fixed by the registration; the prediction's
// covariance in it, Euler-angle rows.
void predict_sd_pose_level(const MethodResult& r, const ExactSensitivity& s, Eigen::Index k, Calibration* cal) {
  const Eigen::Index nfree = static_cast<Eigen::Index>(r.free.size());
  Eigen::MatrixXd Jp(6, nfree);
  for (Eigen::Index c = 0; c < nfree; ++c) Jp.col(c) = s.dtool.col(r.free[static_cast<std::size_t>(c)]);
  const Eigen::MatrixXd C = Jp * r.cov * Jp.transpose();
  store_prediction(C.topLeftCorner<3, 3>(), C.bottomRightCorner<3, 3>(), k, cal);
}

// Bundle: the tool pose predicted in the tracker frame (the physical frame), with the joint
// covariance of the errors and the tracker pose. Ceres' quaternion tangent delta is half the
// rotation vector (Plus = [cos|d|, sin|d| d/|d|] * q), hence the factors 2.
void predict_sd_bundle(const Mechanism& m, const MethodResult& r, const ExactSensitivity& s, const Vec6& X,
                       Eigen::Index k, Calibration* cal) {
  const Eigen::Index nfree = static_cast<Eigen::Index>(r.free.size());
  const Eigen::Isometry3d& T = r.T;
  const Mat3 Rbt = T.inverse().linear();
  const Vec3 y = T.inverse() * model_pose(m, r.e, X).P;
  Eigen::MatrixXd Gp = Eigen::MatrixXd::Zero(3, nfree + 6), Gr = Eigen::MatrixXd::Zero(3, nfree + 6);
  for (Eigen::Index c = 0; c < nfree; ++c) {
    const int ei = r.free[static_cast<std::size_t>(c)];
    Gp.col(c) = Rbt * s.dtool.col(ei).head<3>();
    Gr.col(c) = Rbt * s.dTheta.col(ei);
  }
  Gp.block<3, 3>(0, nfree) = -2.0 * skew<double>(Vec3(y - r.t_old));
  Gp.block<3, 3>(0, nfree + 3) = Mat3::Identity();
  Gr.block<3, 3>(0, nfree) = 2.0 * Mat3::Identity();
  const Eigen::Matrix3d Cp = Gp * r.joint_cov * Gp.transpose();
  const Eigen::Matrix3d Cr = T.linear() * (Gr * r.joint_cov * Gr.transpose()) * T.linear().transpose();
  store_prediction(Cp, Cr, k, cal);
}

}  // namespace

void predict_sd(const Prepared& p, const MethodResult& r, const MachineEval& fin, Calibration* cal) {
  if (!cal->covariance_available) return;  // no prediction without a covariance
  cal->predicted_sd = make_pose_errors(p);
  cal->predicted_mean = make_pose_errors(p);
  for (std::size_t i = 0; i < p.cm.size(); ++i) {
    const Eigen::Index k = static_cast<Eigen::Index>(i);
    if (r.joint_cov.size() == 0)
      predict_sd_pose_level(r, fin.s[i], k, cal);
    else
      predict_sd_bundle(*p.mechanism, r, fin.s[i], fin.X[i], k, cal);
  }
}

}  // namespace detail
}  // namespace pdcal
