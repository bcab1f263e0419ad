// The virtual prototype of a described mechanism: pdcal/described_simulation.hpp.
#include "pdcal/described_simulation.hpp"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "core/json.hpp"
#include "core/random.hpp"
#include "pdcal/described_errors.hpp"

namespace pdcal {

namespace {

void check_inputs(const DescribedModel& m, const Eigen::VectorXd& errors, const Eigen::MatrixXd& identify,
                  const Eigen::MatrixXd& verify, const DescribedSimulationOptions& o) {
  const Eigen::Index c = m.num_commanded();
  if ((identify.rows() > 0 && identify.cols() != c) || (verify.rows() > 0 && verify.cols() != c))
    throw Error("simulate: targets must have " + std::to_string(c) + " columns (" + m.description().name +
                "'s commanded coordinates)");
  if (identify.rows() == 0) throw Error("simulate: no identification configurations");
  if (errors.size() != static_cast<Eigen::Index>(described_errors(m.description()).size()) || !errors.allFinite())
    throw Error("simulate: the errors must be " + std::to_string(described_errors(m.description()).size()) +
                " finite values (described_errors)");
  if (o.repeats < 1 || o.repeats > 100000) throw Error("simulate: repeats must be in 1..100000, got " + std::to_string(o.repeats));
  validate_tracker_noise(o.tracker, "simulate: tracker noise");
  if (o.noise == NoiseKind::Pose) throw Error("simulate: --noise pose is the reference mechanism's; a described mechanism takes none or point");

  if (!o.tracker_pose_in_base.matrix().allFinite()) throw Error("simulate: the tracker pose is not finite");
  if (!(o.missing_fraction >= 0 && o.missing_fraction < 1))
    throw Error("simulate: missing fraction must be in [0, 1), got " + format_double(o.missing_fraction));
  if (o.outliers < 0 || !(o.outlier_mm >= 0) || !std::isfinite(o.outlier_mm))
    throw Error("simulate: outliers must be >= 0 and outlier_mm finite and >= 0");
  if (!(o.seconds_per_config >= 0 && o.seconds_per_config < 1e9) || !(o.seconds_per_repeat >= 0 && o.seconds_per_repeat < 1e9))
    throw Error("simulate: the campaign clock's steps must be finite and >= 0 seconds");
  if (!o.drift_translation_mm_per_h.allFinite() || !o.drift_rotation_rad_per_h.allFinite())
    throw Error("simulate: the tracker's drift rates must be finite");
  if (o.drift_check_every < 0) throw Error("simulate: drift checks every K configurations: K must be >= 0");
  if (!o.actuator_errors.empty() && static_cast<int>(o.actuator_errors.size()) != m.num_actuators())
    throw Error("simulate: actuator errors: expected one per actuated joint (" + std::to_string(m.num_actuators()) +
                "), got " + std::to_string(o.actuator_errors.size()));
  for (std::size_t i = 0; i < o.actuator_errors.size(); ++i) {
    const DescribedActuatorError& e = o.actuator_errors[i];
    if (!std::isfinite(e.scale_ppm) || !std::isfinite(e.amplitude) || !std::isfinite(e.phase_rad) || !(e.period >= 0) ||
        !std::isfinite(e.period) || !(e.backlash >= 0) || !std::isfinite(e.backlash))
      throw Error("simulate: actuator errors of " + actuator_column(m.description(), static_cast<int>(i)) +
                  ": expected finite values, period and backlash >= 0");
  }
}

// The readings the machine's joints take: a + e(a, dir), the directions moved on from dir/last.
Eigen::VectorXd moved(const Description& d, const std::vector<DescribedActuatorError>& ae, const Eigen::VectorXd& a,
                      Eigen::VectorXd& last, Eigen::VectorXi& dir) {
  described_approach_move(static_cast<int>(a.size()), a.data(), last.data(), dir.data());
  Eigen::VectorXd t = a;
  for (std::size_t i = 0; i < ae.size(); ++i) {
    const auto& l = d.actuator_limits[i];
    t[static_cast<Eigen::Index>(i)] += described_actuator_error(ae[i], a[static_cast<Eigen::Index>(i)], l[0], dir[static_cast<Eigen::Index>(i)]);
  }
  return t;
}

// The commanded coordinates of a full tool pose.
Eigen::VectorXd commanded_of(const Description& d, const Vec6& x) {
  Eigen::VectorXd v(static_cast<Eigen::Index>(d.commanded.size()));
  for (std::size_t i = 0; i < d.commanded.size(); ++i) v[static_cast<Eigen::Index>(i)] = x[d.commanded[i]];
  return v;
}

bool within_limits(const Description& d, const Eigen::VectorXd& a, int* which) {
  for (std::size_t i = 0; i < d.actuator_limits.size(); ++i) {
    const auto& l = d.actuator_limits[i];
    if (l[0] == 0 && l[1] == 0) continue;
    if (a[static_cast<Eigen::Index>(i)] < l[0] - 1e-9 || a[static_cast<Eigen::Index>(i)] > l[1] + 1e-9) {
      *which = static_cast<int>(i);
      return false;
    }
  }
  return true;
}

void spoil(const DescribedSimulationOptions& o, DescribedSimulation* s) {
  if (o.missing_fraction <= 0 && o.outliers <= 0) return;
  Rng rng(o.seed, 3);
  std::vector<std::size_t> rows;
  for (std::size_t i = 0; i < s->table.rows.size(); ++i)
    if (s->table.rows[i].set == "identify") rows.push_back(i);
  const std::uint64_t K = static_cast<std::uint64_t>(s->table.rows.front().points.cols()), n = K * rows.size();
  if (o.outliers > 0) {
    if (static_cast<std::uint64_t>(o.outliers) > n)
      throw Error("simulate: --outliers " + std::to_string(o.outliers) + " exceeds the identify points");
    for (std::uint64_t idx : distinct_indices(rng, o.outliers, n, IndexDraw::Exact)) {
      DescribedMeasurementRow& r = s->table.rows[rows[idx / K]];
      const Vec3 dir(rng.normal(), rng.normal(), rng.normal());
      r.points.col(static_cast<Eigen::Index>(idx % K)) += o.outlier_mm * dir.normalized();
      s->outliers.push_back("identify config " + std::to_string(r.config) + " repeat " + std::to_string(r.repeat) +
                            " reflector " + std::to_string(idx % K + 1));
    }
  }
  for (std::size_t i : rows)
    for (Eigen::Index k = 0; k < static_cast<Eigen::Index>(K); ++k)
      if (o.missing_fraction > 0 && rng.uniform() < o.missing_fraction) {
        s->table.rows[i].points.col(k).setConstant(std::nan(""));
        ++s->n_missing;
      }
}

}  // namespace

double described_actuator_error(const DescribedActuatorError& e, double a, double lower, int dir) {
  double v = e.period > 0 ? lead_screw_error(e.scale_ppm * 1e-3, e.amplitude, e.period, e.phase_rad, a, a - lower)
                          : lead_screw_error(e.scale_ppm * 1e-3, 0, 1, 0, a, a - lower);
  v -= dir * 0.5 * e.backlash;
  return v;
}

std::vector<DescribedActuatorError> described_actuator_errors_from_json(const Description& d, const std::string& text,
                                                                        const std::string& source) {
  const nlohmann::ordered_json j = parse_json(text, source);
  const JsonReader rd{source};
  rd.only(j, "", {"actuators"});
  const auto& acts = rd.at(j, "actuators", "");
  if (!acts.is_object()) rd.fail("actuators", "expected an object keyed by actuator column (<joint>_mm, <joint>_deg)");
  std::vector<DescribedActuatorError> out(d.actuated.size());
  std::vector<std::string> cols;
  for (std::size_t i = 0; i < d.actuated.size(); ++i) cols.push_back(actuator_column(d, static_cast<int>(i)));
  for (auto it = acts.begin(); it != acts.end(); ++it) {
    const std::string k = JsonReader::child("actuators", it.key());
    const auto at = std::find(cols.begin(), cols.end(), it.key());
    if (at == cols.end()) rd.fail(k, "not one of " + d.name + "'s actuators (" + cols.front() + " ... " + cols.back() + ")");
    const bool deg = it.key().size() > 4 && it.key().compare(it.key().size() - 4, 4, "_deg") == 0;
    const double u = deg ? kDeg : 1.0;  // file -> engine units
    rd.only(it.value(), k, {"scale_ppm", "amplitude", "period", "phase_deg", "backlash"});
    DescribedActuatorError& e = out[static_cast<std::size_t>(at - cols.begin())];
    const auto num = [&](const char* name, double lo, double hi) {
      return it.value().contains(name) ? rd.num(it.value()[name], JsonReader::child(k, name), lo, hi) : 0.0;
    };
    e.scale_ppm = num("scale_ppm", -1e5, 1e5);
    e.amplitude = num("amplitude", -1e3, 1e3) * u;
    e.period = num("period", 0, 1e6) * u;
    e.phase_rad = num("phase_deg", -360, 360) * kDeg;
    e.backlash = num("backlash", 0, 1e3) * u;
  }
  return out;
}

Eigen::MatrixXd described_machine_reached(const DescribedModel& truth, const std::vector<DescribedActuatorError>& ae,
                                          const Eigen::MatrixXd& readings) {
  const Description& d = truth.description();
  DescribedData data = truth.make_data();
  Eigen::VectorXd last(truth.num_actuators());
  Eigen::VectorXi dir(truth.num_actuators());
  described_approach_start(d, last.data(), dir.data());
  Eigen::MatrixXd out(readings.rows(), truth.num_commanded());
  Eigen::VectorXd q = truth.home();
  for (Eigen::Index i = 0; i < readings.rows(); ++i) {
    const Eigen::VectorXd a = moved(d, ae, readings.row(i).transpose(), last, dir);
    q = truth.home();
    if (!truth.fk(a, q, data).converged)
      throw Error("machine: row " + std::to_string(i + 1) + ": the forward kinematics does not converge");
    truth.placements(q, data);
    out.row(i) = commanded_of(d, truth.tool_pose(data)).transpose();
  }
  return out;
}

Eigen::MatrixXd random_described_configurations(const DescribedModel& m, int n, std::uint64_t seed) {
  if (n < 0) throw Error("random configurations: n must be >= 0, got " + std::to_string(n));
  Eigen::MatrixXd used;
  const std::vector<Eigen::VectorXd> qs = described_configurations(m, Eigen::MatrixXd(), n, static_cast<unsigned>(seed), &used);
  if (static_cast<int>(qs.size()) < n)
    throw Error("random configurations: " + m.description().name + "'s workspace grid has " + std::to_string(qs.size()) +
                " reachable configurations, fewer than " + std::to_string(n));
  return used;
}

Eigen::VectorXd default_described_tolerances(const DescribedModel& m, const std::string& error_set) {
  const Description& d = m.description();
  const std::vector<DescribedError> errors = described_errors(d);
  DescribedData data = m.make_data();
  const std::vector<int> breaks = described_error_jacobian(m, m.home(), data).breaks_closure;
  Eigen::VectorXd t = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(errors.size()));
  for (int i : described_error_set(d, error_set.empty() ? "full" : error_set)) {
    const DescribedError& e = errors[static_cast<std::size_t>(i)];
    if (e.rotation() || std::find(breaks.begin(), breaks.end(), i) != breaks.end()) continue;
    t[i] = e.angular ? 0.02 * kDeg : 0.2;
  }
  return t;
}

