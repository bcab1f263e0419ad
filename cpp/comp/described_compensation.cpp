// Compensation of a described mechanism: IK and FK of the identified machine, seeded with the
// previous solution (pdcal/described_compensation.hpp).
#include "pdcal/described_compensation.hpp"

#include <cmath>

#include "pdcal/described_errors.hpp"

namespace pdcal {

namespace {

Eigen::VectorXd errors_or_zero(const DescribedModel& nominal, const Eigen::VectorXd& errors) {
  return errors.size() ? errors : Eigen::VectorXd::Zero(static_cast<Eigen::Index>(described_errors(nominal.description()).size()));
}

bool finite(const double* v, int n) noexcept {
  for (int i = 0; i < n; ++i)
    if (!std::isfinite(v[i])) return false;
  return true;
}

}  // namespace

DescribedCalibration read_calibration_for(const DescribedModel& nominal, const std::string& path) {
  const std::string text = read_file(path);
  if (!is_described_calibration(text))
    throw Error(path + ": not a calibration of a described mechanism (format \"pdcal-described-calibration\"), as " +
                nominal.description().name + " needs: a reference mechanism's calibration?");
  DescribedCalibration c = described_calibration_from_json(text, path);
  check_calibration_for(c, nominal.description(), path);
  return c;
}

DescribedCompensator::DescribedCompensator(const DescribedModel& nominal, const DescribedCalibration& c,
                                           const std::string& source, const DescribedCompensationOptions& o)
    : DescribedCompensator(nominal, calibration_errors_for(c, nominal.description(), source), o) {
  stage_ = c.second_stage;
}

DescribedCompensator::DescribedCompensator(const DescribedModel& nominal, const Eigen::VectorXd& errors,
                                           const DescribedCompensationOptions& o)
    : DescribedCompensator(Identified{}, DescribedModel(apply_described_errors(nominal.description(), errors_or_zero(nominal, errors))),
                           errors_or_zero(nominal, errors), o) {}

DescribedCompensator::DescribedCompensator(Identified, DescribedModel identified, Eigen::VectorXd errors,
                                           const DescribedCompensationOptions& o)
    : model_(std::move(identified)), errors_(std::move(errors)), o_(o), data_(model_.make_data()) {
  q_ = model_.home();
  ik_seed_.reset(q_);
  fk_seed_.reset(q_);
  x_.setZero(num_commanded());
  a_.setZero(num_actuators());
  home_x_.setZero(num_commanded());
  home_a_.setZero(num_actuators());
  model_.placements(model_.home(), data_);
  commanded_of(home_x_.data());
  actuators_of(model_.home(), home_a_.data());
  aim_.setZero(num_commanded());
  r_.setZero(num_commanded());
  last_a_.setZero(num_actuators());
  a_geo_.setZero(num_actuators());
  dir_.setOnes(num_actuators());
  dir_try_.setOnes(num_actuators());
  reset_approach();
}

void DescribedCompensator::reset_approach() noexcept {
  described_approach_start(model_.description(), last_a_.data(), dir_.data());
}

void DescribedCompensator::aim_field() noexcept {
  aim_ = x_;
  for (int it = 0; it < 30; ++it) {
    described_field_residual(stage_.field, aim_.data(), r_.data());
    const double step = (x_ - r_ - aim_).cwiseAbs().maxCoeff();
    aim_ = x_ - r_;
    if (step < 1e-13) break;
  }
  x_ = aim_;
}

void DescribedCompensator::apply_tables() noexcept {
  a_geo_ = a_;
  for (int i = 0; i < num_actuators(); ++i) dir_try_[i] = approach_direction(a_[i], last_a_[i], dir_[i]);
  described_table_commands(stage_, a_.data(), dir_try_.data(), a_.data());
}

void DescribedCompensator::commanded_of(double* commanded) const noexcept {
  const Vec6 pose = model_.tool_pose(data_);
  for (int i = 0; i < num_commanded(); ++i) commanded[i] = pose[model_.description().commanded[i]];
}

void DescribedCompensator::actuators_of(const Eigen::VectorXd& q, double* actuators) const noexcept {
  const Description& d = model_.description();
  for (int i = 0; i < num_actuators(); ++i) actuators[i] = q[d.joints[d.actuated[i]].dof];
}

void DescribedCompensator::reset() noexcept {
  ik_seed_.reset(model_.home());
  fk_seed_.reset(model_.home());
}

// The largest step (mm, or rad) between two solutions that the next seed is extrapolated along.
constexpr double kExtrapolateStep = 5.0;

void DescribedCompensator::Seed::reset(const Eigen::VectorXd& home) noexcept {
  last = home;
  before = home;
  has_before = false;
}

bool DescribedCompensator::Seed::predict(Eigen::VectorXd& q) const noexcept {
  q = last;
  if (!has_before || (last - before).cwiseAbs().maxCoeff() > kExtrapolateStep) return false;
  q += last - before;
  return true;
}

void DescribedCompensator::Seed::accept(const Eigen::VectorXd& q) noexcept {
  before = last;
  last = q;
  has_before = true;
}

// Newton from the seed (extrapolated, when it is), then from the last solution itself, then
// from home, until one converges, into q_; the iterations of all attempts counted in det.
template <class Solve>
DescribedSolve DescribedCompensator::seeded_solve(Seed& seed, const Solve& solve,
                                                  DescribedCompensationDetail& det) noexcept {
  DescribedSolve s;
  const bool seed_is_home = o_.seed_previous && !seed.has_before;  // after reset(): last is home
  if (o_.seed_previous) {
    const bool extrapolated = seed.predict(q_);
    s = solve(q_);
    det.iterations = s.iterations;
    if (!s.converged && extrapolated) {
      q_ = seed.last;
      s = solve(q_);
      det.iterations += s.iterations;
    }
  }
  det.from_home = seed_is_home;
  if (!s.converged && !seed_is_home) {
    det.from_home = true;
    q_ = model_.home();
    s = solve(q_);
    det.iterations += s.iterations;
  }
  det.residual = s.residual;
  return s;
}

int DescribedCompensator::compensate(const double* commanded, double* actuators) noexcept {
  return static_cast<int>(solve(commanded, actuators, nullptr).code);
}

namespace {

KinStatus not_converged(const DescribedSolve& s) noexcept {
  KinStatus st;
  st.code = KinCode::NotConverged;
  st.value = s.residual;
  return st;
}

KinStatus invalid_input() noexcept {
  KinStatus st;
  st.code = KinCode::InvalidInput;
  return st;
}

}  // namespace

KinStatus DescribedCompensator::solve(const double* commanded, double* actuators,
                                      DescribedCompensationDetail* detail) noexcept {
  DescribedCompensationDetail det;
  if (detail) *detail = det;
  if (!commanded || !actuators || !finite(commanded, num_commanded())) return invalid_input();
  for (int i = 0; i < num_commanded(); ++i) x_[i] = commanded[i];
  const bool tables = o_.apply_tables && stage_.has_tables();
  if (o_.apply_field && !stage_.field.empty()) aim_field();
  const DescribedSolve s = seeded_solve(ik_seed_, [this](Eigen::VectorXd& q) { return model_.ik(x_, q, data_); }, det);
  if (detail) *detail = det;
  if (!s.converged) return not_converged(s);
  actuators_of(q_, a_.data());
  if (tables) {
    apply_tables();
  }
  KinStatus st;
  if (o_.check_limits) {
    const auto& lim = model_.description().actuator_limits;
    for (int i = 0; i < num_actuators(); ++i) {
      const bool limited = lim[i][0] != 0 || lim[i][1] != 0;
      if (limited && (a_[i] < lim[i][0] || a_[i] > lim[i][1])) {
        st.code = KinCode::ActuatorLimit;
        st.actuator = i + 1;
        st.value = a_[i];
        return st;
      }
    }
  }
  if (!finite(a_.data(), num_actuators())) return invalid_input();
  ik_seed_.accept(q_);
  if (tables) {
    last_a_ = a_geo_;
    dir_ = dir_try_;
  }
  for (int i = 0; i < num_actuators(); ++i) actuators[i] = a_[i];
  return st;
}

KinStatus DescribedCompensator::forward(const double* actuators, double* commanded,
                                        DescribedCompensationDetail* detail) noexcept {
  DescribedCompensationDetail det;
  if (detail) *detail = det;
  if (!actuators || !commanded || !finite(actuators, num_actuators())) return invalid_input();
  for (int i = 0; i < num_actuators(); ++i) a_[i] = actuators[i];
  const DescribedSolve s = seeded_solve(fk_seed_, [this](Eigen::VectorXd& q) { return model_.fk(a_, q, data_); }, det);
  if (detail) *detail = det;
  if (!s.converged) return not_converged(s);
  commanded_of(x_.data());  // data_ holds the solution's placements (DescribedModel::fk leaves them)
  if (!finite(x_.data(), num_commanded())) return invalid_input();
  fk_seed_.accept(q_);
  for (int i = 0; i < num_commanded(); ++i) commanded[i] = x_[i];
  return KinStatus();
}

MatrixXdR DescribedCompensator::compensate_batch(const Eigen::Ref<const MatrixXdR>& targets, const std::string& what) {
  if (targets.rows() && targets.cols() != num_commanded())
    throw Error(what + ": expected N x " + std::to_string(num_commanded()) + " commanded coordinates, got " +
                std::to_string(targets.rows()) + " x " + std::to_string(targets.cols()));
  MatrixXdR out(targets.rows(), num_actuators());
  Eigen::VectorXd row(num_commanded()), a(num_actuators());
  reset_approach();
  for (Eigen::Index i = 0; i < targets.rows(); ++i) {
    row = targets.row(i).transpose();
    reset();
    const KinStatus st = solve(row.data(), a.data());
    if (!st.ok()) {
      std::string m = what + ": row " + std::to_string(i + 1) + ": cannot compensate on the identified " +
                      model_.description().name + ": " + to_string(st.code);
      if (st.code == KinCode::ActuatorLimit) {
        const auto& lim = model_.description().actuator_limits[st.actuator - 1];
        m += " (" + actuator_column(model_.description(), st.actuator - 1) + " " + format_double(st.value) +
             " in engine units, limits [" + format_double(lim[0]) + ", " + format_double(lim[1]) + "])";
      } else if (st.code == KinCode::NotConverged) {
        m += " (IK from home: residual " + format_double(st.value) + "; out of reach, or past a singularity?)";
      }
      throw Error(m);
    }
    out.row(i) = a.transpose();
  }
  reset();
  reset_approach();
  return out;
}

}  // namespace pdcal
