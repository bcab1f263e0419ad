// The accuracy study of a described mechanism: pdcal/described_study.hpp.
#include "pdcal/described_study.hpp"

#include <cstdio>
#include <nlohmann/json.hpp>
#include <sstream>

#include "pdcal/described_errors.hpp"
#include "pdcal/rotation.hpp"

namespace pdcal {

DescribedStudyCase described_study_case(const DescribedModel& nominal, const DescribedSimulation& sim,
                                        const DescribedIdentifyOptions& io) {
  DescribedStudyCase out;
  out.seed = sim.options.seed;
  out.before_mm = sim.verify_before.mean_position_mm;
  out.calibration = identify_described(nominal, sim.table, io, &out.report);
  out.predicted_mm = out.calibration.predicted_verify_position_mm;
  const Description& d = nominal.description();
  const DescribedModel truth(apply_described_errors(d, sim.errors)), identified(apply_described_errors(d, out.calibration.errors));
  DescribedData dt = truth.make_data(), di = identified.make_data();
  // true base -> tracker -> the calibration's base
  const Eigen::Isometry3d to_cal = out.calibration.tracker_to_base * sim.options.tracker_pose_in_base.inverse();
  double sum = 0;
  int n = 0;
  for (std::size_t i = 0; i < sim.set.size(); ++i) {
    if (sim.set[i] != "verify") continue;
    const Eigen::VectorXd a = sim.actuators.row(static_cast<Eigen::Index>(i)).transpose();
    Eigen::VectorXd qt = nominal.home(), qi = nominal.home();
    DescribedData dn = nominal.make_data();
    Eigen::VectorXd q0 = nominal.home();
    nominal.ik(sim.targets.row(static_cast<Eigen::Index>(i)).transpose(), q0, dn);
    qt = q0;
    qi = q0;
    if (!truth.fk(a, qt, dt).converged || !identified.fk(a, qi, di).converged)
      throw Error("study: verify configuration " + std::to_string(sim.config[i]) + ": FK fails on the true or the identified machine");
    truth.placements(qt, dt);
    identified.placements(qi, di);
    const Vec3 at = d.reflectors.size() >= 3 ? Vec3::Zero() : d.reflectors[0];  // the verification's point
    const Vec3 y = to_cal * (dt.oMl[d.tool_link] * at);
    const Vec3 p = di.oMl[d.tool_link] * at;
    double s2 = 0;
    for (int c : d.commanded)
      if (c < 3) s2 += (p[c] - y[c]) * (p[c] - y[c]);
    sum += std::sqrt(s2);
    ++n;
  }
  out.verify_mm = n ? sum / n : 0;
  return out;
}

namespace {

// The verification's point of a pose (commanded coordinates, the rest from `full`): the tool pose's
// commanded coordinates, or the first reflector's position with fewer than three reflectors.
Eigen::VectorXd point_of(const Description& d, const Eigen::Isometry3d& tool) {
  if (d.reflectors.size() < 3) return tool * d.reflectors[0];
  Vec6 x;
  x << tool.translation(), euler_xyz<double>(tool.linear());
  Eigen::VectorXd v(static_cast<Eigen::Index>(d.commanded.size()));
  for (std::size_t i = 0; i < d.commanded.size(); ++i) v[static_cast<Eigen::Index>(i)] = x[d.commanded[i]];
  return v;
}

void point_error(const Description& d, const Eigen::VectorXd& a, const Eigen::VectorXd& b, double* dp, double* dom) {
  if (d.reflectors.size() >= 3) return described_pose_error(d, a, b, dp, dom);
  double s2 = 0;
  for (int c : d.commanded)
    if (c < 3) s2 += (a[c] - b[c]) * (a[c] - b[c]);
  *dp = std::sqrt(s2);
  *dom = 0;
}

}  // namespace

DescribedCompensationCheck described_compensation_check(const DescribedModel& nominal, const DescribedSimulation& sim,
                                                        const DescribedCalibration& c, const std::string& set) {
  const Description& d = nominal.description();
  DescribedCompensator comp(nominal, c, "calibration");
  const DescribedModel truth(apply_described_errors(d, sim.errors));
  DescribedData dt = truth.make_data(), dn = nominal.make_data();
  const Eigen::Isometry3d to_cal = c.tracker_to_base * sim.options.tracker_pose_in_base.inverse();
  DescribedCompensationCheck out;
  for (std::size_t i = 0; i < sim.set.size(); ++i) {
    if (sim.set[i] != set) continue;
    const Eigen::Index r = static_cast<Eigen::Index>(i);
    const std::string what = "compensation check: " + set + " configuration " + std::to_string(sim.config[i]);
    const Eigen::VectorXd target = sim.targets.row(r).transpose();
    Eigen::VectorXd qn = nominal.home();
    if (!nominal.ik(target, qn, dn).converged) throw Error(what + ": the nominal IK does not reach it");
    nominal.placements(qn, dn);
    const Eigen::VectorXd want = point_of(d, dn.oMl[d.tool_link]);  // the target's point
    Eigen::VectorXd a(nominal.num_actuators());
    comp.reset();  // from home: the targets are far apart (a controller's moves seed from the last)
    const KinStatus st = comp.solve(target.data(), a.data());
    if (!st.ok()) throw Error(what + ": compensation: " + st.message());
    double b_p = 0, b_o = 0, a_p = 0, a_o = 0;
    for (int pass = 0; pass < 2; ++pass) {  // the nominal commands, then the compensated ones
      Eigen::VectorXd q = qn;
      const Eigen::VectorXd cmd = pass == 0 ? Eigen::VectorXd(sim.actuators.row(r).transpose()) : a;
      if (!truth.fk(cmd, q, dt).converged) throw Error(what + ": the true machine's FK fails");
      truth.placements(q, dt);
      const Eigen::Isometry3d tool = pass == 0 ? dt.oMl[d.tool_link] : to_cal * dt.oMl[d.tool_link];
      point_error(d, point_of(d, tool), want, pass == 0 ? &b_p : &a_p, pass == 0 ? &b_o : &a_o);
    }
    out.config.push_back(sim.config[i]);
    out.before_mm.push_back(b_p);
    out.before_deg.push_back(b_o);
    out.after_mm.push_back(a_p);
    out.after_deg.push_back(a_o);
  }
  out.before = described_error_stats(out.before_mm, out.before_deg);
  out.after = described_error_stats(out.after_mm, out.after_deg);
  return out;
}

DescribedStudy run_described_study(const DescribedModel& nominal, const DescribedStudyOptions& o) {
  if (o.seeds < 1) throw Error("study: seeds must be >= 1, got " + std::to_string(o.seeds));
  const Description& d = nominal.description();
  const Eigen::VectorXd tol = o.tolerance.size() ? o.tolerance : default_described_tolerances(nominal, o.error_set);
  DescribedStudy s;
  s.mechanism = d.name;
  for (int k = 0; k < o.seeds; ++k) {
    const std::uint64_t seed = o.first_seed + static_cast<std::uint64_t>(k);
    const int n_rand = (o.identify.rows() ? 0 : o.n_identify) + o.n_verify;
    const Eigen::MatrixXd rnd = random_described_configurations(nominal, n_rand, seed);
    const Eigen::MatrixXd id = o.identify.rows() ? o.identify : Eigen::MatrixXd(rnd.topRows(o.n_identify));
    DescribedSimulationOptions so = o.simulation;
    so.seed = seed;
    const DescribedSimulation sim = simulate_described(nominal, random_described_errors(tol, seed), id,
                                                       rnd.bottomRows(o.n_verify), so);
    DescribedIdentifyOptions io = o.identification;
    io.error_set = o.error_set;
    s.cases.push_back(described_study_case(nominal, sim, io));
    s.mean_before_mm += s.cases.back().before_mm / o.seeds;
    s.mean_verify_mm += s.cases.back().verify_mm / o.seeds;
    s.mean_predicted_mm += s.cases.back().predicted_mm / o.seeds;
  }
  s.ratio = s.mean_predicted_mm > 0 ? s.mean_verify_mm / s.mean_predicted_mm : 0;
  return s;
}

std::string described_study_summary(const DescribedStudy& s) {
  char buf[300];
  std::snprintf(buf, sizeof buf,
                "study of %s over %zu seeds: mean verify-set position error %.4f mm before, %.4f mm after calibration "
                "(judged on the true machine); the covariance predicts %.4f mm (ratio %.3f)\n",
                s.mechanism.c_str(), s.cases.size(), s.mean_before_mm, s.mean_verify_mm, s.mean_predicted_mm, s.ratio);
  return buf;
}

std::string described_study_to_json(const DescribedStudy& s) {
  nlohmann::ordered_json j;
  j["mechanism"] = s.mechanism;
  j["seeds"] = s.cases.size();
  j["mean_before_mm"] = s.mean_before_mm;
  j["mean_verify_mm"] = s.mean_verify_mm;
  j["mean_predicted_mm"] = s.mean_predicted_mm;
  j["ratio"] = s.ratio;
  nlohmann::ordered_json cases = nlohmann::ordered_json::array();
  for (const DescribedStudyCase& c : s.cases)
    cases.push_back({{"seed", c.seed}, {"before_mm", c.before_mm}, {"verify_mm", c.verify_mm}, {"predicted_mm", c.predicted_mm},
                     {"identified", c.calibration.identified_names().size()}, {"time_s", c.report.time_s}});
  j["cases"] = cases;
  return j.dump(1) + "\n";
}

}  // namespace pdcal
