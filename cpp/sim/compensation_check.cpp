// Commands a compensation on a simulated true machine and measures where the tool lands.
#include "pdcal/simulation.hpp"

namespace pdcal {

CompensationCheck check_compensation(const Mechanism& m, const TrueMachine& truth, const Compensator& comp,
                                     const Eigen::Isometry3d& cal_tracker_to_base, const MatrixXdR& tool_targets,
                                     const std::vector<std::string>& set, const std::vector<int>& config) {
  if (tool_targets.cols() != 6) throw Error("check compensation: expected N x 6 tool targets");
  KinematicsOptions ko;
  ko.model = truth.model;
  ko.check_limits = false;
  Kinematics k(m, truth.errors, ko);
  const Eigen::Isometry3d M = cal_tracker_to_base * truth.tracker_pose_in_base.inverse();
  const Eigen::Index n = tool_targets.rows();
  if (set.size() != static_cast<size_t>(n) || config.size() != static_cast<size_t>(n))
    throw Error("check compensation: expected one set and config label per target");
  CompensationCheck c;
  c.q.resize(n, 5);
  c.reached.resize(n, 6);
  for (Eigen::Index i = 0; i < n; ++i) {
    const std::string what = set[i] + " configuration " + std::to_string(config[i]);
    CompensationDetail d;
    KinStatus st = comp.solve(tool_targets.block<1, 5>(i, 0).transpose(), &d);
    if (!st.ok()) throw Error("check compensation: " + what + ": compensation: " + st.message());
    Kinematics::FkResult fr;
    st = k.fk_solve(d.q, &d.X, &fr);
    if (!st.ok()) throw Error("check compensation: " + what + ": forward kinematics of the true machine: " + st.message());
    Vec3 P;
    Mat3 R;
    tool_pose_in_base(k.geometry(), fr.X.data(), &P, &R);
    const Vec3 Pc = M * P;
    const Mat3 Rc = M.linear() * R;
    c.q.row(i) = d.q.transpose();
    c.reached.block<1, 3>(i, 0) = Pc.transpose();
    c.reached.block<1, 3>(i, 3) = euler_xyz(Rc).transpose();
  }
  c.errors = tool_pose_errors(c.reached, tool_targets, set, config);
  return c;
}

}  // namespace pdcal
