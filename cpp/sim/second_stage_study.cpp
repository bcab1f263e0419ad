// One case of the second-stage study (second_stage_study.hpp).
#include "pdcal/second_stage_study.hpp"

#include <chrono>

namespace pdcal {

PoseErrors check_compensation_nongeometric(const Mechanism& m, const SimulationResult& sim, const Compensator& comp,
                                           const Eigen::Isometry3d& cal_tracker_to_base, const MatrixXdR& tool_targets,
                                           const std::vector<std::string>& set, const std::vector<int>& config) {
  if (tool_targets.cols() != 6) throw Error("check compensation: expected N x 6 tool targets");
  const Eigen::Index n = tool_targets.rows();
  if (set.size() != static_cast<std::size_t>(n) || config.size() != static_cast<std::size_t>(n))
    throw Error("check compensation: expected one set and config label per target");
  NonGeometricMachine mach(m, sim.errors, sim.options.model, sim.options.nongeometric);
  Vec5 last;
  int dir[5] = {1, 1, 1, 1, 1};
  for (int k = 0; k < 5; ++k) last[k] = m.nominal().q_lo[k];
  // The campaign's clock: each identification move at its time, each target at the time of
  // the simulated pose with its set and configuration (the verification ran after the
  // identification), or one configuration after the last.
  const double step_s = campaign_seconds_per_config(sim.options);
  double clock_s = 0;
  for (const TruthPose& tp : sim.poses) {  // the identification campaign, as it was run
    if (tp.set != "identify") continue;
    clock_s = tp.time_s;
    mach.set_clock_s(clock_s);
    mach.move(tp.q, &tp.approach, "replay", &tp.X);
    last = tp.q;
    for (int k = 0; k < 5; ++k) dir[k] = tp.approach[k];
  }
  const Eigen::Isometry3d M = cal_tracker_to_base * sim.options.tracker_pose_in_base.inverse();
  MatrixXdR reached(n, 6);
  for (Eigen::Index i = 0; i < n; ++i) {
    const std::string what = "check compensation: " + set[i] + " configuration " + std::to_string(config[i]);
    const Vec5 target = tool_targets.block<1, 5>(i, 0).transpose();
    // the approach of the move: from the last command towards the commands with the tables' mean
    CompensationDetail d0;
    KinStatus st = comp.solve(target, &d0);
    if (!st.ok()) throw Error(what + ": compensation: " + st.message());
    for (int k = 0; k < 5; ++k) dir[k] = approach_direction(d0.q[k], last[k], dir[k]);
    CompensationDetail d;
    st = comp.solve(target, &d, dir);
    if (!st.ok()) throw Error(what + ": compensation: " + st.message());
    clock_s += step_s;
    for (const TruthPose& tp : sim.poses)
      if (tp.set == set[i] && tp.config == config[i]) clock_s = tp.time_s;
    mach.set_clock_s(clock_s);
    const NonGeometricMachine::Move mv = mach.move(d.q, nullptr, what, &d.X);
    last = d.q;
    for (int k = 0; k < 5; ++k) dir[k] = mv.approach[k];
    Vec3 P;
    Mat3 R;
    tool_pose_in_base(mach.kinematics().geometry(), mv.X.data(), &P, &R);
    reached.block<1, 3>(i, 0) = (M * P).transpose();
    reached.block<1, 3>(i, 3) = euler_xyz(Mat3(M.linear() * R)).transpose();
  }
  return tool_pose_errors(reached, tool_targets, set, config);
}

SecondStageCase run_second_stage_case(const Mechanism& m, const SimulationResult& sim, const IdentifyOptions& io,
                                      const SecondStageOptions& so) {
  SecondStageCase r;
  auto t0 = std::chrono::steady_clock::now();
  r.calibration = identify(m, sim.table, io);
  auto t1 = std::chrono::steady_clock::now();
  r.identify_time_s = std::chrono::duration<double>(t1 - t0).count();
  SecondStageOptions ot = so, of = so, ob = so;
  ot.field = false;
  of.tables = false;
  ob.tables = ob.field = true;
  r.tables_fit = fit_second_stage(m, r.calibration, sim.table, ot);
  r.field_fit = fit_second_stage(m, r.calibration, sim.table, of);
  r.both_fit = fit_second_stage(m, r.calibration, sim.table, ob);
  r.fit_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
  r.before = sim.before;
  MatrixXdR targets(0, 6);
  std::vector<std::string> set;
  std::vector<int> config;
  for (const TruthPose& p : sim.poses)
    if (p.set == "verify") {
      targets.conservativeResize(targets.rows() + 1, 6);
      targets.row(targets.rows() - 1) = p.target_tool.transpose();
      set.push_back(p.set);
      config.push_back(p.config);
    }
  CompensationOptions co;
  co.check_limits = false;  // the study measures accuracy; strokes are checked by the simulation
  auto run = [&](const SecondStage& st) {
    Calibration c = r.calibration;
    c.second_stage = st;
    return check_compensation_nongeometric(m, sim, Compensator(m, c, co), c.tracker_to_base, targets, set, config);
  };
  r.geometric = run(SecondStage{});
  r.tables = run(r.tables_fit.stage);
  r.field = run(r.field_fit.stage);
  r.both = run(r.both_fit.stage);
  r.calibration.second_stage = r.both_fit.stage;
  return r;
}

}  // namespace pdcal