Eigen::VectorXd random_described_errors(const Eigen::VectorXd& tolerance, std::uint64_t seed) {
  Rng rng(seed, 2);
  Eigen::VectorXd e(tolerance.size());
  for (Eigen::Index i = 0; i < e.size(); ++i) e[i] = tolerance[i] * (2 * rng.uniform() - 1);
  return e;
}

namespace {

// One campaign: the nominal IK gives the readings, the true machine's FK where they take it, the
// tracker sees its reflectors with noise (stream 1) and drift, the clock advances.
class Campaign {
 public:
  Campaign(const DescribedModel& nominal, const DescribedModel& truth, const DescribedSimulationOptions& o)
      : nominal_(nominal), truth_(truth), o_(o), dn_(nominal.make_data()), dt_(truth.make_data()),
        base_to_tracker_(o.tracker_pose_in_base.inverse()), rng_(o.seed, 1), last_(nominal.num_actuators()),
        dir_(nominal.num_actuators()) {
    described_approach_start(nominal.description(), last_.data(), dir_.data());
  }
  // Measures `target` (commanded coordinates) repeats times; returns the reached pose and the readings.
  void measure(const std::string& set, int config, const Eigen::VectorXd& target, DescribedSimulation* s,
               Eigen::VectorXd* reached, Eigen::VectorXd* a) {
    const Description& d = nominal_.description();
    const std::string what = "simulate: " + set + " configuration " + std::to_string(config);
    Eigen::VectorXd q = nominal_.home();
    if (!nominal_.ik(target, q, dn_).converged) throw Error(what + ": the nominal inverse kinematics does not reach it");
    *a = nominal_.actuators(q);
    int bad = -1;
    if (!within_limits(d, *a, &bad)) throw Error(what + ": " + actuator_column(d, bad) + " is outside its limits");
    const Eigen::VectorXd a_true = moved(d, o_.actuator_errors, *a, last_, dir_);  // the joints' own errors
    if (!truth_.fk(a_true, q, dt_).converged) throw Error(what + ": the true machine's forward kinematics does not converge");
    truth_.placements(q, dt_);
    *reached = commanded_of(d, truth_.tool_pose(dt_));
    const Eigen::Isometry3d& T = dt_.oMl[d.tool_link];
    const bool timed = o_.seconds_per_config > 0 || o_.seconds_per_repeat > 0;
    for (int r = 0; r < o_.repeats; ++r) {
      const double t = clock_s_ + r * o_.seconds_per_repeat;
      DescribedMeasurementRow row;
      row.set = set;
      row.config = config;
      row.repeat = r;
      row.target = target;
      row.actuators = *a;
      row.time_s = timed ? t : -1;
      row.points.resize(3, static_cast<Eigen::Index>(d.reflectors.size()));
      for (std::size_t k = 0; k < d.reflectors.size(); ++k) {
        Vec3 x = base_to_tracker_ * (T * d.reflectors[k]);
        x += (t / 3600.0) * (o_.drift_rotation_rad_per_h.cross(x) + o_.drift_translation_mm_per_h);
        if (o_.noise == NoiseKind::Point) {
          Vec3 n;
          for (int c = 0; c < 3; ++c) n[c] = rng_.normal();
          x += o_.tracker.sqrt_covariance(x) * n;
        }
        row.points.col(static_cast<Eigen::Index>(k)) = x;
      }
      s->table.rows.push_back(std::move(row));
    }
    clock_s_ += (o_.repeats - 1) * o_.seconds_per_repeat + o_.seconds_per_config;
  }

