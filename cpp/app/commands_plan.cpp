#include "app/commands_plan.hpp"

#include <cctype>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "core/table.hpp"
#include "pdcal/simulation.hpp"
#include "plan/space_filling.hpp"

namespace pdcal {

namespace {

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}
std::string upper(std::string s) {
  for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

}  // namespace

void format_plan_design(const PredictedError& predicted, int repeats, const TrackerNoise& noise, double lever_mm,
                        const PlanCertificate& c, std::size_t n, std::ostringstream& o) {
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "  predicted mean error after calibration: %.4f mm / %.4f deg (workspace RMS; bundle, tracker pose free, "
                "%d repeats, tracker noise %s, lever %g mm)\n",
                predicted.position_mm, predicted.orientation_deg, repeats, describe_tracker_noise(noise).c_str(), lever_mm);
  if (!std::isfinite(predicted.position_mm))
    std::snprintf(buf, sizeof buf, "  predicted mean error after calibration: none (the bundle, tracker pose free, "
                                   "cannot determine every unknown from these configurations)\n");
  o << buf;
  if (c.done) {
    std::snprintf(buf, sizeof buf,
                  "  %s-efficiency %.3f of the best possible design of %zu (certified >= %.3f; relaxation gap %.2g, "
                  "%d rounds)\n",
                  c.criterion.c_str(), c.efficiency.upper, n, c.efficiency.lower, c.relaxation.gap, c.relaxation.rounds);
    o << buf;
  }
}

namespace {

void design_text(const PlanRun& r, std::ostringstream& o) {
  format_plan_design(r.predicted, r.repeats, r.noise, r.lever_mm, r.certificate, r.result.selected.size(), o);
  if (r.target_error_mm > 0) {
    char buf[512];
    std::snprintf(buf, sizeof buf, "  target error %g mm: n = %zu (predicted %.4f mm); no design of fewer than %d reaches it\n",
                  r.target_error_mm, r.result.selected.size(), r.predicted.position_mm, r.target_n_min);
    o << buf;
  }
}

}  // namespace

std::string plan_with_drift_checks(const std::string& plan_csv, const Mechanism& m, int every) {
  const Table t = parse_table(plan_csv, "plan");
  const int n = static_cast<int>(t.data.rows());
  const std::vector<int> at = drift_check_positions(n, every);
  const Eigen::Index nc = static_cast<Eigen::Index>(t.columns.size());
  // The home row: its pose and nominal IK, in the plan's units (degrees in the file).
  KinematicsOptions ko;
  ko.check_limits = true;
  const IkSolution home_ik = Kinematics(m, ErrorVector::Zero(), ko).ik(m.home(), "home pose");
  Table home;
  home.columns = t.columns;
  home.data = MatrixXdR::Zero(1, nc);
  set_table_columns(&home, pose5_columns(), m.home().transpose());
  std::vector<std::string> qc{"gamma_deg"};
  for (auto& c : q_columns()) qc.push_back(c);
  Eigen::RowVectorXd g(6);
  g << home_ik.gamma, home_ik.q.transpose();
  set_table_columns(&home, qc, g);
  home.data(0, home.column("candidate")) = -1;
  Table out;
  out.columns = t.columns;
  out.columns.push_back("drift_check");
  out.data = MatrixXdR::Zero(n + static_cast<Eigen::Index>(at.size()), nc + 1);
  Eigen::Index row = 0;
  for (int i = 0, k = 0; i <= n; ++i) {
    for (; k < static_cast<int>(at.size()) && at[static_cast<std::size_t>(k)] == i; ++k, ++row)
      out.data.row(row) << home.data.row(0), 1.0;
    if (i < n) out.data.row(row++) << t.data.row(i), 0.0;
  }
  for (Eigen::Index i = 0; i < out.data.rows(); ++i) out.data(i, out.column("step")) = static_cast<double>(i + 1);
  return format_table(out);
}

