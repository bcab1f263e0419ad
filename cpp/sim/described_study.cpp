// The accuracy study of a described mechanism: pdcal/described_study.hpp.
#include "pdcal/described_study.hpp"

#include <cstdio>
#include <nlohmann/json.hpp>
#include <sstream>

#include "pdcal/described_errors.hpp"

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