 private:
  const DescribedModel& nominal_;
  const DescribedModel& truth_;
  const DescribedSimulationOptions& o_;
  DescribedData dn_, dt_;
  Eigen::Isometry3d base_to_tracker_;
  Rng rng_;
  Eigen::VectorXd last_;  // the actuators' last readings and directions (their backlash)
  Eigen::VectorXi dir_;
  double clock_s_ = 0;
};

}  // namespace

DescribedSimulation simulate_described(const DescribedModel& nominal, const Eigen::VectorXd& errors,
                                       const Eigen::MatrixXd& identify, const Eigen::MatrixXd& verify,
                                       const DescribedSimulationOptions& o) {
  check_inputs(nominal, errors, identify, verify, o);
  const Description& d = nominal.description();
  const DescribedModel truth = [&] {
    try {
      return DescribedModel(apply_described_errors(d, errors));
    } catch (const Error& e) {
      throw Error("simulate: the errors given do not leave " + d.name + "'s loops closable (an error a closure cannot "
                  "take up, or too large an error?): " + e.what());
    }
  }();
  const Eigen::Index N = identify.rows() + verify.rows();
  DescribedSimulation s;
  s.errors = errors;
  s.options = o;
  s.table.source = "simulation";
  s.targets.resize(N, nominal.num_commanded());
  s.reached.resize(N, nominal.num_commanded());
  s.actuators.resize(N, nominal.num_actuators());
  Campaign c(nominal, truth, o);
  const std::vector<int> checks = drift_check_positions(static_cast<int>(N), o.drift_check_every);
  DescribedData dh = nominal.make_data();
  nominal.placements(nominal.home(), dh);
  const Eigen::VectorXd home = commanded_of(d, nominal.tool_pose(dh));
  int n_checks = 0;
  Eigen::VectorXd reached, a;
  auto drift_check = [&](int run) {
    if (std::find(checks.begin(), checks.end(), run) != checks.end()) c.measure("drift", n_checks++, home, &s, &reached, &a);
  };
  std::vector<double> dp[2], dom[2];
  Eigen::VectorXd last(nominal.num_actuators());
  Eigen::VectorXi dir(nominal.num_actuators());
  described_approach_start(d, last.data(), dir.data());
  for (Eigen::Index i = 0; i < N; ++i) {
    const bool id = i < identify.rows();
    const int config = static_cast<int>(id ? i : i - identify.rows());
    const Eigen::VectorXd target = id ? identify.row(i).transpose() : verify.row(i - identify.rows()).transpose();
    drift_check(static_cast<int>(i));
    c.measure(id ? "identify" : "verify", config, target, &s, &reached, &a);
    s.targets.row(i) = target.transpose();
    s.reached.row(i) = reached.transpose();
    s.actuators.row(i) = a.transpose();
    s.set.push_back(id ? "identify" : "verify");
    s.config.push_back(config);
    double e_p = 0, e_o = 0;
    described_pose_error(d, reached, target, &e_p, &e_o);
    dp[id ? 0 : 1].push_back(e_p);
    dom[id ? 0 : 1].push_back(e_o);
  }
  drift_check(static_cast<int>(N));
  s.identify_before = described_error_stats(dp[0], dom[0]);
  s.verify_before = described_error_stats(dp[1], dom[1]);
  spoil(o, &s);
  return s;
}

