// The `plan` command of both CLIs (pdcal_cpp plan and the Python pdcal plan): parses the options
// into a plan's request (plan/plan_measurements.hpp), plans, writes PLAN.csv and the summary JSON
// (plan/plan_files.hpp) and returns the text for the terminal; `--method maximin` makes a
// space-filling plan (plan/space_filling.hpp) instead.
#pragma once
#include <functional>
#include <sstream>
#include <string>

#include "app/commands.hpp"
#include "plan/described_plan.hpp"
#include "plan/plan_files.hpp"
#include "plan/plan_measurements.hpp"

namespace pdcal {

// The plan CSV with a column drift_check (0, or 1 on the inserted rows of the home pose at the
// drift_check_positions of its run order; selection_order 0, candidate -1; step renumbered).
std::string plan_with_drift_checks(const std::string& plan_csv, const Mechanism& m, int every);
// A short text for the terminal.
std::string format_plan_summary(const PlanRun& r);

// ---- the command -------------------------------------------------------------------------
struct PlanArgs {
  int n = 30;
  std::string index = "OT";        // OT | O1..O5 | I (case-insensitive)
  std::string method = "sffs";     // sffs | greedy | exchange | random (case-insensitive)
  unsigned seed = 1;               // method random
  std::string candidates;          // CSV with x_mm,y_mm,z_mm,alpha_deg,beta_deg; empty: the grid
  std::string scaling = "none";    // none | rms | expected
  std::string jacobian = "auto";   // auto | paper | exact
  std::string output;              // PLAN.csv (required)
  std::string summary;             // JSON; empty: output with its extension replaced by .json
  int drift_check_every = 0;       // the home pose (drift_check 1) every K configurations, first and last
  DesignModel design;              // noise, repeats, lever of the I index and the prediction
  std::string noise_model = to_string(TrackerNoise{}.kind);  // anisotropic | isotropic (design.noise.kind)
  std::string noise_from;  // a calibration file: its noise model (the estimated one) replaces design.noise
  std::string tracker_pose;        // x,y,z,a,b,c (mm, deg); empty: default_tracker_pose()
  double target_error_mm = 0;      // > 0: choose n for this predicted mean position error
  bool certificate = true;         // O1 and I: the relaxation's efficiency
  bool both_directions = false;    // method maximin: each configuration approached from below and above
  std::string error_set;           // a described mechanism's errors: empty (full) or one of its pdcal.error_sets
};
// Parses the names into a setup (throws Error naming a bad value).
PlanSetup plan_setup(const CommonOptions& o, const PlanArgs& a);
// The summary JSON's path for the arguments.
std::string plan_summary_path(const PlanArgs& a);
// The candidate poses of --candidates (x_mm..beta_deg): errors name the file, and the row of a
// non-finite value.
MatrixXdR read_plan_candidates(const std::string& path);
// Reads the inputs, plans, writes PLAN.csv and the JSON (whole or not at all).
PlanRun run_plan_command(const CommonOptions& o, const PlanArgs& a,
                         const std::function<void(const PlanProgress&)>& progress = nullptr,
                         const PlanStageFn& stage = nullptr);
// run_plan_command, returning the terminal summary.
std::string command_plan(const CommonOptions& o, const PlanArgs& a,
                         const std::function<void(const PlanProgress&)>& progress = nullptr,
                         const PlanStageFn& stage = nullptr);

// ---- plan on a described mechanism (--mechanism FILE.urdf or a shipped name; app/commands_described_plan.cpp)
// The setup from the arguments: Error on an option of the reference mechanism's only (--model,
// --jacobian, --scaling, --target-error, --noise-from, --drift-check-every, --method maximin,
// --both-directions).
DescribedPlanSetup described_plan_setup(const CommonOptions& o, const PlanArgs& a);
// The candidates of --candidates: the description's commanded pose columns (x_mm ... gamma_deg,
// those commanded), engine units; errors name the file and the row of a non-finite value.
Eigen::MatrixXd read_described_plan_candidates(const DescribedModel& m, const std::string& path);
// Reads the inputs, plans, writes PLAN.csv and the JSON (whole or not at all).
DescribedPlanRun run_described_plan_command(const CommonOptions& o, const PlanArgs& a,
                                            const std::function<void(const PlanProgress&)>& progress = nullptr,
                                            const PlanStageFn& stage = nullptr);
// The terminal text of a described plan.
std::string format_described_plan_summary(const DescribedPlanRun& r);
// The predicted error and the certificate's lines of the terminal text (any plan).
void format_plan_design(const PredictedError& predicted, int repeats, const TrackerNoise& noise, double lever_mm,
                        const PlanCertificate& c, std::size_t n, std::ostringstream& o);

// `pdcal plan --method maximin [--both-directions]`: writes the plan and returns the summary text.
std::string command_plan_space_filling(const CommonOptions& o, const PlanArgs& a);

}  // namespace pdcal
