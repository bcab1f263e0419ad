// Exact kinematics of the PUU-2PR(RPRR)S mechanism with all 44 geometric errors:
// the sub-closed loop (Eq. 9), inverse kinematics (closed form), the six constraint
// equations and their analytic Jacobian, forward kinematics (Newton), the tool pose in
// the base frame, and the workspace check.
//
// Pose X = [x y z alpha beta gamma] of {O2} in the model frame {O1} (mm, rad);
// X' = [x y z alpha beta] are the commanded coordinates, gamma the parasitic rotation.
#pragma once
#include <functional>
#include <string>
#include <vector>

#include "pdcal/mechanism.hpp"
#include "pdcal/rotation.hpp"

namespace pdcal {

// ---- status codes: the no-exception path (controllers) ------------------------------
enum class KinCode : int {
  Ok = 0,
  InvalidInput = 1,   // NaN or infinite input
  Unreachable = 2,    // limb cannot reach (the PUU sphere does not meet the rail)
  SubloopOpen = 3,    // the D-E-F / B-C-D triangles cannot close
  ActuatorLimit = 4,  // a command is outside its stroke
  NotConverged = 5,   // Newton did not converge
  Singular = 6,       // the constraint Jacobian is singular
};
struct KinStatus {
  KinCode code = KinCode::Ok;
  int limb = 0;      // 1..3 where it applies
  int actuator = 0;  // 1..5 where it applies
  double value = 0;  // the offending value (mm), residual, or condition number
  bool ok() const { return code == KinCode::Ok; }
  std::string message() const;  // "limb 2: sub-loop cannot close (...)"
};
const char* to_string(KinCode c);

// ---- small formulas in one place ------------------------------------------------------
// The paper's structural constraint (Eq. 16): gamma from x, z, alpha, beta and h.
template <class T>
T paper_gamma(const T& x, const T& z, const T& a, const T& b, double h) {
  using std::atan2;
  using std::cos;
  using std::sin;
  return atan2(-x * sin(a), (z - T(h)) * cos(b) + x * sin(b) * cos(a));
}
// Its gradient with respect to [x y z alpha beta] (Delta_gamma of Eq. 17).
Vec5 paper_gamma_gradient(double x, double z, double a, double b, double h);

// Eq. (9): the virtual prismatic length L22 = |B2C2| from the sub-loop actuator length g
// (la = l2, lb = l3, lc = l4, ld = l5 for limb 2; l6..l9 for limb 3).
template <class T>
T subloop_length(const T& la, const T& lb, const T& lc, const T& ld, const T& g) {
  using std::sqrt;
  T s = la + ld;
  return sqrt(s * s + lb * lb + s * lb * (lc * lc + ld * ld - g * g) / (lc * ld));
}
// Gradient of Eq. (9) with respect to [la lb lc ld g] (dL22 of Eq. 10).
Vec5 subloop_length_gradient(double la, double lb, double lc, double ld, double g);
// The sub-loop angle E-D-F (rad) of an actuator length; NaN-free: returns false when the
// D-E-F triangle cannot close.
bool subloop_angle(double lc, double ld, double g, double* angle);
// The inverse of Eq. (9): the actuator length that gives L, with range checks.
bool subloop_actuator(double la, double lb, double lc, double ld, double L, double* g);

// ---- the six constraint equations ----------------------------------------------------
// F(X) = 0 at an assembled configuration, with the actual actuator lengths q + dq:
//  F0 = |C1 - B1| - l1, F1 = w2.(C2 - b2) - g2, F2 = |C2 - B2| - L22(g4),
//  F3 = w3.(C3 - b3) - g3, F4 = |C3 - B3| - L33(g5), F5 = the structural constraint:
//  paper: gamma - paper_gamma(x, z, alpha, beta, h_nominal);
//  joint-axes: ((R e_y) x (C1 - B1)) . w1 / l1.
// Templated on the scalar for exact derivatives (Ceres Jets).
template <class T>
void constraint_residuals(const GeometryT<T>& g, const T* X, const double* q, StructuralModel model, T* F) {
  using std::sqrt;
  using V3 = Eigen::Matrix<T, 3, 1>;
  const V3 p(X[0], X[1], X[2]);
  const Eigen::Matrix<T, 3, 3> R = rot_xyz(X[3], X[4], X[5]);
  V3 C[3], B[3];
  for (int i = 0; i < 3; ++i) {
    C[i] = p + R * g.c[i];
    B[i] = (T(q[i]) + g.dq[i]) * g.w[i] + g.b[i];
  }
  F[0] = (C[0] - B[0]).norm() - g.l[1];
  F[1] = g.w[1].dot(C[1] - g.b[1]) - (T(q[1]) + g.dq[1]);
  F[2] = (C[1] - B[1]).norm() - subloop_length(g.l[2], g.l[3], g.l[4], g.l[5], T(q[3]) + g.dq[3]);
  F[3] = g.w[2].dot(C[2] - g.b[2]) - (T(q[2]) + g.dq[2]);
  F[4] = (C[2] - B[2]).norm() - subloop_length(g.l[6], g.l[7], g.l[8], g.l[9], T(q[4]) + g.dq[4]);
  if (model == StructuralModel::Paper) {
    F[5] = X[5] - paper_gamma(X[0], X[2], X[3], X[4], g.h_nominal);
  } else {
    const V3 a = R.col(1);
    F[5] = a.cross(C[0] - B[0]).dot(g.w[0]) / g.l[1];
  }
}

// The tool pose of {O3} in the base frame {O1'}: P' = R0^T (p + R t - p0), R' = R0^T R.
template <class T>
void tool_pose_in_base(const GeometryT<T>& g, const T* X, Eigen::Matrix<T, 3, 1>* P, Eigen::Matrix<T, 3, 3>* Rt) {
  const Eigen::Matrix<T, 3, 3> R = rot_xyz(X[3], X[4], X[5]);
  const Eigen::Matrix<T, 3, 1> p(X[0], X[1], X[2]);
  *P = g.R0.transpose() * (p + R * g.t - g.p0);
  *Rt = g.R0.transpose() * R;
}
// As [x y z alpha beta gamma] (X-Y-Z Euler angles).
Vec6 tool_pose6(const Geometry& g, const Vec6& X);

// The analytic 6x6 Jacobian dF/dX, X's orientation part as Euler angles (rows as the
// paper's J1, Eq. 14, plus the structural row). Also returns F when asked.
Mat6 constraint_jacobian(const Geometry& g, const Vec6& X, const double* q, StructuralModel model,
                         Vec6* F = nullptr);

// ---- inverse kinematics ---------------------------------------------------------------
struct IkSolution {
  double gamma = 0;
  Vec5 q = Vec5::Zero();  // commands: actual lengths minus the actuator offsets
};
// Closed form (joint-axes: gamma by Newton on the structural constraint). No allocation,
// no exception. Checks the strokes when lo/hi are given.
KinStatus ik_solve(const Geometry& g, const Vec5& pose, StructuralModel model, IkSolution* out,
                   const std::array<double, 5>* lo = nullptr, const std::array<double, 5>* hi = nullptr) noexcept;

struct KinematicsOptions {
  StructuralModel model = StructuralModel::Paper;
  bool check_limits = true;
  int threads = 0;  // batch calls: 0 = all cores
  // forward kinematics
  int max_iterations = 50;
  double tolerance = 1e-11;  // on max |F| (mm, rad)
};

class Kinematics {
 public:
  Kinematics(const Mechanism& m, const ErrorVector& e, const KinematicsOptions& o = {});
  const Geometry& geometry() const { return g_; }
  const Mechanism& mechanism() const { return m_; }
  const ErrorVector& errors() const { return e_; }
  const KinematicsOptions& options() const { return o_; }

