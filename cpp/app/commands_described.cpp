// The campaign's commands on a described mechanism: app/commands_described.hpp.
#include "app/commands_described.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <sstream>

#include "core/table.hpp"
#include "pdcal/described_errors.hpp"
#include "pdcal/described_identifiability.hpp"

namespace pdcal {

namespace {

// The targets of a CSV: its commanded pose columns (a plan's other columns are left alone).
Eigen::MatrixXd read_described_targets(const DescribedModel& m, const std::string& path) {
  const Table t = read_table(path);
  if (t.data.rows() == 0) throw Error(path + ": no data rows");
  std::vector<std::string> cols;
  for (int c : m.description().commanded) cols.push_back(pose_column(c));
  return table_columns(t, cols);
}

}  // namespace

DescribedSimulation described_simulation_from_command(const DescribedModel& m, const CommonOptions& o,
                                                      const SimulateCommand& c) {
  if (c.seed > std::numeric_limits<unsigned>::max())
    throw Error("--seed: must be in 0.." + std::to_string(std::numeric_limits<unsigned>::max()));
  if (c.identify.empty() && c.n_identify < 1) throw Error("--n-identify: must be >= 1, got " + std::to_string(c.n_identify));
  if (c.verify.empty() && c.n_verify < 0) throw Error("--n-verify: must be >= 0, got " + std::to_string(c.n_verify));
  if (c.repeats < 1 || c.repeats > 1000) throw Error("--repeats: must be in 1..1000, got " + std::to_string(c.repeats));
  const Description& d = m.description();
  DescribedSimulationOptions so;
  so.noise = noise_kind_from_string(c.noise);
  so.tracker = c.tracker;
  so.tracker.kind = noise_model_from_string(c.noise_model);
  so.repeats = c.repeats;
  so.seed = c.seed;
  so.missing_fraction = c.missing_fraction;
  so.outliers = c.outliers;
  so.outlier_mm = c.outlier_mm;
  if (!c.tracker_pose.empty()) so.tracker_pose_in_base = parse_tracker_pose(c.tracker_pose);
  so.drift_translation_mm_per_h = parse_vec3(c.drift_mm_per_h, "--drift-mm-per-h", 1.0);
  so.drift_rotation_rad_per_h = parse_vec3(c.drift_urad_per_h, "--drift-urad-per-h", 1e-6);
  so.drift_check_every = c.drift_check_every;
  so.seconds_per_config = std::isnan(c.seconds_per_config) ? 0.0 : c.seconds_per_config;
  so.seconds_per_repeat = c.seconds_per_repeat;
  // --nongeometric on a description: its actuators' lead errors and backlash (a small JSON file)
  if (!c.nongeometric.empty()) so.actuator_errors = described_actuator_errors_from_json(d, read_file(c.nongeometric), c.nongeometric);
  Eigen::VectorXd e = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(described_errors(d).size()));
  if (!o.errors.empty()) e += read_described_errors(d, o.errors);
  if (!c.tolerances.empty())
    e += random_described_errors(read_described_tolerances(d, c.tolerances).sigma, c.seed);
  else if (o.errors.empty())
    e = random_described_errors(default_described_tolerances(m, c.error_set), c.seed);
  const int n_rand = (c.identify.empty() ? c.n_identify : 0) + (c.verify.empty() ? c.n_verify : 0);
  const Eigen::MatrixXd rnd = n_rand > 0 ? random_described_configurations(m, n_rand, c.seed) : Eigen::MatrixXd();
  const Eigen::MatrixXd id = c.identify.empty() ? Eigen::MatrixXd(rnd.topRows(c.n_identify)) : read_described_targets(m, c.identify);
  const Eigen::MatrixXd ve = c.verify.empty() ? Eigen::MatrixXd(rnd.bottomRows(c.n_verify)) : read_described_targets(m, c.verify);
  return simulate_described(m, e, id, ve, so);
}

std::string command_described_simulate(const CommonOptions& o, const SimulateCommand& c) {
  if (c.output.empty()) throw Error("simulate: an output file (-o) is required");
  const DescribedModel m = load_described_mechanism(o, true);
  const DescribedSimulation s = described_simulation_from_command(m, o, c);
  const std::string csv = format_described_measurements(m.description(), s.table);
  const std::string truth = c.truth.empty() ? std::string() : described_truth_to_json(m, s);
  write_file_atomic(c.output, csv);
  if (!c.truth.empty()) write_file_atomic(c.truth, truth);
  char buf[400];
  std::snprintf(buf, sizeof buf,
                "simulated %s: %d identification + %d verification configurations x %d repeats, %zu reflectors (noise: %s)\n"
                "before calibration: mean position error %.4f mm (max %.4f), mean orientation error %.4f deg (max %.4f)\n",
                m.description().name.c_str(), s.identify_before.n, s.verify_before.n, s.options.repeats,
                m.description().reflectors.size(), to_string(s.options.noise).c_str(),
                s.identify_before.mean_position_mm, s.identify_before.max_position_mm,
                s.identify_before.mean_orientation_deg, s.identify_before.max_orientation_deg);
  return buf;
}

