// Least squares and the covariance of a calibration (calib/covariance.hpp).
#include "calib/covariance.hpp"

#include <Eigen/QR>
#include <algorithm>
#include <cmath>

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

void store_result(const MethodResult& r, Calibration* cal) {
  const Eigen::MatrixXd& cov = r.cov;
  cal->errors = r.e;
  cal->identified_indices = r.free;
  for (int i : r.free) cal->identified[i] = true;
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
  cal->tracker_to_base = r.T;
  if (!cal->errors.allFinite() || !cal->covariance.allFinite() || !r.T.matrix().allFinite())
    throw Error("identification produced non-finite values (ill-posed data)");
}

namespace {

// Pose-level methods: the base frame is fixed by the registration; the prediction's
// covariance in it, Euler-angle rows.
void predict_sd_pose_level(const MethodResult& r, const ExactSensitivity& s, Eigen::Index k, PoseErrors* sd) {
  const Eigen::Index nfree = static_cast<Eigen::Index>(r.free.size());
  Eigen::MatrixXd Jp(6, nfree);
  for (Eigen::Index c = 0; c < nfree; ++c) Jp.col(c) = s.dtool.col(r.free[static_cast<std::size_t>(c)]);
  const Eigen::MatrixXd C = Jp * r.cov * Jp.transpose();
  sd->position_mm[k] = std::sqrt(std::max(0.0, C.topLeftCorner<3, 3>().trace()));
  sd->orientation_deg[k] = std::sqrt(std::max(0.0, C.bottomRightCorner<3, 3>().trace())) / kDeg;
  sd->alpha_beta_deg[k] = std::sqrt(std::max(0.0, C(3, 3) + C(4, 4))) / kDeg;
}

// Bundle: the tool pose predicted in the tracker frame (the physical frame), with the joint
// covariance of the errors and the tracker pose. Ceres' quaternion tangent delta is half the
// rotation vector (Plus = [cos|d|, sin|d| d/|d|] * q), hence the factors 2.
void predict_sd_bundle(const Mechanism& m, const MethodResult& r, const ExactSensitivity& s, const Vec6& X,
                       Eigen::Index k, PoseErrors* sd) {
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
  sd->position_mm[k] = std::sqrt(std::max(0.0, Cp.trace()));
  sd->orientation_deg[k] = std::sqrt(std::max(0.0, Cr.trace())) / kDeg;
  sd->alpha_beta_deg[k] = std::sqrt(std::max(0.0, Cr(0, 0) + Cr(1, 1))) / kDeg;
}

}  // namespace

void predict_sd(const Prepared& p, const MethodResult& r, const MachineEval& fin, Calibration* cal) {
  cal->predicted_sd = make_pose_errors(p);
  for (std::size_t i = 0; i < p.cm.size(); ++i) {
    const Eigen::Index k = static_cast<Eigen::Index>(i);
    if (r.joint_cov.size() == 0)
      predict_sd_pose_level(r, fin.s[i], k, &cal->predicted_sd);
    else
      predict_sd_bundle(*p.mechanism, r, fin.s[i], fin.X[i], k, &cal->predicted_sd);
  }
}

}  // namespace detail
}  // namespace pdcal
