#include "pdcal/compensation.hpp"

#include <algorithm>
#include <cmath>

#include "pdcal/errormodel.hpp"

namespace pdcal {

std::string to_string(CompensationMethod m) { return m == CompensationMethod::Model ? "model" : "paper"; }
CompensationMethod compensation_method_from_string(const std::string& s) {
  if (s == "model") return CompensationMethod::Model;
  if (s == "paper") return CompensationMethod::Paper;
  throw Error("compensation method: unknown '" + s + "' (expected model or paper)");
}

namespace {

double wrap(double a) { return std::remainder(a, 2 * kPi); }

bool finite5(const double* v) {
  for (int k = 0; k < 5; ++k)
    if (!std::isfinite(v[k])) return false;
  return true;
}

// One evaluation: the identified machine at X' -> gamma, commands and the tool-pose residual.
KinStatus evaluate(const Geometry& g, StructuralModel model, const Vec5& X5, const Vec5& target, Vec5* r,
                   IkSolution* s, Vec6* tool) noexcept {
  KinStatus st = ik_solve(g, X5, model, s, nullptr, nullptr);
  if (!st.ok()) return st;
  Vec6 X;
  X << X5, s->gamma;
  *tool = tool_pose6(g, X);
  for (int k = 0; k < 3; ++k) (*r)[k] = (*tool)[k] - target[k];
  (*r)[3] = wrap((*tool)[3] - target[3]);
  (*r)[4] = wrap((*tool)[4] - target[4]);
  if (!finite5(r->data())) {
    st.code = KinCode::InvalidInput;
    return st;
  }
  return st;
}

// A scalar size of a residual: 1 rad counts as 1000 mm.
double size_of(const Vec5& r) {
  Vec5 s = r;
  s[3] *= 1000;
  s[4] *= 1000;
  return s.norm();
}

// The damped Newton iteration of tool_ik_solve on X' (fixed sizes: no allocation, no exception).
class ToolNewton {
 public:
  enum class Step { Accepted, Stalled, Failed };
  ToolNewton(const Geometry& g, StructuralModel model, const Vec5& target, const CompensationOptions& o) noexcept
      : g_(g), model_(model), target_(target), o_(o) {}
  // Both residual parts within `scale` times the tolerances.
  bool converged(const Vec5& res, double scale) const noexcept {
    return res.head<3>().cwiseAbs().maxCoeff() <= scale * o_.tolerance_mm &&
           res.tail<2>().cwiseAbs().maxCoeff() <= scale * o_.tolerance_rad;
  }
  bool converged() const noexcept { return converged(r_, 1.0); }
  KinStatus start() noexcept;
  KinStatus jacobian() noexcept;
  Step step(KinStatus* st, bool* need_jacobian) noexcept;
  KinStatus finish(int iterations, const std::array<double, 5>* lo, const std::array<double, 5>* hi,
                   CompensationDetail* out) const noexcept;

