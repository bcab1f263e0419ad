#include "app/commands_campaign.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

#include "app/commands_described.hpp"
#include "app/commands.hpp"
#include "core/table.hpp"
#include "pdcal/described_compensation.hpp"
#include "plan/space_filling.hpp"

namespace pdcal {

namespace {
// The targets of a CSV and, when asked, its approach column (per kept row); a plan's
// drift_check rows are left out, and their spacing (the K of `plan --drift-check-every`) goes
// to *every when given.
MatrixXdR read_targets(const std::string& path, int* every = nullptr, std::vector<int>* approach = nullptr) {
  Table t = read_table(path);
  if (t.data.rows() == 0) throw Error(path + ": no data rows");
  const std::vector<int> ap = approach ? read_plan_approach(t) : std::vector<int>{};
  const MatrixXdR all = table_columns(t, pose5_columns());
  std::vector<Eigen::Index> keep, checks;
  const int dc = t.column("drift_check");
  for (Eigen::Index i = 0; i < all.rows(); ++i) (dc >= 0 && t.data(i, dc) != 0 ? checks : keep).push_back(i);
  if (every && checks.size() >= 2) *every = static_cast<int>(checks[1] - checks[0] - 1);
  MatrixXdR out(static_cast<Eigen::Index>(keep.size()), 5);
  for (std::size_t k = 0; k < keep.size(); ++k) out.row(static_cast<Eigen::Index>(k)) = all.row(keep[k]);
  if (approach) {
    approach->clear();
    if (!ap.empty())
      for (Eigen::Index i : keep) approach->push_back(ap[static_cast<std::size_t>(i)]);
  }
  return out;
}
// "x,y,z" -> the vector times scale; empty -> zero.
Vec3 parse_vec3(const std::string& text, const std::string& flag, double scale) {
  if (text.empty()) return Vec3::Zero();
  const std::vector<CsvLine> l = csv_lines(text);
  if (l.size() != 1 || l[0].fields.size() != 3) throw Error(flag + ": expected x,y,z, got '" + text + "'");
  Vec3 v;
  for (int k = 0; k < 3; ++k) {
    try {
      std::size_t used = 0;
      v[k] = std::stod(l[0].fields[static_cast<std::size_t>(k)], &used) * scale;
      if (used != l[0].fields[static_cast<std::size_t>(k)].size()) throw std::invalid_argument("");
    } catch (const std::exception&) {
      throw Error(flag + ": '" + l[0].fields[static_cast<std::size_t>(k)] + "' is not a number");
    }
  }
  return v;
}
double mean(const Eigen::VectorXd& v) { return v.size() ? v.mean() : 0.0; }
double maxv(const Eigen::VectorXd& v) { return v.size() ? v.maxCoeff() : 0.0; }
}  // namespace

SimulationResult simulate_from_command(const CommonOptions& o, const SimulateCommand& c) {
  if (c.seed > std::numeric_limits<unsigned>::max())
    throw Error("--seed: must be in 0.." + std::to_string(std::numeric_limits<unsigned>::max()));
  if (c.identify.empty() && c.n_identify < 1) throw Error("--n-identify: must be >= 1, got " + std::to_string(c.n_identify));
  if (c.verify.empty() && c.n_verify < 0) throw Error("--n-verify: must be >= 0, got " + std::to_string(c.n_verify));
  if (c.repeats < 1 || c.repeats > 1000) throw Error("--repeats: must be in 1..1000, got " + std::to_string(c.repeats));
  Mechanism m = load_mechanism(o);
  SimulationOptions so;
  so.model = structural_model_from_string(o.model);
  so.noise = noise_kind_from_string(c.noise);
  so.tracker = c.tracker;
  so.tracker.kind = noise_model_from_string(c.noise_model);
  so.missing_fraction = c.missing_fraction;
  so.outliers = c.outliers;
  so.outlier_mm = c.outlier_mm;
  so.pose_sigma_mm = c.pose_sigma_mm;
  so.pose_sigma_rad = c.pose_sigma_deg * kDeg;
  so.repeats = c.repeats;
  so.seed = c.seed;
  if (!c.tracker_pose.empty()) so.tracker_pose_in_base = parse_tracker_pose(c.tracker_pose);
  so.drift_translation_mm_per_h = parse_vec3(c.drift_mm_per_h, "--drift-mm-per-h", 1.0);
  so.drift_rotation_rad_per_h = parse_vec3(c.drift_urad_per_h, "--drift-urad-per-h", 1e-6);
  if (!std::isnan(c.seconds_per_config)) so.seconds_per_config = c.seconds_per_config;
  so.seconds_per_repeat = c.seconds_per_repeat;
  if (!(std::isnan(c.seconds_per_config) || c.seconds_per_config >= 0) || !(c.seconds_per_repeat >= 0))
    throw Error("--seconds-per-config, --seconds-per-repeat: must be >= 0 seconds");
  if (!c.nongeometric.empty()) so.nongeometric = read_nongeometric(c.nongeometric);
  const ErrorVector e =
      o.errors.empty() ? scaled_random_errors(so.nongeometric, static_cast<unsigned>(c.seed)) : read_errors(o.errors);
  // random sets: drawn together so that they are distinct
  const int n_rand = (c.identify.empty() ? c.n_identify : 0) + (c.verify.empty() ? c.n_verify : 0);
  MatrixXdR rnd = random_grid_configurations(m, n_rand, c.seed);
  so.drift_check_every = c.drift_check_every;
  MatrixXdR id = c.identify.empty() ? MatrixXdR(rnd.topRows(c.n_identify))
                                    : read_targets(c.identify, c.drift_check_every ? nullptr : &so.drift_check_every,
                                                   &so.identify_approach);
  MatrixXdR ve = c.verify.empty() ? MatrixXdR(rnd.bottomRows(c.n_verify)) : read_targets(c.verify);
  return simulate_campaign(m, e, id, ve, so);
}

std::string command_simulate(const CommonOptions& o, const SimulateCommand& c) {
  if (is_description(o.mechanism)) return command_described_simulate(o, c);
  if (!c.tolerances.empty() || !c.error_set.empty())
    throw Error("simulate: --tolerances and --error-set belong to a described mechanism (--mechanism FILE.urdf or a shipped name)");
  if (c.output.empty()) throw Error("simulate: an output file (-o) is required");
  SimulationResult r = simulate_from_command(o, c);
  const std::string csv = format_measurements(r.table);
  const std::string truth = c.truth.empty() ? std::string() : truth_to_json(r);
  write_file_atomic(c.output, csv);
  if (!c.truth.empty()) write_file_atomic(c.truth, truth);
  std::ostringstream s;
  int n_id = 0, n_ve = 0;
  for (auto& p : r.poses) (p.set == "identify" ? n_id : n_ve)++;
  char buf[400];
  std::snprintf(buf, sizeof buf,
                "simulated %d identification + %d verification configurations x %d repeats (noise: %s)\n"
                "before calibration: mean position error %.4f mm (max %.4f), mean orientation error %.4f deg (max %.4f)\n",
                n_id, n_ve, r.options.repeats, to_string(r.options.noise).c_str(), mean(r.before.position_mm),
                maxv(r.before.position_mm), mean(r.before.orientation_deg), maxv(r.before.orientation_deg));
  s << buf;
  return s.str();
}

namespace {

// compensate on a described mechanism: the commanded coordinates' columns -> adds the actuator
// columns, on the machine of a described calibration made for that description.
void command_described_compensate(const CommonOptions& o, const CompensateCommand& c) {
  if (c.method != "model")
    throw Error("--method " + c.method + ": the reference mechanism's option; a described mechanism (" + o.mechanism +
                ") is compensated by the exact IK of its identified machine");
  const DescribedModel m = load_described_mechanism(o);
  DescribedCompensator comp(m, read_calibration_for(m, c.calibration), c.calibration);
  Table t = read_table(c.targets);
  if (t.data.rows() == 0) throw Error(c.targets + ": no data rows");
  const MatrixXdR T = table_columns(t, described_pose_columns(m));  // degrees in the file, radians here
  set_table_columns(&t, described_actuator_columns(m), comp.compensate_batch(T, c.targets));
  write_table(c.output, t);
}

}  // namespace

void command_compensate(const CommonOptions& o, const CompensateCommand& c) {
  if (c.calibration.empty()) throw Error("compensate: a calibration file (--calibration) is required");
  if (c.targets.empty()) throw Error("compensate: a targets file (--targets) is required");
  if (c.output.empty()) throw Error("compensate: an output file (-o) is required");
  if (is_description(o.mechanism)) return command_described_compensate(o, c);
  if (!o.closures.empty()) load_mechanism(o);  // the error: closures belong to a description
  const std::string cal_text = read_file(c.calibration);
  if (is_described_calibration(cal_text))
    throw Error(c.calibration + ": a calibration of a described mechanism: give its description in --mechanism "
                "(a .urdf path or a shipped name)");
  CompensationOptions co;
  co.method = compensation_method_from_string(c.method);
  Calibration cal = calibration_from_json(cal_text, c.calibration);
  Mechanism m = !o.mechanism.empty()          ? Mechanism::from_file(o.mechanism)
                : !cal.mechanism_json.empty() ? Mechanism::from_json(cal.mechanism_json, c.calibration + ": mechanism")
                                              : Mechanism::reference();
  Table t = read_table(c.targets);
  if (t.data.rows() == 0) throw Error(c.targets + ": no data rows");
  MatrixXdR T = table_columns(t, tool_target_columns());
  Compensator comp(m, cal, co);
  MatrixXdR out(T.rows(), 6);
  for (Eigen::Index i = 0; i < T.rows(); ++i) {
    CompensationDetail d;
    KinStatus st = comp.solve(T.row(i).transpose(), &d);
    if (!st.ok())
      throw Error(c.targets + ": data row " + std::to_string(i + 1) + " (tool_x_mm=" + format_double(T(i, 0)) +
                  "): cannot compensate: " + st.message());
    out.block<1, 5>(i, 0) = d.q.transpose();
    out(i, 5) = d.gamma;
  }
  std::vector<std::string> cols = q_columns();
  cols.push_back("gamma_deg");
  set_table_columns(&t, cols, out);
  write_table(c.output, t);
}

StudyCaseResult run_study_case(const Mechanism& m, const SimulationResult& sim, const IdentifyOptions& io) {
  StudyCaseResult r;
  auto t0 = std::chrono::steady_clock::now();
  r.calibration = identify(m, sim.table, io);
  r.identify_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.before = sim.before;
  const Eigen::Index n = static_cast<Eigen::Index>(sim.poses.size());
  MatrixXdR targets(n, 6);
  std::vector<std::string> set;
  std::vector<int> config;
  for (Eigen::Index i = 0; i < n; ++i) {
    targets.row(i) = sim.poses[i].target_tool.transpose();
    set.push_back(sim.poses[i].set);
    config.push_back(sim.poses[i].config);
  }
  TrueMachine truth;
  truth.errors = sim.errors;
  truth.model = sim.options.model;
  truth.tracker_pose_in_base = sim.options.tracker_pose_in_base;
  CompensationOptions co;
  co.check_limits = false;  // the study measures accuracy; strokes are checked by the simulation
  co.method = CompensationMethod::Model;
  r.after_model = check_compensation(m, truth, Compensator(m, r.calibration, co), r.calibration.tracker_to_base, targets,
                                     set, config).errors;
  co.method = CompensationMethod::Paper;
  r.after_paper = check_compensation(m, truth, Compensator(m, r.calibration, co), r.calibration.tracker_to_base, targets,
                                     set, config).errors;
  return r;
}

}  // namespace pdcal
