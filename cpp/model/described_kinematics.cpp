// Kinematics of a described mechanism: placements, geometric Jacobians, Newton on the closures.
#include "pdcal/described_kinematics.hpp"

#include <Eigen/SVD>
#include <cmath>
#include <limits>

#include "pdcal/rotation.hpp"
#include "core/decompositions.hpp"

namespace pdcal {

namespace {

constexpr double kRotScale = kDescribedRotScale;  // mm per rad: rotation rows weigh as 100 mm lever arms
constexpr double kTolerance = 1e-11;  // mm
constexpr int kMaxIterations = 60;

double max_abs(const Eigen::Ref<const Eigen::VectorXd>& v) { return v.size() ? v.cwiseAbs().maxCoeff() : 0.0; }

}  // namespace

DescribedModel::DescribedModel(Description description) : d_(std::move(description)) {
  for (const auto& c : d_.closures) m_ += c.six_d ? 6 : 3;
  if (m_ + num_commanded() > kDescribedMaxRows || d_.nv > kDescribedMaxRows)
    throw Error(d_.yaml_path + ": " + std::to_string(m_) + " closure equations and " + std::to_string(d_.nv) +
                " joint velocities: at most " + std::to_string(kDescribedMaxRows) + " of each are supported");
  chain_.assign(d_.links.size(), {});
  dof_joint_.assign(d_.nv, -1);
  for (std::size_t ji = 0; ji < d_.joints.size(); ++ji) {
    const DescribedJoint& j = d_.joints[ji];
    chain_[j.child] = chain_[j.parent];
    for (int k = 0; k < j.ndof(); ++k) {
      chain_[j.child].push_back(j.dof + k);
      dof_joint_[j.dof + k] = static_cast<int>(ji);
    }
  }
  for (const DescribedJoint& j : d_.joints) {
    int k = -1;
    for (int i = 0; i < 3; ++i)
      if (j.axis == Vec3::Unit(i)) k = i;
    unit_axis_.push_back(k);
  }
  std::vector<bool> actuated(d_.nv, false);
  for (int ji : d_.actuated) actuated[d_.joints[ji].dof] = true;
  for (int k = 0; k < d_.nv; ++k) {
    all_.push_back(k);
    if (!actuated[k]) passive_.push_back(k);
  }
  home_ = d_.home;
  DescribedData data = make_data();
  Eigen::VectorXd q = home_;
  placements(q, data);
  Eigen::VectorXd r0(m_);
  closure_residual(data, r0);
  const DescribedSolve s = fk(actuators(home_), q, data);
  if (!s.converged)
    throw Error(d_.yaml_path + ": the loops cannot be assembled from the home configuration (pdcal.home): closure residual " +
                format_double(max_abs(r0)) + " mm at home, " + format_double(s.residual) + " mm after " +
                std::to_string(s.iterations) + " Newton iterations");
  home_ = q;
  check_mobility(data);
}

DescribedData DescribedModel::make_data() const {
  DescribedData data;
  const int rows = m_ + num_commanded();
  data.oMl.assign(d_.links.size(), Eigen::Isometry3d::Identity());
  data.axis.setZero(3, d_.nv);
  data.point.setZero(3, d_.nv);
  data.J.setZero(rows, d_.nv);
  data.r.setZero(rows);
  data.dq.setZero(d_.nv);
  data.q_try.setZero(d_.nv);
  data.Jsub.setZero(rows, d_.nv);
  data.A.setZero(rows, rows);
  data.y.setZero(rows);
  data.z.setZero(rows);
  return data;
}

void DescribedModel::placements(const Eigen::VectorXd& q, DescribedData& data) const {
  data.oMl[0].setIdentity();
  for (std::size_t ji = 0; ji < d_.joints.size(); ++ji) {
    const DescribedJoint& j = d_.joints[ji];
    const Eigen::Isometry3d Tj = data.oMl[j.parent] * j.origin;
    Eigen::Isometry3d& Tc = data.oMl[j.child];
    Tc = Tj;
    if (j.type == JointType::Revolute && unit_axis_[ji] >= 0) {
      // about e_k: the other two columns turn in their plane (R Rk(t), without the 3 x 3 product)
      const int k = unit_axis_[ji], a = (k + 1) % 3, b = (k + 2) % 3;
      const double c = std::cos(q[j.dof]), s = std::sin(q[j.dof]);
      const Vec3 ca = Tj.linear().col(a), cb = Tj.linear().col(b);
      Tc.linear().col(a) = c * ca + s * cb;
      Tc.linear().col(b) = c * cb - s * ca;
    } else if (j.type == JointType::Revolute) {
      Tc.rotate(Eigen::AngleAxisd(q[j.dof], j.axis));
    } else if (j.type == JointType::Prismatic) {
      Tc.translate(j.axis * q[j.dof]);
    } else if (j.type == JointType::Spherical) {
      Tc.rotate(so3_exp(q.segment<3>(j.dof)));
      for (int k = 0; k < 3; ++k) {
        data.axis.col(j.dof + k) = Tc.linear().col(k);
        data.point.col(j.dof + k) = Tj.translation();
      }
      continue;
    }
    if (j.dof >= 0) {
      data.axis.col(j.dof) = Tj.linear() * j.axis;
      data.point.col(j.dof) = Tj.translation();
    }
  }
}

Vec6 DescribedModel::tool_pose(const DescribedData& data) const {
  const Eigen::Isometry3d& T = data.oMl[d_.tool_link];
  Vec6 x;
  x.head<3>() = T.translation();
  x.tail<3>() = euler_xyz<double>(T.linear());
  return x;
}

Eigen::VectorXd DescribedModel::actuators(const Eigen::VectorXd& q) const {
  Eigen::VectorXd a(num_actuators());
  for (int i = 0; i < num_actuators(); ++i) a[i] = q[d_.joints[d_.actuated[i]].dof];
  return a;
}

void DescribedModel::closure_residual(const DescribedData& data, Eigen::Ref<Eigen::VectorXd> r) const {
  int row = 0;
  for (const auto& c : d_.closures) {
    const Eigen::Isometry3d& A = data.oMl[c.link_a];
    const Eigen::Isometry3d& B = data.oMl[c.link_b];
    r.segment<3>(row) = B.translation() - A.translation();
    if (c.six_d) r.segment<3>(row + 3) = kRotScale * so3_log(B.linear() * A.linear().transpose());
    row += c.six_d ? 6 : 3;
  }
}

void DescribedModel::point_jacobian(const DescribedData& data, int link, const Vec3& p, Eigen::Ref<Eigen::MatrixXd> J3,
                                    Eigen::Ref<Eigen::MatrixXd> W3, double sign) const {
  for (int k : chain_[link]) {
    const Vec3 a = data.axis.col(k);
    if (d_.joints[dof_joint_[k]].type == JointType::Prismatic) {
      J3.col(k) += sign * a;
    } else {
      J3.col(k) += sign * a.cross(p - data.point.col(k));
      if (W3.rows()) W3.col(k) += sign * a;
    }
  }
}

void DescribedModel::closure_jacobian(const DescribedData& data, Eigen::Ref<Eigen::MatrixXd> J) const {
  J.setZero();
  int row = 0;
  for (const auto& c : d_.closures) {
    const Vec3 pb = data.oMl[c.link_b].translation();
    auto lin = J.middleRows(row, 3);
    auto ang = J.middleRows(row + (c.six_d ? 3 : 0), c.six_d ? 3 : 0);
    // both points at B's origin: the closure's rows are d(pB - pA) with pA -> pB at the solution
    point_jacobian(data, c.link_b, pb, lin, ang, 1.0);
    point_jacobian(data, c.link_a, data.oMl[c.link_a].translation(), lin, ang, -1.0);
    if (c.six_d) ang *= kRotScale;
    row += c.six_d ? 6 : 3;
  }
}

void DescribedModel::commanded_rows(const DescribedData& data, const Eigen::VectorXd& target,
                                    Eigen::Ref<Eigen::VectorXd> r, Eigen::Ref<Eigen::MatrixXd> J) const {
  const Vec6 x = tool_pose(data);
  Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, 64> lin, ang;  // nv <= 64 on the stack
  lin.setZero(3, d_.nv);
  ang.setZero(3, d_.nv);
  point_jacobian(data, d_.tool_link, x.head<3>(), lin, ang, 1.0);
  const Mat3 Einv = euler_rate_matrix<double>(x[3], x[4]).inverse();
  for (int i = 0; i < num_commanded(); ++i) {
    const int c = d_.commanded[i];
    if (c < 3) {
      r[i] = x[c] - target[i];
      J.row(i) = lin.row(c);
    } else {
      r[i] = kRotScale * wrap_angle(x[c] - target[i]);
      J.row(i) = kRotScale * (Einv.row(c - 3) * ang);
    }
  }
}

void DescribedModel::step(Eigen::VectorXd& q, const Eigen::VectorXd& dq) const {
  for (const DescribedJoint& j : d_.joints) {
    if (j.type == JointType::Spherical)
      q.segment<3>(j.dof) = so3_log(so3_exp(q.segment<3>(j.dof)) * so3_exp(dq.segment<3>(j.dof)));
    else if (j.dof >= 0)
      q[j.dof] += dq[j.dof];
  }
}

void DescribedModel::least_norm_step(DescribedData& data, int rows, const std::vector<int>& cols) const {
  const int n = static_cast<int>(cols.size());
  auto Js = data.Jsub.topLeftCorner(rows, n);
  for (int i = 0; i < n; ++i) Js.col(i) = data.J.col(cols[i]).head(rows);
  data.dq.setZero();
  if (n == rows) {
    // Square (as many passive joints as closure equations: a hexapod's FK): Newton's step by LU,
    // kept where its pivots show full rank (the rank-revealing solve below otherwise).
    data.lu.compute(DescribedSquare(Js));
    const auto U = data.lu.matrixLU().diagonal().cwiseAbs();
    if (U.minCoeff() > 1e-9 * std::max(U.maxCoeff(), 1e-300)) {
      data.y.noalias() = data.lu.solve(data.r.head(rows));
      for (int i = 0; i < n; ++i) data.dq[cols[i]] = -data.y[i];
      return;
    }
  } else if (n < rows) {
    // The columns have full rank where the mobility check holds (FK's passive joints): the normal
    // equations' LDLT, kept only when its pivots show that rank (a rank-revealing solve otherwise).
    data.A.resize(n, n);
    data.A.noalias() = Js.transpose() * Js;
    data.ldlt.compute(data.A);
    const auto D = data.ldlt.vectorD();
    if (data.ldlt.info() == Eigen::Success && D.minCoeff() > 1e-12 * std::max(D.maxCoeff(), 1e-300)) {
      data.y.resize(n);
      data.y.noalias() = Js.transpose() * data.r.head(rows);
      data.ldlt.solveInPlace(data.y);
      for (int i = 0; i < n; ++i) data.dq[cols[i]] = -data.y[i];
      return;
    }
  }
  data.A.resize(rows, rows);
  data.A.noalias() = Js * Js.transpose();
  data.eig.compute(data.A);
  const auto& lambda = data.eig.eigenvalues();
  const auto& U = data.eig.eigenvectors();
  auto& y = data.y;
  y.resize(rows);
  y.noalias() = U.transpose() * data.r.head(rows);
  const double tol = 1e-14 * std::max(lambda.cwiseAbs().maxCoeff(), 1e-300);
  for (int i = 0; i < rows; ++i) y[i] = lambda[i] > tol ? y[i] / lambda[i] : 0.0;
  auto& z = data.z;
  z.resize(rows);
  z.noalias() = U * y;
  for (int i = 0; i < n; ++i) data.dq[cols[i]] = -Js.col(i).dot(z);
}

DescribedSolve DescribedModel::newton(Eigen::VectorXd& q, DescribedData& data, const Eigen::VectorXd* target,
                                      const std::vector<int>& cols) const {
  const int rows = m_ + (target ? num_commanded() : 0);
  auto residual = [&](const Eigen::VectorXd& x) {
    placements(x, data);
    closure_residual(data, data.r.head(m_));
    if (target) commanded_rows(data, *target, data.r.segment(m_, rows - m_), data.J.middleRows(m_, rows - m_));
    return max_abs(data.r.head(rows));
  };
  DescribedSolve s;
  double err = residual(q);
  for (s.iterations = 0; err > kTolerance && s.iterations < kMaxIterations; ++s.iterations) {
    closure_jacobian(data, data.J.topRows(m_));
    least_norm_step(data, rows, cols);
    // backtracking: halve the step while the residual grows
    double trial = 0;
    for (int k = 0; k < 8; ++k) {
      data.q_try = q;
      data.dq *= (k == 0 ? 1.0 : 0.5);
      step(data.q_try, data.dq);
      trial = residual(data.q_try);
      if (trial < err) break;
    }
    q = data.q_try;
    err = trial;
  }
  // data holds the placements (and commanded rows) of the solution: the last residual() was at q
  s.residual = err;
  s.converged = err <= kTolerance * 10;
  return s;
}

DescribedSolve DescribedModel::fk(const Eigen::VectorXd& actuators, Eigen::VectorXd& q, DescribedData& data) const {
  for (int i = 0; i < num_actuators(); ++i) q[d_.joints[d_.actuated[i]].dof] = actuators[i];
  return newton(q, data, nullptr, passive_);
}

DescribedSolve DescribedModel::ik(const Eigen::VectorXd& commanded, Eigen::VectorXd& q, DescribedData& data) const {
  return newton(q, data, &commanded, all_);
}

double DescribedModel::ik_condition(const Eigen::VectorXd& q, DescribedData& data) const {
  const int rows = m_ + num_commanded();
  placements(q, data);
  closure_jacobian(data, data.J.topRows(m_));
  Vec6 x = tool_pose(data);
  Eigen::VectorXd target(num_commanded());
  for (int i = 0; i < num_commanded(); ++i) target[i] = x[d_.commanded[i]];
  commanded_rows(data, target, data.r.segment(m_, num_commanded()), data.J.middleRows(m_, num_commanded()));
  if (rows < d_.nv) return std::numeric_limits<double>::infinity();
  const Eigen::MatrixXd J = data.J.topRows(rows);
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(J);
  const auto& s = svd.singularValues();
  const double smin = s[d_.nv - 1];
  return smin > 1e-12 * std::max(s[0], 1e-300) ? s[0] / smin : std::numeric_limits<double>::infinity();
}

void DescribedModel::check_mobility(DescribedData& data) const {
  placements(home_, data);
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(m_, d_.nv);
  closure_jacobian(data, J);
  Eigen::MatrixXd Jp(m_, passive_.size());
  for (std::size_t i = 0; i < passive_.size(); ++i) Jp.col(i) = J.col(passive_[i]);
  auto rank = [](const Eigen::MatrixXd& M) {
    if (M.size() == 0) return 0;
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(M);
    const auto& s = svd.singularValues();
    int r = 0;
    for (int i = 0; i < s.size(); ++i) r += s[i] > 1e-9 * std::max(1.0, s[0]);
    return r;
  };
  const int rank_all = rank(J);
  const int mobility = d_.nv - rank_all;
  if (mobility != num_actuators() || num_commanded() != num_actuators())
    throw Error(d_.yaml_path + ": mobility mismatch: the closures leave " + std::to_string(mobility) +
                " degrees of freedom at home (" + std::to_string(d_.nv) + " joint velocities, constraint rank " +
                std::to_string(rank_all) + "), the description has " + std::to_string(num_actuators()) +
                " actuated joints (name_mot) and " + std::to_string(num_commanded()) + " commanded coordinates");
  if (rank(Jp) != rank_all || static_cast<int>(passive_.size()) != rank_all)
    throw Error(d_.yaml_path + ": name_mot: the actuated joints do not determine the passive ones at home "
                "(the closures' Jacobian in the passive joints has rank " + std::to_string(rank(Jp)) + ", " +
                std::to_string(passive_.size()) + " passive joints)");
}

namespace {

DescribedBatch batch(const DescribedModel& model, const Eigen::Ref<const MatrixXdR>& in, bool forward) {
  const int k = forward ? model.num_actuators() : model.num_commanded();
  if (in.size() && in.cols() != k)
    throw Error(std::string(forward ? "actuators" : "poses") + ": expected N x " + std::to_string(k) + " values, got " +
                std::to_string(in.rows()) + " x " + std::to_string(in.cols()));
  const Eigen::Index n = in.size() ? in.rows() : 0;
  DescribedBatch b;
  b.poses.resize(n, model.num_commanded());
  b.actuators.resize(n, model.num_actuators());
  b.q.resize(n, model.nv());
  b.converged.assign(n, 0);
  DescribedData data = model.make_data();
  Eigen::VectorXd q(model.nv()), x(k);
  const auto& commanded = model.description().commanded;
  for (Eigen::Index i = 0; i < n; ++i) {
    x = in.row(i).transpose();
    q = model.home();
    const DescribedSolve s = forward ? model.fk(x, q, data) : model.ik(x, q, data);
    const Vec6 pose = model.tool_pose(data);
    for (int c = 0; c < model.num_commanded(); ++c) b.poses(i, c) = pose[commanded[c]];
    b.actuators.row(i) = model.actuators(q).transpose();
    b.q.row(i) = q.transpose();
    b.converged[i] = s.converged;
  }
  return b;
}

}  // namespace

DescribedBatch described_fk(const DescribedModel& model, const Eigen::Ref<const MatrixXdR>& actuators) {
  return batch(model, actuators, true);
}

DescribedBatch described_ik(const DescribedModel& model, const Eigen::Ref<const MatrixXdR>& poses) {
  return batch(model, poses, false);
}

DescribedModel load_described(const std::string& name_or_path, const std::string& closures_path) {
  return DescribedModel(read_description(resolve_mechanism(name_or_path), closures_path));
}

}  // namespace pdcal