std::string format_plan_summary(const PlanRun& r) {
  std::ostringstream o;
  char buf[512];
  const std::string unknowns =
      r.index == "I" ? std::to_string(r.design_columns.size()) + " unknowns (the tracker pose and " +
                           std::to_string(r.design_columns.size() - 6) + " errors)"
                     : std::to_string(r.columns.size()) + " identifiable errors";
  std::snprintf(buf, sizeof buf, "plan: %d of %d candidates (%s), %s on %s, %s, scaling %s\n",
                static_cast<int>(r.result.selected.size()), r.n_candidates, r.candidates_source.c_str(),
                r.method.c_str(), r.index.c_str(), unknowns.c_str(), r.scaling.c_str());
  o << buf;
  std::snprintf(buf, sizeof buf, "  %s = %.6g (rank %d)", r.index.c_str(), r.result.index_value, r.result.rank);
  o << buf;
  if (r.scaling != "none") {
    std::snprintf(buf, sizeof buf, "; unscaled (mm, rad): %.6g", r.index_value_unscaled);
    o << buf;
  }
  o << "\n";
  if (r.index == "OT" && r.scaling == "none")
    o << "  note: OT on unscaled columns (mm and rad) chose sets that identify worse than random ones in the\n"
         "        Monte Carlo of docs/planning.md; --index O1 chose sets that identify better\n";
  design_text(r, o);
  std::snprintf(buf, sizeof buf, "  cycles: %zu, exact evaluations: %lld, pruned: %lld\n", r.result.cycles.size(),
                r.result.exact_evaluations, r.result.pruned);
  o << buf;
  std::snprintf(buf, sizeof buf, "  actuator travel from home: %.1f mm in run order (%.1f mm in selection order)\n",
                r.travel_run_order_mm, r.travel_selection_order_mm);
  o << buf;
  std::snprintf(buf, sizeof buf,
                "  time: identifiability %.2f s, ik %.2f s, jacobians %.2f s, search %.2f s, certificate %.2f s, "
                "total %.2f s\n",
                r.time_identifiability_s, r.time_ik_s, r.time_jacobians_s, r.time_search_s, r.time_certificate_s,
                r.time_total_s);
  o << buf;
  return o.str();
}

// ---- the command ---------------------------------------------------------------------------

PlanSetup plan_setup(const CommonOptions& o, const PlanArgs& a) {
  PlanSetup s;
  s.n = a.n;
  if (a.n <= 0) throw Error("n: must be positive, got " + std::to_string(a.n));
  try {
    s.index = observability_index_from_string(upper(a.index));
  } catch (const Error&) {
    throw Error("index: unknown observability index '" + a.index + "' (expected OT, O1, O2, O3, O4, O5 or I)");
  }
  s.design = a.design;
  s.design.noise.kind = noise_model_from_string(a.noise_model);
  if (!a.noise_from.empty()) s.design.noise = calibration_noise_model(read_calibration(a.noise_from), a.noise_from);
  if (!a.tracker_pose.empty()) s.design.tracker_pose_in_base = parse_tracker_pose(a.tracker_pose);
  s.target_error_mm = a.target_error_mm;
  if (a.target_error_mm < 0 || !std::isfinite(a.target_error_mm))
    throw Error("target-error: must be a positive number of mm");
  s.certificate = a.certificate;
  const std::string me = lower(a.method);
  if (me == "sffs")
    s.method = PlanMethod::SFFS;
  else if (me == "greedy")
    s.method = PlanMethod::Greedy;
  else if (me == "exchange")
    s.method = PlanMethod::Exchange;
  else if (me == "random")
    s.random = true;
  else
    throw Error("method: unknown planning method '" + a.method + "' (expected sffs, greedy, exchange, random or maximin)");
  s.seed = a.seed;
  s.model = structural_model_from_string(o.model);
  s.jacobian = a.jacobian;
  plan_jacobian(a.jacobian, s.model);
  s.scaling = plan_scaling_from_string(a.scaling);
  s.threads = o.threads;
  s.candidates_source = a.candidates.empty() ? "workspace grid" : a.candidates;
  return s;
}

