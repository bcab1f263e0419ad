#include "pdcal/errormodel.hpp"

#include <ceres/jet.h>

#include <Eigen/LU>

#include "pdcal/parallel.hpp"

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

ExactSensitivity exact_sensitivity(const Nominal& n, const ErrorVector& e, const Vec6& X, const Vec5& q,
                                   StructuralModel model) {
  constexpr int NX = 6, NJ = NX + kNumErrors;
  using Jet = ceres::Jet<double, NJ>;
  Jet Xj[6], ej[kNumErrors];
  for (int i = 0; i < 6; ++i) Xj[i] = Jet(X[i], i);
  for (int i = 0; i < kNumErrors; ++i) ej[i] = Jet(e[i], NX + i);
  const GeometryT<Jet> g = make_geometry_t<Jet>(n, ej);
  Jet F[6];
  constraint_residuals(g, Xj, q.data(), model, F);
  Mat6 FX;
  Eigen::Matrix<double, 6, kNumErrors> FW;
  for (int r = 0; r < 6; ++r) {
    FX.row(r) = F[r].v.head<NX>().transpose();
    FW.row(r) = F[r].v.tail<kNumErrors>().transpose();
  }
  ExactSensitivity s;
  s.X = X;
  s.dX = -FX.partialPivLu().solve(FW);  // implicit function theorem
  Eigen::Matrix<Jet, 3, 1> P;
  Eigen::Matrix<Jet, 3, 3> R;
  tool_pose_in_base(g, Xj, &P, &R);
  const Eigen::Matrix<Jet, 3, 1> eul = euler_xyz(R);
  Eigen::Matrix<double, 6, NJ> dh;
  for (int k = 0; k < 3; ++k) {
    s.P[k] = P[k].a;
    s.tool[k] = P[k].a;
    s.tool[3 + k] = eul[k].a;
    dh.row(k) = P[k].v.transpose();
    dh.row(3 + k) = eul[k].v.transpose();
    for (int c = 0; c < 3; ++c) s.R(k, c) = R(k, c).a;
  }
  s.dtool = dh.leftCols<NX>() * s.dX + dh.rightCols<kNumErrors>();
  // Rotation perturbation: dR = [dTheta]x R  ->  [dTheta]x = dR R^T.
  for (int j = 0; j < kNumErrors; ++j) {
    Mat3 dR;
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) {
        const auto& v = R(a, b).v;
        dR(a, b) = v.head<NX>().dot(s.dX.col(j)) + v[NX + j];
      }
    const Mat3 W = dR * s.R.transpose();
    s.dTheta.col(j) = Vec3(0.5 * (W(2, 1) - W(1, 2)), 0.5 * (W(0, 2) - W(2, 0)), 0.5 * (W(1, 0) - W(0, 1)));
  }
  return s;
}

MatrixXdR identification_jacobians(const Mechanism& m, const MatrixXdR& poses, StructuralModel model,
                                   JacobianMethod method, const std::vector<int>& columns, int threads) {
  if (poses.cols() != 5) throw Error("poses: expected 5 columns (x y z alpha beta)");
  if (method == JacobianMethod::Paper && model != StructuralModel::Paper)
    throw Error("the paper's analytic Jacobian exists for the paper structural model only; use the exact one");
  std::vector<int> cols = columns;
  if (cols.empty())
    for (int i = 0; i < kNumErrors; ++i) cols.push_back(i);
  for (int c : cols)
    if (c < 0 || c >= kNumErrors) throw Error("column index " + std::to_string(c) + " is not one of the 44 errors");
  const Nominal& n = m.nominal();
  const Geometry g = make_geometry(n, ErrorVector::Zero());
  const std::size_t N = poses.rows();
  MatrixXdR out(6 * N, cols.size());
  std::vector<KinStatus> status(N);
  parallel_for(N, threads, [&](std::size_t i) {
    IkSolution s;
    status[i] = ik_solve(g, poses.row(i).transpose(), model, &s);
    if (!status[i].ok()) return;
    Vec6 X;
    X << poses.row(i).transpose(), s.gamma;
    IdJacobian H = method == JacobianMethod::Paper
                       ? paper_identification_jacobian(g, X, s.q)
                       : IdJacobian(exact_sensitivity(n, ErrorVector::Zero(), X, s.q, model).dtool);
    for (std::size_t c = 0; c < cols.size(); ++c) out.block<6, 1>(6 * i, c) = H.col(cols[c]);
  });
  for (std::size_t i = 0; i < N; ++i)
    if (!status[i].ok()) throw Error("pose " + std::to_string(i) + ": " + status[i].message());
  return out;
}

}  // namespace pdcal