DescribedIdentifyOptions described_identify_options(const DescribedModel& m, const CommonOptions& o,
                                                    const IdentifyCommandOptions& io) {
  const IdentifyCommandOptions dflt;
  const std::string mech = "identify --mechanism " + o.mechanism;
  if (io.method != "bundle") throw Error(mech + ": --method " + io.method + ": a described mechanism is identified by the bundle");
  if (io.fit != dflt.fit) throw Error(mech + ": --fit is the reference mechanism's; a description uses --error-set");
  if (io.robust != dflt.robust || io.drop_bad_triangles)
    throw Error(mech + ": --robust and --drop-bad-triangles are the reference mechanism's (a description's outliers are "
                "rejected by their normalised residuals; --keep-outliers keeps them)");
  DescribedIdentifyOptions p;
  p.error_set = io.error_set.empty() ? "full" : io.error_set;
  p.noise = command_noise_model(io, &p.estimate_noise);
  p.reject_outliers = !io.keep_outliers;
  p.max_iterations = io.max_iterations;
  p.compute_covariance = !io.no_covariance;
  p.threads = o.threads > 0 ? o.threads : 1;
  p.drift.rotation = io.drift_rotation;
  p.drift.warning_mm = io.drift_warning_mm;
  if (!io.prior.empty()) {
    const DescribedPrior pr = read_described_tolerances(m.description(), io.prior);
    p.prior_sigma = pr.sigma;
    p.prior_source = pr.source;
  }
  return p;
}

std::string command_described_identify(const CommonOptions& o, const std::string& measurements,
                                       const IdentifyCommandOptions& io, const std::string& out) {
  if (out.empty()) throw Error("identify: no output file (-o CAL.json)");
  const DescribedModel m = load_described_mechanism(o);
  const DescribedIdentifyOptions p = described_identify_options(m, o, io);
  const DescribedMeasurementTable t = read_described_measurements(m.description(), measurements);
  DescribedIdentifyReport rep;
  const DescribedCalibration c = identify_described(m, t, p, &rep);
  if (!c.converged)
    throw Error("identify: " + measurements + ": the bundle did not converge in " + std::to_string(c.iterations) +
                " iterations (raise --max-iterations, or check the data); nothing written");
  write_file_atomic(out, described_calibration_to_json(c));
  return out == "-" ? std::string() : described_identify_summary(c, rep);
}

std::string command_described_study(const CommonOptions& o, const DescribedStudyCommand& c) {
  if (!is_description(o.mechanism))
    throw Error("study: the engine's study is a described mechanism's (--mechanism FILE.urdf or a shipped name); the "
                "reference mechanism's is pdcal study");
  const DescribedModel m = load_described_mechanism(o);
  if (c.runs < 1 || c.runs > 10000) throw Error("--runs: must be in 1..10000, got " + std::to_string(c.runs));
  if (c.n_identify < 1 || c.n_verify < 1) throw Error("--n-identify, --n-verify: must be >= 1");
  if (c.repeats < 1 || c.repeats > 1000) throw Error("--repeats: must be in 1..1000, got " + std::to_string(c.repeats));
  DescribedStudyOptions so;
  so.seeds = c.runs;
  so.first_seed = c.seed;
  so.n_identify = c.n_identify;
  so.n_verify = c.n_verify;
  so.error_set = c.error_set.empty() ? "full" : c.error_set;
  so.simulation.repeats = c.repeats;
  so.identification.threads = o.threads > 0 ? o.threads : 1;
  if (!c.plan.empty()) so.identify = read_described_targets(m, c.plan);
  if (!c.tolerances.empty()) so.tolerance = read_described_tolerances(m.description(), c.tolerances).sigma;
  const DescribedStudy s = run_described_study(m, so);
  if (!c.out.empty()) {
    std::filesystem::create_directories(c.out);
    write_file_atomic((std::filesystem::path(c.out) / "study.json").string(), described_study_to_json(s));
  }
  return described_study_summary(s);
}

}  // namespace pdcal
