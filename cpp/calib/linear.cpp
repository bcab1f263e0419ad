// The linear method: the pose-level rows weighted by their measurement noise, iterated as
// Gauss-Newton on the exact model until the step is negligible. Orientation residuals are
// rotation vectors log(R_measured R_model^T) in the base frame, whose Jacobian is
// exact_sensitivity's dTheta.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "calib/covariance.hpp"
#include "calib/gauge.hpp"
#include "calib/methods.hpp"

namespace pdcal {
namespace detail {

namespace {

// The weighted rows at the machine ev: Jacobian H and residual r, in sigmas.
void weighted_rows(const Prepared& p, const MachineEval& ev, Eigen::MatrixXd* H, Eigen::VectorXd* r) {
  const int nid = p.nid();
  H->resize(6 * nid, kNumErrors);
  r->resize(6 * nid);
  for (int j = 0; j < nid; ++j) {
    const ExactSensitivity& s = ev.s[j];
    H->block(6 * j, 0, 3, kNumErrors) = s.dtool.topRows<3>() / p.sig[j].first;
    H->block(6 * j + 3, 0, 3, kNumErrors) = s.dTheta / p.sig[j].second;
    r->segment<3>(6 * j) = (p.meas[j].P - s.P) / p.sig[j].first;
    r->segment<3>(6 * j + 3) = so3_log(p.meas[j].R * s.R.transpose()) / p.sig[j].second;
  }
}

// The machine at r->e, its forward kinematics from X (then, where that fails, from the
// nominal FK starts). When it still fails at some configuration, the last step overshot: a
// weakly determined combination of errors carried past where the data hold it, to a machine
// that does not assemble there (or not near the start). Then the step from the last good
// estimate `good` is halved until the machine assembles at every configuration (at most
// kMaxHalvings times; r->e is updated, *halvings counts them); throws naming the
// configuration when even the smallest step fails. X: updated to the solution.
constexpr int kMaxHalvings = 12;
MachineEval evaluate_damped(const Prepared& p, const ErrorVector& good, bool sens, std::vector<Vec6>* X,
                            MethodResult* r, int* halvings) {
  const ErrorVector step = r->e - good;
  for (int h = 0;; ++h) {
    int failed = -1;
    std::string why;
    MachineEval ev = try_evaluate_machine(r->e, p, p.id, *X, sens, &failed, &why);
    if (failed >= 0) {  // the nominal starts, for every configuration (deterministic, whatever failed)
      int failed_nominal = -1;
      std::string why_nominal;
      MachineEval evn = try_evaluate_machine(r->e, p, p.id, p.Xid, sens, &failed_nominal, &why_nominal);
      if (failed_nominal < 0) {
        ev = std::move(evn);
        failed = -1;
      }
    }
    if (failed < 0) {
      *X = ev.X;
      return ev;
    }
    if (h == kMaxHalvings || step.isZero(0)) {
      const ConfigMeasurement& c = p.cm[p.id[static_cast<std::size_t>(failed)]];
      throw Error(cfg_name(c.set, c.config) + ": forward kinematics of the identified machine failed: " + why +
                  (h > 0 ? " (also after halving the identification's step " + std::to_string(h) + " times)" : ""));
    }
    r->e = good + std::ldexp(1.0, -(h + 1)) * step;
    ++*halvings;
  }
}

// 0.5 * the weighted squared residual of the machine at the identify set (FK from X, damped).
double final_cost(const Prepared& p, const ErrorVector& good, std::vector<Vec6>* X, MethodResult* r, int* halvings) {
  const MachineEval ev = evaluate_damped(p, good, false, X, r, halvings);
  double cst = 0;
  for (int j = 0; j < p.nid(); ++j) {
    const Pose mp = model_pose(*p.mechanism, r->e, ev.X[j]);
    cst += ((p.meas[j].P - mp.P) / p.sig[j].first).squaredNorm() +
           (so3_log(p.meas[j].R * mp.R.transpose()) / p.sig[j].second).squaredNorm();
  }
  return 0.5 * cst;
}

// One step on the free columns: updates r.e, r.cov and the cost; returns the step size
// (change of the weighted residual, in sigmas).
double gauss_newton_step(const Eigen::MatrixXd& H, const Eigen::VectorXd& res, MethodResult* r) {
  Eigen::MatrixXd Jf(H.rows(), r->free.size());
  for (std::size_t c = 0; c < r->free.size(); ++c) Jf.col(static_cast<Eigen::Index>(c)) = H.col(r->free[c]);
  Eigen::MatrixXd inv;
  const Eigen::VectorXd dx = least_squares(Jf, res, &inv);
  r->cov = inv;
  r->summary.final_cost = 0.5 * res.squaredNorm();
  const double step = (Jf * dx).norm();
  for (std::size_t c = 0; c < r->free.size(); ++c) r->e[r->free[c]] += dx[static_cast<Eigen::Index>(c)];
  if (!r->e.allFinite()) throw Error("linear identification diverged (non-finite errors)");
  return step;
}

}  // namespace

GaussNewton gauss_newton(const Prepared& p, double tol) {
  const IdentifyOptions& o = *p.options;
  GaussNewton gn;
  MethodResult& r = gn.r;
  SolverSummary& sum = r.summary;
  r.T = p.T;
  sum.method = to_string(o.method);
  std::vector<Vec6> X = p.Xid;
  ErrorVector good = r.e;  // the last estimate whose machine assembled at every configuration
  int halvings = 0;
  double prev_step = 1e300;
  for (int it = 0; it < o.max_iterations; ++it) {
    const MachineEval ev = evaluate_damped(p, good, true, &X, &r, &halvings);
    good = r.e;
    Eigen::MatrixXd H;
    Eigen::VectorXd res;
    weighted_rows(p, ev, &H, &res);
    if (it == 0) {  // iteration 0: the nominal machine
      gn.s_nominal = ev.s;
      const std::vector<int> sred = structural_redundant(*p.mechanism, o.model, Level::PoseExact, p.order);
      r.free = choose_free(H, p.order, 0, sred, o, p.nid(), {}, &r.rank);
      sum.initial_cost = 0.5 * res.squaredNorm();
    }
    const double step = gauss_newton_step(H, res, &r);
    sum.iterations = it + 1;
    if (step <= tol * std::max(1.0, res.norm())) {
      sum.termination = "CONVERGENCE";
      sum.converged = true;
      break;
    }
    if (step < 1e-6 && step > 0.5 * prev_step) {  // at the floor of the FK tolerance
      sum.termination = "CONVERGENCE (step at the numerical floor)";
      sum.converged = true;
      break;
    }
    prev_step = step;
  }
  if (!sum.converged) sum.termination = "NO_CONVERGENCE (max_iterations)";
  sum.final_cost = final_cost(p, good, &X, &r, &halvings);
  gn.X = X;
  gn.halvings = halvings;
  if (halvings > 0)
    sum.termination += " (step halved " + std::to_string(halvings) + " times where the machine did not assemble)";
  return gn;
}

MethodResult identify_linear(const Prepared& p) { return gauss_newton(p, p.options->step_tolerance).r; }

}  // namespace detail
}  // namespace pdcal
