// `plan` on a described mechanism (commands_plan.hpp): the options, the candidates file, the run
// and its files, the terminal text.
#include <cctype>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "app/commands_plan.hpp"
#include "core/table.hpp"

namespace pdcal {

namespace {

// An option that only the reference mechanism's plan has, given with a description.
void refuse(bool given, const std::string& option, const std::string& why) {
  if (given) throw Error(option + ": " + why + "; a described mechanism's plan does not take it");
}

void refuse_reference_options(const CommonOptions& o, const PlanArgs& a) {
  std::string method = a.method;
  for (char& c : method) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  const PlanArgs defaults;
  refuse(o.model_given, "--model " + o.model, "the structural model of the reference mechanism's PUU limb");
  refuse(a.jacobian != defaults.jacobian, "--jacobian " + a.jacobian,
         "the reference mechanism's choice of Jacobian (a description has one, the generic error model's)");
  refuse(a.scaling != defaults.scaling, "--scaling " + a.scaling, "the reference mechanism's column scaling");
  refuse(a.target_error_mm != 0, "--target-error", "the reference mechanism's choice of n for a target error");
  refuse(!a.noise_from.empty(), "--noise-from " + a.noise_from, "the noise model of a reference mechanism's calibration");
  refuse(a.drift_check_every != 0, "--drift-check-every", "the reference mechanism's drift checks at its home pose");
  refuse(method == "maximin", "--method maximin", "the reference mechanism's space-filling plan");
  refuse(a.both_directions, "--both-directions", "the reference mechanism's space-filling plan");
}

}  // namespace

DescribedPlanSetup described_plan_setup(const CommonOptions& o, const PlanArgs& a) {
  refuse_reference_options(o, a);
  const PlanSetup p = plan_setup(o, a);  // n, index, method, noise, tracker pose: parsed as for the reference
  DescribedPlanSetup s;
  s.n = p.n;
  s.index = p.index;
  s.method = p.method;
  s.random = p.random;
  s.seed = p.seed;
  s.error_set = a.error_set.empty() ? "full" : a.error_set;
  s.threads = p.threads;
  s.design = p.design;
  s.certificate = p.certificate;
  s.candidates_source = p.candidates_source;
  return s;
}

Eigen::MatrixXd read_described_plan_candidates(const DescribedModel& m, const std::string& path) {
  std::vector<std::string> cols;
  for (int c : m.description().commanded) cols.push_back(pose_column(c));
  const Eigen::MatrixXd cand = table_columns(read_table(path), cols);  // *_deg columns in radians
  if (cand.rows() < 1) throw Error(path + ": no candidate configurations (no data rows)");
  for (Eigen::Index i = 0; i < cand.rows(); ++i)
    if (!cand.row(i).allFinite()) throw Error(path + ": row " + std::to_string(i + 1) + " holds a non-finite value");
  return cand;
}

DescribedPlanRun run_described_plan_command(const CommonOptions& o, const PlanArgs& a,
                                            const std::function<void(const PlanProgress&)>& progress,
                                            const PlanStageFn& stage) {
  if (a.output.empty()) throw Error("plan: an output CSV is required (-o PLAN.csv)");
  const DescribedPlanSetup s = described_plan_setup(o, a);
  const DescribedModel m = load_described_mechanism(o);
  const Eigen::MatrixXd cand = a.candidates.empty() ? Eigen::MatrixXd() : read_described_plan_candidates(m, a.candidates);
  const DescribedPlanRun r = plan_described(m, a.candidates.empty() ? nullptr : &cand, s, progress, stage);
  const std::string csv = described_plan_to_csv(r), json = described_plan_to_json(r);
  write_file_atomic(a.output, csv);
  const std::string sp = plan_summary_path(a);
  if (!sp.empty()) write_file_atomic(sp, json);
  return r;
}

std::string format_described_plan_summary(const DescribedPlanRun& r) {
  std::ostringstream o;
  char buf[512];
  const std::string unknowns =
      r.index == "I" ? std::to_string(r.design_columns.size()) + " unknowns (the tracker pose and " +
                           std::to_string(r.errors.size()) + " errors)"
                     : std::to_string(r.errors.size()) + " identifiable errors";
  std::snprintf(buf, sizeof buf, "plan of %s: %d of %d candidates (%s), %s on %s, error set %s, %s\n",
                r.mechanism.c_str(), static_cast<int>(r.result.selected.size()), r.n_candidates,
                r.candidates_source.c_str(), r.method.c_str(), r.index.c_str(), r.error_set.c_str(), unknowns.c_str());
  o << buf;
  std::snprintf(buf, sizeof buf, "  %s = %.6g (rank %d)\n", r.index.c_str(), r.result.index_value, r.result.rank);
  o << buf;
  if (r.index == "OT")
    o << "  note: OT weighs the errors' columns in mm and rad as they come; on the UR5 its plan predicts a larger\n"
         "        error than random sets do (docs/mechanisms.md); --index I minimises the predicted error\n";
  format_plan_design(r.predicted, r.repeats, r.noise, r.lever_mm, r.certificate, r.result.selected.size(), o);
  std::snprintf(buf, sizeof buf, "  cycles: %zu, exact evaluations: %lld, pruned: %lld\n", r.result.cycles.size(),
                r.result.exact_evaluations, r.result.pruned);
  o << buf;
  std::snprintf(buf, sizeof buf,
                "  actuator travel from home: %.1f in run order (%.1f in selection order; mm and deg)\n",
                r.travel_run_order_mm, r.travel_selection_order_mm);
  o << buf;
  std::snprintf(buf, sizeof buf,
                "  time: identifiability and weights %.2f s, candidates %.2f s, jacobians %.2f s, search %.2f s, "
                "certificate %.2f s, total %.2f s\n",
                r.time_identifiability_s, r.time_candidates_s, r.time_jacobians_s, r.time_search_s,
                r.time_certificate_s, r.time_total_s);
  o << buf;
  return o.str();
}

}  // namespace pdcal