std::string described_truth_to_json(const DescribedModel& nominal, const DescribedSimulation& s) {
  const Description& d = nominal.description();
  using json = nlohmann::ordered_json;
  json j;
  j["format"] = "pdcal-described-truth";
  const DescriptionFingerprint f = description_fingerprint(d);
  j["mechanism"] = {{"name", f.name}, {"urdf_sha256", f.urdf_sha256}, {"yaml_sha256", f.yaml_sha256}};
  j["seed"] = s.options.seed;
  j["noise"] = to_string(s.options.noise);
  j["noise_model"] = parse_json(tracker_noise_json(s.options.tracker), "noise model");
  j["repeats"] = s.options.repeats;
  j["errors"] = parse_json(described_errors_to_json(d, s.errors), "errors")["errors"];
  j["tracker_pose_in_base"] = matrix_json(s.options.tracker_pose_in_base.matrix());
  std::vector<std::string> cols;
  for (int c : d.commanded) cols.push_back(pose_column(c));
  j["pose_columns"] = cols;
  json poses = json::array();
  for (Eigen::Index i = 0; i < s.targets.rows(); ++i) {
    std::vector<double> t, r;
    for (Eigen::Index k = 0; k < s.targets.cols(); ++k) {
      const double f2 = d.commanded[static_cast<std::size_t>(k)] >= 3 ? 1 / kDeg : 1.0;
      t.push_back(s.targets(i, k) * f2);
      r.push_back(s.reached(i, k) * f2);
    }
    poses.push_back({{"set", s.set[static_cast<std::size_t>(i)]}, {"config", s.config[static_cast<std::size_t>(i)]},
                     {"target", t}, {"reached", r}});
  }
  j["poses"] = poses;
  j["before"] = {{"identify_mean_position_mm", s.identify_before.mean_position_mm},
                 {"verify_mean_position_mm", s.verify_before.mean_position_mm}};
  return j.dump(1) + "\n";
}

}  // namespace pdcal