 private:
  const Geometry& g_;
  StructuralModel model_;
  const Vec5& target_;
  const CompensationOptions& o_;
  Vec5 X5_, r_;
  IkSolution s_;
  Vec6 tool_;
  double size_ = 0;
  Eigen::PartialPivLU<Eigen::Matrix<double, 5, 5>> lu_;
};

// Initial guess: the target mapped through the base errors and the tool offset, with
// gamma = 0 (gamma is small; Newton corrects the rest), and its residual.
KinStatus ToolNewton::start() noexcept {
  const Mat3 Rt = rot_xyz(target_[3], target_[4], 0.0);
  const Mat3 R = g_.R0 * Rt;
  const Vec3 P(target_[0], target_[1], target_[2]);
  const Vec3 p = g_.R0 * P + g_.p0 - R * g_.t;
  const Vec3 eu = euler_xyz(R);
  X5_ << p, eu[0], eu[1];
  const KinStatus st = evaluate(g_, model_, X5_, target_, &r_, &s_, &tool_);
  if (st.ok()) size_ = size_of(r_);
  return st;
}

// The residual's Jacobian by forward differences (the map is near the identity, so a few
// digits suffice), factorised; Singular when it is.
KinStatus ToolNewton::jacobian() noexcept {
  KinStatus st;
  Eigen::Matrix<double, 5, 5> J;
  for (int k = 0; k < 5; ++k) {
    const double h = k < 3 ? 1e-6 : 1e-8;
    Vec5 Xh = X5_;
    Xh[k] += h;
    Vec5 rh;
    IkSolution sh;
    Vec6 th;
    st = evaluate(g_, model_, Xh, target_, &rh, &sh, &th);
    if (!st.ok()) return st;
    J.col(k) = (rh - r_) / h;
  }
  lu_.compute(J);
  if (!(lu_.rcond() > 1e-14)) {
    st.code = KinCode::Singular;
    st.value = 1.0 / std::max(lu_.rcond(), 1e-300);
  }
  return st;
}

// One Newton step, halved while the residual grows (at most 8 times). A failed evaluation
// is left in *st; Stalled: no step helped (and *st is ok), Failed: *st says why.
ToolNewton::Step ToolNewton::step(KinStatus* st, bool* need_jacobian) noexcept {
  const Vec5 dx = lu_.solve(-r_);
  if (!finite5(dx.data())) {
    st->code = KinCode::Singular;
    return Step::Failed;
  }
  double t = 1.0;
  bool accepted = false;
  Vec5 Xn, rn;
  IkSolution sn;
  Vec6 tn;
  double sizen = 0;
  for (int h = 0; h < 8; ++h, t *= 0.5) {
    Xn = X5_ + t * dx;
    KinStatus sth = evaluate(g_, model_, Xn, target_, &rn, &sn, &tn);
    if (!sth.ok()) {
      *st = sth;
      continue;
    }
    sizen = size_of(rn);
    if (sizen < size_ || converged(rn, 1.0)) {
      accepted = true;
      break;
    }
  }
  if (!accepted) return st->ok() ? Step::Stalled : Step::Failed;
  if (sizen > 0.25 * size_) *need_jacobian = true;  // slow: refresh the Jacobian
  X5_ = Xn;
  r_ = rn;
  s_ = sn;
  tool_ = tn;
  size_ = sizen;
  return Step::Accepted;
}

// The judgement of the final residual, the stroke check and the result.
KinStatus ToolNewton::finish(int iterations, const std::array<double, 5>* lo, const std::array<double, 5>* hi,
                             CompensationDetail* out) const noexcept {
  KinStatus st;
  if (!converged(r_, 100.0)) {
    st.code = KinCode::NotConverged;
    st.value = size_;
    return st;
  }
  if (lo && hi) {
    for (int k = 0; k < 5; ++k) {
      if (s_.q[k] < (*lo)[k] || s_.q[k] > (*hi)[k]) {
        st.code = KinCode::ActuatorLimit;
        st.actuator = k + 1;
        st.value = s_.q[k];
        return st;
      }
    }
  }
  out->q = s_.q;
  out->gamma = tool_[5];
  out->X << X5_, s_.gamma;
  out->iterations = iterations;
  out->residual_mm = r_.head<3>().cwiseAbs().maxCoeff();
  out->residual_rad = r_.tail<2>().cwiseAbs().maxCoeff();
  return st;
}

}  // namespace

KinStatus tool_ik_solve(const Geometry& g, StructuralModel model, const Vec5& target, const CompensationOptions& o,
                        const std::array<double, 5>* lo, const std::array<double, 5>* hi,
                        CompensationDetail* out) noexcept {
  KinStatus st;
  if (!finite5(target.data())) {
    st.code = KinCode::InvalidInput;
    return st;
  }
  const int max_it = std::max(1, std::min(o.max_iterations, 100));
  ToolNewton newton(g, model, target, o);
  st = newton.start();
  if (!st.ok()) return st;
  bool need_jacobian = true;
  int it = 0;
  for (; it < max_it && !newton.converged(); ++it) {
    if (need_jacobian) {
      st = newton.jacobian();
      if (!st.ok()) return st;
      need_jacobian = false;
    }
    const ToolNewton::Step step = newton.step(&st, &need_jacobian);
    if (step == ToolNewton::Step::Failed) return st;
    if (step == ToolNewton::Step::Stalled) break;  // no progress: stop and judge the residual
  }
  return newton.finish(it, lo, hi, out);
}

Compensator::Compensator(const Mechanism& m, const ErrorVector& e, StructuralModel model, const CompensationOptions& o)
    : nom_(m.nominal()), e_(e), model_(model), o_(o) {
  if (!e.allFinite()) throw Error("compensation: the errors are not finite");
  if (o.max_iterations < 1 || o.max_iterations > 100)
    throw Error("compensation: max_iterations must be in 1..100, got " + std::to_string(o.max_iterations));
  if (!(o.tolerance_mm > 0) || !(o.tolerance_rad > 0)) throw Error("compensation: tolerances must be > 0");
  g_ = make_geometry(nom_, e_);
  gn_ = make_geometry(nom_, ErrorVector::Zero());
}

Compensator::Compensator(const Mechanism& m, const Calibration& c, const CompensationOptions& o)
    : Compensator(m, c.errors, c.model, o) {
  stage_ = c.second_stage;
}

// The second stage around the geometric compensation: the model aims at the predicted pose P
// with P + r(P) = target (fixed-point steps, at most 30), the tables correct its commands.
KinStatus Compensator::solve(const Vec5& target, CompensationDetail* out, const int* approach) const noexcept {
  const bool field = o_.apply_field && !stage_.field.empty();
  const bool tables = o_.apply_tables && stage_.has_tables();
  if (!field && !tables) return solve_geometric(target, out);
  Vec5 aim = target;
  if (field && finite5(target.data()))
    for (int it = 0; it < 30; ++it) {
      const Vec5 next = target - field_residual(stage_.field, aim);
      const double step = (next - aim).cwiseAbs().maxCoeff();
      aim = next;
      if (step < 1e-13) break;
    }
  const KinStatus st = solve_geometric(aim, out);
  if (st.ok() && tables) out->q = table_commands(stage_, out->q, approach);
  return st;
}

KinStatus Compensator::solve_geometric(const Vec5& target, CompensationDetail* out) const noexcept {
  const std::array<double, 5>* lo = o_.check_limits ? &nom_.q_lo : nullptr;
  const std::array<double, 5>* hi = o_.check_limits ? &nom_.q_hi : nullptr;
  if (o_.method == CompensationMethod::Model) return tool_ik_solve(g_, model_, target, o_, lo, hi, out);
  // The paper's method: Q_a = Q_n - H_n dW', then the nominal inverse kinematics.
  CompensationDetail dn;
  KinStatus st = tool_ik_solve(gn_, model_, target, o_, nullptr, nullptr, &dn);
  if (!st.ok()) return st;
  const IdJacobian H = paper_identification_jacobian(gn_, dn.X, dn.q);
  const Vec6 dQ = H * e_;
  const Vec5 adjusted = target - dQ.head<5>();
  CompensationDetail da;
  st = tool_ik_solve(gn_, model_, adjusted, o_, lo, hi, &da);
  if (!st.ok()) return st;
  *out = da;
  out->gamma = da.gamma + dQ[5];  // the linear model's prediction of the tool gamma
  return st;
}

int Compensator::compensate(const double target[5], double q_out[5], double* gamma_out) const noexcept {
  if (!target || !q_out) return static_cast<int>(KinCode::InvalidInput);
  Vec5 t;
  for (int k = 0; k < 5; ++k) t[k] = target[k];
  CompensationDetail d;
  KinStatus st = solve(t, &d);
  if (!st.ok()) return static_cast<int>(st.code);
  for (int k = 0; k < 5; ++k) q_out[k] = d.q[k];
  if (gamma_out) *gamma_out = d.gamma;
  return 0;
}

MatrixXdR Compensator::compensate_batch(const MatrixXdR& targets, const std::string& what) const {
  if (targets.cols() != 5) throw Error(what + ": expected N x 5 targets (tool x, y, z, alpha, beta)");
  MatrixXdR out(targets.rows(), 6);
  for (Eigen::Index i = 0; i < targets.rows(); ++i) {
    CompensationDetail d;
    KinStatus st = solve(targets.row(i).transpose(), &d);
    if (!st.ok()) throw Error(what + ": row " + std::to_string(i) + ": " + st.message());
    out.block<1, 5>(i, 0) = d.q.transpose();
    out(i, 5) = d.gamma;
  }
  return out;
}

MatrixXdR nominal_tool_targets(const Mechanism& m, StructuralModel model, const MatrixXdR& targets) {
  if (targets.cols() != 5) throw Error("targets: expected N x 5 (x, y, z, alpha, beta)");
  const Geometry gn = make_geometry(m.nominal(), ErrorVector::Zero());
  MatrixXdR out(targets.rows(), 6);
  for (Eigen::Index i = 0; i < targets.rows(); ++i) {
    IkSolution s;
    KinStatus st = ik_solve(gn, targets.row(i).transpose(), model, &s);
    if (!st.ok()) throw Error("target " + std::to_string(i) + ": " + st.message());
    Vec6 X;
    X << targets.row(i).transpose(), s.gamma;
    out.row(i) = tool_pose6(gn, X).transpose();
  }
  return out;
}

}  // namespace pdcal