  // Throwing versions; `what` prefixes the message (e.g. "pose 3").
  IkSolution ik(const Vec5& pose, const std::string& what = "pose") const;
  // Forward kinematics from `start` (nullptr: the home pose).
  struct FkResult {
    Vec6 X = Vec6::Zero();
    int iterations = 0;
    double residual = 0;
  };
  KinStatus fk_solve(const Vec5& q, const Vec6* start, FkResult* out) const noexcept;
  FkResult fk(const Vec5& q, const Vec6* start = nullptr, const std::string& what = "configuration") const;
  Vec6 tool_pose(const Vec6& X) const { return tool_pose6(g_, X); }
  Vec6 start_pose() const;

  // Batches over N rows, multithreaded; the first failure (lowest row) is thrown,
  // naming the row (0-based) and the limb.
  MatrixXdR ik_batch(const MatrixXdR& poses) const;                                // N x 5 -> N x 6 [gamma, q]
  MatrixXdR fk_batch(const MatrixXdR& q, const MatrixXdR* starts = nullptr) const;  // N x 5 -> N x 6 X
  MatrixXdR tool_pose_batch(const MatrixXdR& X) const;                              // N x 6 -> N x 6

 private:
  Mechanism m_;
  ErrorVector e_;
  KinematicsOptions o_;
  Geometry g_;
};

// ---- the workspace --------------------------------------------------------------------
// All configurations of the mechanism's grid (N x 5: x y z alpha beta), x slowest.
MatrixXdR workspace_grid(const Mechanism& m);
struct WorkspaceSummary {
  long long n = 0, reachable = 0, within_limits = 0, failed = 0;
  std::array<double, 5> q_min{}, q_max{};
  std::array<double, 2> subloop_angle_min{}, subloop_angle_max{};  // rad, limbs 2 and 3
  double gamma_min = 0, gamma_max = 0;
  double cond_min = 0, cond_max = 0, cond_median = 0;
  std::string first_failure;  // message of the first failing configuration, if any
};
struct WorkspaceCheck {
  WorkspaceSummary summary;
  MatrixXdR table;            // N x 15: pose(5) gamma q(5) edf2 edf3 cond status
};
WorkspaceCheck check_workspace(const Mechanism& m, StructuralModel model, int threads = 0,
                               const std::function<void(double)>& progress = nullptr);

}  // namespace pdcal
