#include "pdcal/kinematics.hpp"

#include <Eigen/LU>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "core/parallel.hpp"

namespace pdcal {

const char* to_string(KinCode c) {
  switch (c) {
    case KinCode::Ok: return "ok";
    case KinCode::InvalidInput: return "invalid input";
    case KinCode::Unreachable: return "unreachable";
    case KinCode::SubloopOpen: return "sub-loop cannot close";
    case KinCode::ActuatorLimit: return "actuator limit";
    case KinCode::NotConverged: return "not converged";
    case KinCode::Singular: return "singular";
  }
  return "unknown";
}

std::string KinStatus::message() const {
  std::ostringstream s;
  if (limb > 0) s << "limb " << limb << ": ";
  switch (code) {
    case KinCode::Ok: s << "ok"; break;
    case KinCode::InvalidInput: s << "input is not a finite number"; break;
    case KinCode::Unreachable: s << "unreachable: the rod B1C1 (l1) cannot reach the rail (deficit " << value << " mm^2)"; break;
    case KinCode::SubloopOpen: s << "the sub-closed loop cannot close (D-E-F triangle), at length " << value << " mm"; break;
    case KinCode::ActuatorLimit: s << "actuator g" << actuator << " = " << value << " mm is outside its stroke"; break;
    case KinCode::NotConverged: s << "forward kinematics did not converge (residual " << value << ")"; break;
    case KinCode::Singular: s << "the constraint Jacobian is singular (condition " << value << ")"; break;
  }
  return s.str();
}

// ---- small formulas ------------------------------------------------------------------
Vec5 paper_gamma_gradient(double x, double z, double a, double b, double h) {
  const double sa = std::sin(a), ca = std::cos(a), sb = std::sin(b), cb = std::cos(b);
  const double N = -x * sa, D = (z - h) * cb + x * sb * ca, den = N * N + D * D;
  Vec5 dN, dD;
  dN << -sa, 0, 0, -x * ca, 0;
  dD << sb * ca, 0, cb, -x * sb * sa, -(z - h) * sb + x * cb * ca;
  return (D * dN - N * dD) / den;
}

Vec5 subloop_length_gradient(double la, double lb, double lc, double ld, double g) {
  const double s = la + ld, K = (lc * lc + ld * ld - g * g) / (lc * ld);
  const double L = subloop_length(la, lb, lc, ld, g);
  const double dKc = (lc * lc - ld * ld + g * g) / (lc * lc * ld);
  const double dKd = (ld * ld - lc * lc + g * g) / (lc * ld * ld);
  Vec5 dS;
  dS << 2 * s + lb * K, 2 * lb + s * K, s * lb * dKc, 2 * s + lb * K + s * lb * dKd, -2 * s * lb * g / (lc * ld);
  return dS / (2 * L);
}

bool subloop_angle(double lc, double ld, double g, double* angle) {
  const double c = (lc * lc + ld * ld - g * g) / (2 * lc * ld);
  if (!(c > -1 && c < 1)) return false;
  *angle = std::acos(c);
  return true;
}

bool subloop_actuator(double la, double lb, double lc, double ld, double L, double* g) {
  const double s = la + ld, K = (L * L - s * s - lb * lb) / (s * lb);
  if (!(K > -2 && K < 2)) return false;  // cos(E-D-F) = K / 2
  const double g2 = lc * lc + ld * ld - K * lc * ld;
  if (!(g2 > 0)) return false;
  *g = std::sqrt(g2);
  return true;
}

Vec6 tool_pose6(const Geometry& g, const Vec6& X) {
  Vec3 P;
  Mat3 R;
  tool_pose_in_base(g, X.data(), &P, &R);
  Vec6 out;
  out << P, euler_xyz(R);
  return out;
}

Mat6 constraint_jacobian(const Geometry& g, const Vec6& X, const double* q, StructuralModel model, Vec6* F) {
  const Vec3 p = X.head<3>();
  const Mat3 R = rot_xyz(X[3], X[4], X[5]);
  const Mat3 Je = euler_rate_matrix(X[3], X[4]);
  Mat6 J;
  Vec6 f;
  Vec3 C[3], B[3], Rc[3];
  for (int i = 0; i < 3; ++i) {
    Rc[i] = R * g.c[i];
    C[i] = p + Rc[i];
    B[i] = (q[i] + g.dq[i]) * g.w[i] + g.b[i];
  }
  auto row = [&](int r, const Vec3& dir, const Vec3& rc) {
    J.block<1, 3>(r, 0) = dir.transpose();
    J.block<1, 3>(r, 3) = rc.cross(dir).transpose() * Je;
  };
  // limb 1: |C1 - B1| = l1
  Vec3 r1 = C[0] - B[0];
  const double n1 = r1.norm();
  row(0, r1 / n1, Rc[0]);
  f[0] = n1 - g.l[1];
  // limbs 2 and 3: the rail-normal plane and the virtual prismatic length
  for (int k = 0; k < 2; ++k) {
    const int i = k + 1;
    row(1 + 2 * k, g.w[i], Rc[i]);
    f[1 + 2 * k] = g.w[i].dot(C[i] - g.b[i]) - (q[i] + g.dq[i]);
    Vec3 r = C[i] - B[i];
    const double nr = r.norm();
    row(2 + 2 * k, r / nr, Rc[i]);
    const int o = 4 * k;
    f[2 + 2 * k] = nr - subloop_length(g.l[2 + o], g.l[3 + o], g.l[4 + o], g.l[5 + o], q[3 + k] + g.dq[3 + k]);
  }
  if (model == StructuralModel::Paper) {
    Vec5 dg = paper_gamma_gradient(X[0], X[2], X[3], X[4], g.h_nominal);
    J.block<1, 5>(5, 0) = -dg.transpose();
    J(5, 5) = 1;
    f[5] = X[5] - paper_gamma(X[0], X[2], X[3], X[4], g.h_nominal);
  } else {
    const Vec3 a = R.col(1), m = r1.cross(g.w[0]), wa = g.w[0].cross(a);
    J.block<1, 3>(5, 0) = wa.transpose() / g.l[1];
    J.block<1, 3>(5, 3) = (a.cross(m) + Rc[0].cross(wa)).transpose() * Je / g.l[1];
    f[5] = a.dot(m) / g.l[1];
  }
  if (F) *F = f;
  return J;
}

// ---- inverse kinematics --------------------------------------------------------------
namespace {

bool finite(const double* v, int n) {
  for (int i = 0; i < n; ++i)
    if (!std::isfinite(v[i])) return false;
  return true;
}

KinStatus check_limits(const Vec5& q, const std::array<double, 5>* lo, const std::array<double, 5>* hi) {
  KinStatus st;
  if (!lo || !hi) return st;
  for (int i = 0; i < 5; ++i)
    if (q[i] < (*lo)[i] || q[i] > (*hi)[i]) {
      st.code = KinCode::ActuatorLimit;
      st.actuator = i + 1;
      st.limb = i == 0 ? 1 : (i == 1 || i == 3) ? 2 : 3;
      st.value = q[i];
      return st;
    }
  return st;
}

// gamma of the joint-axes model: (R e_y) . ((C1 - b1) x w1) = 0 (independent of g1).
bool joint_axes_gamma(const Geometry& g, const Vec5& X, double* gamma) {
  double gm = paper_gamma(X[0], X[2], X[3], X[4], g.h_nominal);
  const Vec3 p = X.head<3>();
  for (int it = 0; it < 30; ++it) {
    const Mat3 R = rot_xyz(X[3], X[4], gm);
    const Vec3 m = (p + R * g.c[0] - g.b[0]).cross(g.w[0]);
    const double s = R.col(1).dot(m);
    const double ds = -R.col(0).dot(m) + R.col(1).dot((R * Vec3::UnitZ().cross(g.c[0])).cross(g.w[0]));
    if (!(std::fabs(ds) > 1e-300)) return false;
    const double step = s / ds;
    gm -= step;
    if (std::fabs(step) < 1e-15) {
      *gamma = gm;
      return std::isfinite(gm);
    }
  }
  return false;
}

}  // namespace

KinStatus ik_solve(const Geometry& g, const Vec5& pose, StructuralModel model, IkSolution* out,
                   const std::array<double, 5>* lo, const std::array<double, 5>* hi) noexcept {
  KinStatus st;
  if (!finite(pose.data(), 5)) {
    st.code = KinCode::InvalidInput;
    return st;
  }
  double gamma;
  if (model == StructuralModel::Paper) {
    gamma = paper_gamma(pose[0], pose[2], pose[3], pose[4], g.h_nominal);
  } else if (!joint_axes_gamma(g, pose, &gamma)) {
    st.code = KinCode::NotConverged;
    st.limb = 1;
    return st;
  }
  const Vec3 p = pose.head<3>();
  const Mat3 R = rot_xyz(pose[3], pose[4], gamma);
  Vec5 qa;
  // limb 1 (PUU): the slider nearer O1 than C1.
  const Vec3 v = p + R * g.c[0] - g.b[0];
  const double wv = g.w[0].dot(v), disc = wv * wv - v.squaredNorm() + g.l[1] * g.l[1];
  if (!(disc >= 0)) {
    st.code = KinCode::Unreachable;
    st.limb = 1;
    st.value = -disc;
    return st;
  }
  qa[0] = wv - std::sqrt(disc);
  // limbs 2 and 3 (PRPS equivalent, then the sub-loop).
  for (int k = 0; k < 2; ++k) {
    const int i = k + 1, o = 4 * k;
    const Vec3 C = p + R * g.c[i];
    qa[i] = g.w[i].dot(C - g.b[i]);
    const double L = (C - qa[i] * g.w[i] - g.b[i]).norm();
    if (!subloop_actuator(g.l[2 + o], g.l[3 + o], g.l[4 + o], g.l[5 + o], L, &qa[3 + k])) {
      st.code = KinCode::SubloopOpen;
      st.limb = i + 1;
      st.value = L;
      return st;
    }
  }
  for (int i = 0; i < 5; ++i) out->q[i] = qa[i] - g.dq[i];
  out->gamma = gamma;
  return check_limits(out->q, lo, hi);
}

// ---- the Kinematics object -------------------------------------------------------------
Kinematics::Kinematics(const Mechanism& m, const ErrorVector& e, const KinematicsOptions& o)
    : m_(m), e_(e), o_(o), g_(make_geometry(m.nominal(), e)) {
  for (int i = 0; i < kNumErrors; ++i)
    if (!std::isfinite(e[i])) throw Error("geometric error " + error_key(i) + " is not a finite number");
}

Vec6 Kinematics::start_pose() const {
  Vec5 h = m_.home();
  Vec6 X;
  X << h, paper_gamma(h[0], h[2], h[3], h[4], g_.h_nominal);
  return X;
}

IkSolution Kinematics::ik(const Vec5& pose, const std::string& what) const {
  IkSolution s;
  const auto& n = m_.nominal();
  KinStatus st = ik_solve(g_, pose, o_.model, &s, o_.check_limits ? &n.q_lo : nullptr, o_.check_limits ? &n.q_hi : nullptr);
  if (!st.ok()) throw Error(what + ": " + st.message());
  return s;
}

KinStatus Kinematics::fk_solve(const Vec5& q, const Vec6* start, FkResult* out) const noexcept {
  KinStatus st;
  if (!finite(q.data(), 5) || (start && !finite(start->data(), 6))) {
    st.code = KinCode::InvalidInput;
    return st;
  }
  const auto& n = m_.nominal();
  if (o_.check_limits) {
    st = check_limits(q, &n.q_lo, &n.q_hi);
    if (!st.ok()) return st;
  }
  for (int k = 0; k < 2; ++k) {
    double ang;
    const double gk = q[3 + k] + g_.dq[3 + k];
    if (!subloop_angle(g_.l[4 + 4 * k], g_.l[5 + 4 * k], gk, &ang)) {
      st.code = KinCode::SubloopOpen;
      st.limb = k + 2;
      st.value = gk;
      return st;
    }
  }
  Vec6 X = start ? *start : start_pose();
  Vec6 F;
  Mat6 J = constraint_jacobian(g_, X, q.data(), o_.model, &F);
  double r = F.cwiseAbs().maxCoeff();
  int it = 0;
  for (; it < o_.max_iterations && !(r < o_.tolerance); ++it) {
    Eigen::PartialPivLU<Mat6> lu(J);
    Vec6 dx = lu.solve(-F);
    // Singularity from the pivots (cheap; rcond() would cost more than the solve).
    const auto piv = lu.matrixLU().diagonal().cwiseAbs();
    const double pmin = piv.minCoeff(), pmax = piv.maxCoeff();
    if (!finite(dx.data(), 6) || !(pmin > 1e-13 * pmax)) {
      st.code = KinCode::Singular;
      st.value = pmax / std::max(pmin, 1e-300);
      return st;
    }
    // Damped step: halve while the residual grows (far starts).
    double t = 1.0;
    Vec6 Xn, Fn;
    Mat6 Jn;
    double rn = 0;
    for (int h = 0; h < 12; ++h) {
      Xn = X + t * dx;
      Jn = constraint_jacobian(g_, Xn, q.data(), o_.model, &Fn);
      rn = Fn.cwiseAbs().maxCoeff();
      if (std::isfinite(rn) && (rn < r || rn < o_.tolerance)) break;
      t *= 0.5;
    }
    if (!std::isfinite(rn)) break;
    X = Xn;
    J = Jn;
    F = Fn;
    r = rn;
  }
  if (!(r < o_.tolerance)) {
    st.code = KinCode::NotConverged;
    st.value = r;
    return st;
  }
  // The assembly mode of the paper: C1 beyond B1 along the rail, C2/C3 above B2/B3.
  const Mat3 R = rot_xyz(X[3], X[4], X[5]);
  const Vec3 p = X.head<3>();
  bool mode_ok = g_.w[0].dot(p + R * g_.c[0] - (q[0] + g_.dq[0]) * g_.w[0] - g_.b[0]) > 0;
  for (int i = 1; i < 3; ++i) mode_ok = mode_ok && (p + R * g_.c[i] - (q[i] + g_.dq[i]) * g_.w[i] - g_.b[i])[2] > 0;
  if (!mode_ok) {
    st.code = KinCode::NotConverged;
    st.value = r;
    return st;
  }
  out->X = X;
  out->iterations = it;
  out->residual = r;
  return st;
}

Kinematics::FkResult Kinematics::fk(const Vec5& q, const Vec6* start, const std::string& what) const {
  FkResult res;
  KinStatus st = fk_solve(q, start, &res);
  if (!st.ok()) throw Error(what + ": " + st.message());
  return res;
}

namespace {
// Runs f(i, &status) over rows; throws for the lowest failing row.
template <class F>
void batch(std::size_t n, int threads, const char* what, F&& f) {
  std::vector<KinStatus> status(n);
  parallel_for(n, threads, [&](std::size_t i) { status[i] = f(i); });
  for (std::size_t i = 0; i < n; ++i)
    if (!status[i].ok()) throw Error(std::string(what) + " " + std::to_string(i) + ": " + status[i].message());
}
void need_cols(const MatrixXdR& a, int cols, const char* name) {
  if (a.cols() != cols)
    throw Error(std::string(name) + ": expected " + std::to_string(cols) + " columns, got " + std::to_string(a.cols()));
}
}  // namespace

MatrixXdR Kinematics::ik_batch(const MatrixXdR& poses) const {
  need_cols(poses, 5, "poses");
  MatrixXdR out(poses.rows(), 6);
  const auto& n = m_.nominal();
  const auto* lo = o_.check_limits ? &n.q_lo : nullptr;
  const auto* hi = o_.check_limits ? &n.q_hi : nullptr;
  batch(poses.rows(), o_.threads, "pose", [&](std::size_t i) {
    IkSolution s;
    KinStatus st = ik_solve(g_, poses.row(i).transpose(), o_.model, &s, lo, hi);
    out(i, 0) = s.gamma;
    out.block<1, 5>(i, 1) = s.q.transpose();
    return st;
  });
  return out;
}

MatrixXdR Kinematics::fk_batch(const MatrixXdR& q, const MatrixXdR* starts) const {
  need_cols(q, 5, "actuators");
  if (starts) {
    need_cols(*starts, 6, "starts");
    if (starts->rows() != q.rows()) throw Error("starts: expected one row per actuator row");
  }
  MatrixXdR out(q.rows(), 6);
  batch(q.rows(), o_.threads, "configuration", [&](std::size_t i) {
    FkResult r;
    Vec6 s;
    if (starts) s = starts->row(i).transpose();
    KinStatus st = fk_solve(q.row(i).transpose(), starts ? &s : nullptr, &r);
    out.row(i) = r.X.transpose();
    return st;
  });
  return out;
}

MatrixXdR Kinematics::tool_pose_batch(const MatrixXdR& X) const {
  need_cols(X, 6, "poses");
  MatrixXdR out(X.rows(), 6);
  for (Eigen::Index i = 0; i < X.rows(); ++i) {
    if (!finite(X.row(i).data(), 6)) throw Error("pose " + std::to_string(i) + ": input is not a finite number");
    out.row(i) = tool_pose6(g_, X.row(i).transpose()).transpose();
  }
  return out;
}

// ---- the workspace --------------------------------------------------------------------
MatrixXdR workspace_grid(const Mechanism& m) {
  const auto& G = m.nominal().grid;
  long long n = 1;
  for (const auto& a : G) n *= a.count;
  MatrixXdR out(n, 5);
  long long r = 0;
  for (int i0 = 0; i0 < G[0].count; ++i0)
    for (int i1 = 0; i1 < G[1].count; ++i1)
      for (int i2 = 0; i2 < G[2].count; ++i2)
        for (int i3 = 0; i3 < G[3].count; ++i3)
          for (int i4 = 0; i4 < G[4].count; ++i4, ++r)
            out.row(r) << G[0].value(i0), G[1].value(i1), G[2].value(i2), G[3].value(i3), G[4].value(i4);
  return out;
}

namespace {

// One grid configuration's row of the workspace table (gamma, commands, sub-loop angles,
// condition number of the constraint Jacobian, status code) and its status.
template <class Row>
KinStatus check_configuration(const Nominal& n, const Geometry& g, StructuralModel model, const Vec5& pose, Row row) {
  IkSolution s;
  KinStatus st = ik_solve(g, pose, model, &s, nullptr, nullptr);
  row.template head<5>() = pose.transpose();
  if (st.code == KinCode::Ok || st.code == KinCode::ActuatorLimit) {
    row[5] = s.gamma;
    row.template segment<5>(6) = s.q.transpose();
    subloop_angle(n.l[4], n.l[5], s.q[3], &row[11]);
    subloop_angle(n.l[8], n.l[9], s.q[4], &row[12]);
    Vec6 X;
    X << pose, s.gamma;
    Eigen::JacobiSVD<Mat6> svd(constraint_jacobian(g, X, s.q.data(), model));
    row[13] = svd.singularValues()[0] / svd.singularValues()[5];
    st = check_limits(s.q, &n.q_lo, &n.q_hi);
    if (st.ok() && !(row[13] < 1e12)) {
      st.code = KinCode::Singular;
      st.value = row[13];
    }
  }
  row[14] = static_cast<double>(st.code);
  return st;
}

// Ranges over the reachable configurations, counts and the first failure.
WorkspaceSummary summarise_workspace(const MatrixXdR& table, const std::vector<KinStatus>& status) {
  const std::size_t N = status.size();
  WorkspaceSummary S;
  S.n = N;
  const double inf = std::numeric_limits<double>::infinity();
  S.q_min.fill(inf);
  S.q_max.fill(-inf);
  S.subloop_angle_min.fill(inf);
  S.subloop_angle_max.fill(-inf);
  S.gamma_min = S.cond_min = inf;
  S.gamma_max = S.cond_max = -inf;
  std::vector<double> conds;
  conds.reserve(N);
  for (std::size_t i = 0; i < N; ++i) {
    const auto row = table.row(i);
    const KinCode c = status[i].code;
    if (c == KinCode::Ok || c == KinCode::ActuatorLimit || c == KinCode::Singular) {
      ++S.reachable;
      for (int k = 0; k < 5; ++k) {
        S.q_min[k] = std::min(S.q_min[k], row[6 + k]);
        S.q_max[k] = std::max(S.q_max[k], row[6 + k]);
      }
      for (int k = 0; k < 2; ++k) {
        S.subloop_angle_min[k] = std::min(S.subloop_angle_min[k], row[11 + k]);
        S.subloop_angle_max[k] = std::max(S.subloop_angle_max[k], row[11 + k]);
      }
      S.gamma_min = std::min(S.gamma_min, row[5]);
      S.gamma_max = std::max(S.gamma_max, row[5]);
      S.cond_min = std::min(S.cond_min, row[13]);
      S.cond_max = std::max(S.cond_max, row[13]);
      conds.push_back(row[13]);
    }
    if (c == KinCode::Ok) {
      ++S.within_limits;
    } else {
      ++S.failed;
      if (S.first_failure.empty()) S.first_failure = "configuration " + std::to_string(i) + ": " + status[i].message();
    }
  }
  if (!conds.empty()) {
    std::nth_element(conds.begin(), conds.begin() + conds.size() / 2, conds.end());
    S.cond_median = conds[conds.size() / 2];
  }
  return S;
}

}  // namespace

WorkspaceCheck check_workspace(const Mechanism& m, StructuralModel model, int threads,
                               const std::function<void(double)>& progress) {
  const MatrixXdR grid = workspace_grid(m);
  const auto& n = m.nominal();
  const Geometry g = make_geometry(n, ErrorVector::Zero());
  const std::size_t N = grid.rows();
  WorkspaceCheck wc;
  wc.table.setZero(N, 15);
  std::vector<KinStatus> status(N);
  const std::size_t block = 16384;
  for (std::size_t b0 = 0; b0 < N; b0 += block) {
    const std::size_t b1 = std::min(N, b0 + block);
    parallel_for(b1 - b0, threads, [&](std::size_t k) {
      const std::size_t i = b0 + k;
      status[i] = check_configuration(n, g, model, grid.row(i).transpose(), wc.table.row(i));
    });
    if (progress) progress(double(b1) / N);
  }
  wc.summary = summarise_workspace(wc.table, status);
  return wc;
}

}  // namespace pdcal
