// The paper's analytic identification Jacobian (Eqs. 4-30).
#include "pdcal/errormodel.hpp"

#include <Eigen/LU>


namespace pdcal {

std::string to_string(JacobianMethod m) { return m == JacobianMethod::Paper ? "paper" : "exact"; }
JacobianMethod jacobian_method_from_string(const std::string& s) {
  if (s == "paper") return JacobianMethod::Paper;
  if (s == "exact") return JacobianMethod::Exact;
  throw Error("unknown Jacobian method '" + s + "' (expected paper or exact)");
}

IdJacobian paper_identification_jacobian(const Geometry& g, const Vec6& X, const Vec5& q) {
  const Mat3 R = rot_xyz(X[3], X[4], X[5]);
  const Vec3 p = X.head<3>();
  // J1: the five limb rows of the constraint Jacobian (Eq. 14).
  const Mat6 FX = constraint_jacobian(g, X, q.data(), StructuralModel::Paper);
  const Eigen::Matrix<double, 5, 6> J1 = FX.topRows<5>();
  // J2 (5 x 35), Eq. (14) with N1..N5.
  Eigen::Matrix<double, 5, 35> J2 = Eigen::Matrix<double, 5, 35>::Zero();
  {
    const double g1 = q[0] + g.dq[0];
    const Vec3 r = p + R * g.c[0] - g1 * g.w[0] - g.b[0];
    const Vec3 u = r.normalized();
    J2(0, err::g1) = u.dot(g.w[0]);
    J2.block<1, 3>(0, err::c1x) = -u.transpose() * R;
    J2.block<1, 3>(0, err::b1x) = u.transpose();
    J2(0, err::l1) = 1;
    J2(0, err::phi1) = g1 * u.dot(g.dw[0]);
  }
  for (int k = 0; k < 2; ++k) {
    const int i = k + 1, o = 4 * k;
    const int base = k == 0 ? err::g2 : err::g3;  // g, c(3), b(3), phi, l(4), g_sub
    const double gi = q[i] + g.dq[i], gs = q[3 + k] + g.dq[3 + k];
    const Vec3 r = p + R * g.c[i] - gi * g.w[i] - g.b[i];
    const double L = r.norm();
    const Vec3 u = r / L;
    // N2 / N4: the rail-normal plane (Eqs. 7, 12)
    J2(1 + 2 * k, base) = 1;
    J2.block<1, 3>(1 + 2 * k, base + 1) = -g.w[i].transpose() * R;
    J2.block<1, 3>(1 + 2 * k, base + 4) = g.w[i].transpose();
    J2(1 + 2 * k, base + 7) = -L * u.dot(g.dw[i]);
    // N3 / N5: the virtual prismatic joint and the sub-loop (Eqs. 9-11, 13)
    J2.block<1, 3>(2 + 2 * k, base + 1) = -u.transpose() * R;
    J2.block<1, 3>(2 + 2 * k, base + 4) = u.transpose();
    J2(2 + 2 * k, base + 7) = gi * u.dot(g.dw[i]);
    J2.block<1, 5>(2 + 2 * k, base + 8) =
        subloop_length_gradient(g.l[2 + o], g.l[3 + o], g.l[4 + o], g.l[5 + o], gs).transpose();
  }
  // The parasitic motion (Eqs. 16-18): dX = Jp dX'.
  Eigen::Matrix<double, 6, 5> Jp = Eigen::Matrix<double, 6, 5>::Zero();
  Jp.topRows<5>().setIdentity();
  Jp.row(5) = paper_gamma_gradient(X[0], X[2], X[3], X[4], g.h_nominal).transpose();
  // Eq. (20): J = Jp (J1 Jp)^-1 J2.
  const Eigen::Matrix<double, 5, 5> A = J1 * Jp;
  const Eigen::Matrix<double, 6, 35> J = Jp * A.partialPivLu().solve(J2);
  // Tool (Eqs. 21-23) and base (Eqs. 25-30).
  const Mat3 Je = euler_rate_matrix(X[3], X[4]);
  const Vec3 Rt = R * g.t;
  Vec3 P;
  Mat3 Rb;
  tool_pose_in_base(g, X.data(), &P, &Rb);
  IdJacobian H = IdJacobian::Zero();
  H.block<3, 35>(0, 0) = J.topRows<3>() - skew(Rt) * Je * J.bottomRows<3>();
  H.block<3, 3>(0, err::tx) = R;
  H.block<3, 3>(0, err::x0) = -Mat3::Identity();
  H.block<3, 3>(0, err::a0) = skew(P);
  H.block<3, 35>(3, 0) = J.bottomRows<3>();
  H.block<3, 3>(3, err::a0) = -Mat3::Identity();
  return H;
}

}  // namespace pdcal