std::string plan_summary_path(const PlanArgs& a) {
  if (!a.summary.empty()) return a.summary;
  if (a.output.empty() || a.output == "-") return "";
  const std::string& p = a.output;
  const std::size_t slash = p.find_last_of('/');
  const std::size_t dot = p.find_last_of('.');
  if (dot != std::string::npos && (slash == std::string::npos || dot > slash)) return p.substr(0, dot) + ".json";
  return p + ".json";
}

MatrixXdR read_plan_candidates(const std::string& path) {
  const MatrixXdR cand = table_columns(read_table(path), pose5_columns());
  if (cand.rows() < 1) throw Error(path + ": no candidate configurations (no data rows)");
  for (Eigen::Index i = 0; i < cand.rows(); ++i)
    if (!cand.row(i).allFinite()) throw Error(path + ": row " + std::to_string(i + 1) + " holds a non-finite value");
  return cand;
}

PlanRun run_plan_command(const CommonOptions& o, const PlanArgs& a,
                         const std::function<void(const PlanProgress&)>& progress, const PlanStageFn& stage) {
  if (a.output.empty()) throw Error("plan: an output CSV is required (-o PLAN.csv)");
  const PlanSetup s = plan_setup(o, a);
  const Mechanism m = load_mechanism(o);
  const MatrixXdR cand = a.candidates.empty() ? MatrixXdR() : read_plan_candidates(a.candidates);
  PlanRun r = plan_measurements(m, a.candidates.empty() ? nullptr : &cand, s, progress, stage);
  const std::string csv = a.drift_check_every > 0 ? plan_with_drift_checks(plan_to_csv(r), m, a.drift_check_every)
                                                  : plan_to_csv(r);
  const std::string json = plan_to_json(r);
  write_file_atomic(a.output, csv);
  const std::string sp = plan_summary_path(a);
  if (!sp.empty()) write_file_atomic(sp, json);
  return r;
}

std::string command_plan(const CommonOptions& o, const PlanArgs& a,
                         const std::function<void(const PlanProgress&)>& progress, const PlanStageFn& stage) {
  std::string text;
  if (is_description(o.mechanism)) {
    text = format_described_plan_summary(run_described_plan_command(o, a, progress, stage));
  } else {
    if (!a.error_set.empty())
      throw Error("--error-set " + a.error_set + ": error sets belong to a described mechanism (--mechanism FILE.urdf " +
                  "or a shipped name); the reference mechanism has its 44 errors");
    if (lower(a.method) == "maximin") return command_plan_space_filling(o, a);
    text = format_plan_summary(run_plan_command(o, a, progress, stage));
  }
  const std::string sp = plan_summary_path(a);
  text += "  wrote " + a.output + (sp.empty() ? "" : " and " + sp) + "\n";
  return text;
}

std::string command_plan_space_filling(const CommonOptions& o, const PlanArgs& a) {
  if (a.output.empty()) throw Error("plan: an output CSV is required (-o PLAN.csv)");
  if (a.n <= 0) throw Error("n: must be positive, got " + std::to_string(a.n));
  const Mechanism m = load_mechanism(o);
  const MatrixXdR cand = a.candidates.empty() ? MatrixXdR() : read_plan_candidates(a.candidates);
  const SpaceFillingPlan p =
      plan_space_filling(m, a.candidates.empty() ? nullptr : &cand, a.n, a.both_directions, structural_model_from_string(o.model));
  write_file_atomic(a.output, space_filling_to_csv(p));
  char buf[400];
  std::snprintf(buf, sizeof buf,
                "plan: maximin, %d configurations%s (%d rows) of %s\n"
                "  smallest distance between configurations: %.4f (coordinates scaled to [0, 1])\n"
                "  actuator travel from home: %.1f mm in run order\n  wrote %s\n",
                a.n, a.both_directions ? ", each approached from below and from above" : "",
                static_cast<int>(p.poses.rows()), a.candidates.empty() ? "the workspace grid" : a.candidates.c_str(),
                p.min_distance, p.travel_mm, a.output.c_str());
  return buf;
}

}  // namespace pdcal
