#include "app/cli.hpp"

#include <CLI/CLI.hpp>
#include <unistd.h>

#include <cctype>
#include <cstdio>
#include <functional>
#include <iostream>
#include <new>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "app/build_info.hpp"
#include "app/commands_campaign.hpp"
#include "app/commands_described.hpp"
#include "app/commands_identify.hpp"
#include "app/commands_import.hpp"
#include "app/commands_model.hpp"
#include "app/commands_plan.hpp"
#include "app/commands_second_stage.hpp"

namespace pdcal {

namespace {

// One progress line on stderr, rewritten in place and cleared at the end; silent unless
// stderr is a terminal.
class ProgressLine {
 public:
  ProgressLine() : on_(isatty(2) != 0) {}
  ~ProgressLine() { clear(); }
  ProgressLine(const ProgressLine&) = delete;
  ProgressLine& operator=(const ProgressLine&) = delete;
  bool on() const { return on_; }
  void show(const std::string& text) {
    std::fprintf(stderr, "\r%s\033[K", text.c_str());
    std::fflush(stderr);
    shown_ = true;
  }
  void clear() {
    if (shown_) std::fputs("\r\033[K", stderr);
    shown_ = false;
  }

 private:
  bool on_;
  bool shown_ = false;
};

// The parsed options of every command, in the engine's option structs: their initial values
// are the defaults the help shows.
struct Cli {
  CLI::App app;
  CliHost host;
  CommonOptions o;
  std::string in, out;
  SimulateCommand sim;
  CompensateCommand comp;
  IdentifiabilityArgs ida;
  IdentifyCommandOptions idf;
  ValidateModelArgs va;
  PlanArgs pla;
  ImportPointsCommand imp;
  SecondStageCommand ss;
  DescribedStudyCommand dst;
  std::string plots;
  std::vector<std::pair<CLI::App*, std::function<void()>>> commands;

  CLI::App* add(const std::string& name, const std::string& help, std::function<void()> run) {
    CLI::App* c = app.add_subcommand(name, help);
    commands.emplace_back(c, std::move(run));
    return c;
  }
};

void add_mechanism(CLI::App* c, CommonOptions* o, const char* help = nullptr) {
  c->add_option("--mechanism", o->mechanism, help ? help : "mechanism JSON file (default: the embedded reference mechanism)");
}

// ik and fk also take a described mechanism (docs/mechanisms.md).
constexpr const char* kDescribedHelp =
    "mechanism JSON file, or a description: FILE.urdf (closures in FILE.yaml) or a shipped name (reference, "
    "hexapod, ur5, 5bar_linkage); default: the embedded reference mechanism";

// A described mechanism's closures file, when it is not the YAML file beside the URDF.
void add_closures(CLI::App* c, CommonOptions* o) {
  c->add_option("--closures", o->closures,
                "a described mechanism's closures YAML file (default: FILE.yaml beside --mechanism FILE.urdf)");
}

void add_common(CLI::App* c, CommonOptions* o, bool errors = true, const char* mechanism_help = nullptr) {
  add_mechanism(c, o, mechanism_help);
  if (errors) c->add_option("--errors", o->errors, "geometric errors JSON file ({\"errors\": {\"g1_mm\": ...}})");
  c->add_option("--model", o->model, "structural model of the PUU limb: paper or joint-axes")
      ->check(CLI::IsMember({"paper", "joint-axes"}))
      ->each([o](const std::string&) { o->model_given = true; });
  c->add_option("--threads", o->threads, "threads for batch work (0: all cores)")->check(CLI::Range(0, 4096));
}

// The tracker's noise model (TrackerNoise): its kind, the isotropic a + b * distance (flag_a,
// flag_b) and the anisotropic radial and transverse parts.
// identify (estimated): the model may also be estimated (default) or fixed at the datasheet.
void add_tracker_noise(CLI::App* c, const std::string& flag_a, const std::string& flag_b, const std::string& what,
                       TrackerNoise* n, std::string* kind, bool estimated = false) {
  if (estimated)
    c->add_option("--noise-model", *kind,
                  what + ": estimated (default: the radial and transverse components estimated from the campaign, "
                         "the anisotropic datasheet below as start and prior), fixed (the datasheet as given), "
                         "anisotropic (= fixed) or isotropic (fixed)")
        ->check(CLI::IsMember({"estimated", "fixed", "isotropic", "anisotropic"}));
  else
    c->add_option("--noise-model", *kind, what + ": anisotropic (radial/transverse, default) or isotropic")
        ->check(CLI::IsMember({"isotropic", "anisotropic"}));
  c->add_option(flag_a, n->a_mm, what + ", isotropic: constant part (mm)");
  c->add_option(flag_b, n->b_mm_per_m, what + ", isotropic: part per metre of distance");
  c->add_option("--noise-transverse-a-mm", n->transverse_a_mm, what + ", anisotropic: transverse constant part (mm)");
  c->add_option("--noise-transverse-b-mm-per-m", n->transverse_b_mm_per_m,
                what + ", anisotropic: transverse part per metre of distance (mm/m)");
  c->add_option("--noise-radial-a-mm", n->radial_a_mm, what + ", anisotropic: radial (range) constant part (mm)");
  c->add_option("--noise-radial-b-mm-per-m", n->radial_b_mm_per_m,
                what + ", anisotropic: radial part per metre of distance (mm/m)");
}

void run_workspace(Cli& s) {
  ProgressLine line;
  int shown = -1;
  std::function<void(double)> cb;
  if (line.on())
    cb = [&](double f) {
      const int pct = static_cast<int>(f * 100);
      if (pct != shown) line.show("workspace: " + std::to_string(pct) + " %");
      shown = pct;
    };
  const std::string text = command_workspace(s.o, s.out, cb);
  line.clear();
  std::cout << text;
}

void add_kinematics(Cli& s) {
  auto* ik = s.add("ik", "inverse kinematics: poses -> gamma and actuator commands",
                   [&s] { command_ik(s.o, s.in, s.out); });
  ik->add_option("--poses", s.in, "CSV with x_mm,y_mm,z_mm,alpha_deg,beta_deg")->required();
  ik->add_option("-o,--output", s.out, "output CSV ('-' for stdout)")->required();
  add_common(ik, &s.o, true, kDescribedHelp);
  add_closures(ik, &s.o);

  auto* fk = s.add("fk", "forward kinematics: actuator commands -> pose and tool pose",
                   [&s] { command_fk(s.o, s.in, s.out); });
  fk->add_option("--actuators", s.in, "CSV with g1_mm..g5_mm")->required();
  fk->add_option("-o,--output", s.out, "output CSV ('-' for stdout)")->required();
  add_common(fk, &s.o, true, kDescribedHelp);
  add_closures(fk, &s.o);

  auto* ws = s.add("workspace", "check the candidate grid: reachability, limits, conditioning",
                   [&s] { run_workspace(s); });
  ws->add_option("-o,--output", s.out, "write the grid with its checks to this CSV");
  add_common(ws, &s.o, false, kDescribedHelp);
  add_closures(ws, &s.o);
}

void add_model(Cli& s) {
  auto* idc = s.add("identifiability", "rank, redundant and identifiable errors of the stacked J (QR, SVD)",
                    [&s] { std::cout << command_identifiability(s.o, s.ida); });
  idc->add_option("--n", s.ida.n, "configurations drawn from the workspace grid");
  idc->add_option("--seed", s.ida.seed, "seed of the drawn configurations");
  idc->add_option("--configurations", s.ida.configurations, "CSV with x_mm,y_mm,z_mm,alpha_deg,beta_deg instead");
  idc->add_option("--order", s.ida.order,
                  "column order: comma-separated error names (the rest follow), or paper-reordered; a description's "
                  "names or groups (u1_x.translation)");
  idc->add_option("--scaling", s.ida.scaling, "column scaling: none (mm, rad), unit (unit column norm) or expected");
  idc->add_option("--method", s.ida.method, "Jacobian: auto (paper for --model paper, exact otherwise), paper, exact");
  idc->add_option("--rtol", s.ida.relative_tolerance, "relative tolerance of the rank decisions (0: 1e-9)");
  idc->add_option("-o,--output", s.ida.output, "JSON file to write");
  idc->add_option("--error-set", s.ida.error_set,
                  "a described mechanism's errors: full (default: every joint origin's 6 and the actuators' offsets) "
                  "or a set of its pdcal.error_sets (the hexapod's classic)");
  idc->add_option("--prior", s.ida.prior,
                  "a described mechanism's tolerances JSON (pdcal-tolerances, its generic names): which redundant errors "
                  "a tolerance holds");
  add_common(idc, &s.o, false, kDescribedHelp);
  add_closures(idc, &s.o);

  auto* vmc = s.add("validate-model", "linear error model vs the exact perturbed kinematics (Figs. 10-12)",
                    [&s] { std::cout << command_validate_model(s.o, s.va); });
  vmc->add_option("--seed", s.va.seed, "seed of the random errors (the paper's ranges; a description's configurations too)");
  vmc->add_option("--out", s.va.out, "directory for validation.json and the CSV files (pdcal also draws the PNG plots)");
  vmc->add_option("--error-set", s.va.error_set,
                  "a described mechanism's errors drawn: full (default) or a set of its pdcal.error_sets");
  vmc->add_option("--n", s.va.n, "a described mechanism's configurations drawn from its workspace grid");
  add_common(vmc, &s.o, false, kDescribedHelp);
  add_closures(vmc, &s.o);
}

void add_simulate(Cli& s) {
  SimulateCommand& c = s.sim;
  auto* simc = s.add("simulate", "virtual prototype: simulated laser-tracker measurements and the truth",
                     [&s] { std::cout << command_simulate(s.o, s.sim); });
  simc->add_option("-o,--output", c.output, "measurement CSV to write")->required();
  simc->add_option("--truth", c.truth, "truth JSON to write (errors, tracker pose, true and target tool poses)");
  simc->add_option("--seed", c.seed, "seed of the random errors (without --errors), configurations and noise");
  simc->add_option("--identify", c.identify, "identification targets CSV (x_mm..beta_deg, e.g. a plan)");
  simc->add_option("--verify", c.verify, "verification targets CSV (x_mm..beta_deg)");
  simc->add_option("--n-identify", c.n_identify, "random identification configurations from the grid");
  simc->add_option("--n-verify", c.n_verify, "random verification configurations from the grid");
  simc->add_option("--tracker-pose", c.tracker_pose,
                   "tracker frame in the base frame: x_mm,y_mm,z_mm,a_deg,b_deg,c_deg (default: about 3 m away)");
  simc->add_option("--noise", c.noise, "none, pose (the paper's) or point (tracker)")
      ->check(CLI::IsMember({"none", "pose", "point"}));
  simc->add_option("--repeats", c.repeats, "measurements per configuration");
  add_tracker_noise(simc, "--point-sigma-a-mm", "--point-sigma-b-mm-per-m", "point noise", &c.tracker,
                    &c.noise_model);
  simc->add_option("--missing-fraction", c.missing_fraction,
                   "identify set: leave each reflector point empty (not observed) with this probability");
  simc->add_option("--outliers", c.outliers, "identify set: gross outliers, points displaced by --outlier-mm");
  simc->add_option("--outlier-mm", c.outlier_mm, "size of a gross outlier (mm, random direction)");
  simc->add_option("--pose-sigma-mm", c.pose_sigma_mm, "pose noise: sigma of each position coordinate (mm)");
  simc->add_option("--pose-sigma-deg", c.pose_sigma_deg, "pose noise: sigma of each Euler angle (deg)");
  simc->add_option("--drift-check-every", c.drift_check_every,
                   "measure the home pose (set drift) every K configurations, first and last (0: a plan's)");
  simc->add_option("--drift-mm-per-h", c.drift_mm_per_h, "tracker drift, translation rate: x,y,z (mm/h)");
  simc->add_option("--drift-urad-per-h", c.drift_urad_per_h, "tracker drift, rotation rate about its origin: x,y,z (urad/h)");
  simc->add_option("--seconds-per-config", c.seconds_per_config, "campaign clock: moving to the next configuration (s; default: the --nongeometric file's minutes_per_configuration, else 0)");
  simc->add_option("--seconds-per-repeat", c.seconds_per_repeat, "campaign clock: between repeats (s)");
  simc->add_option("--tolerances", c.tolerances,
                   "a described mechanism: its errors drawn uniformly within these tolerances (pdcal-tolerances JSON, its "
                   "generic names; added to --errors)");
  simc->add_option("--error-set", c.error_set,
                   "a described mechanism without --errors or --tolerances: the errors drawn within 0.2 mm on the set's "
                   "joint origins and offsets (0.02 deg on a revolute offset); default full");
  simc->add_option("--nongeometric", c.nongeometric,
                   "non-geometric errors: a pdcal-nongeometric JSON file or the preset paper-experiment (docs/nongeometric.md); "
                   "with --mechanism DESCRIPTION, its actuators' lead errors and backlash (docs/mechanisms.md)");
  add_common(simc, &s.o, true, kDescribedHelp);
  add_closures(simc, &s.o);

  auto* compc = s.add("compensate", "actuator commands for tool targets with a calibration",
                      [&s] { command_compensate(s.o, s.comp); });
  compc->add_option("--calibration", s.comp.calibration, "calibration JSON")->required();
  compc->add_option("--targets", s.comp.targets,
                    "CSV with tool_x_mm,tool_y_mm,tool_z_mm,alpha_deg,beta_deg (a description: its commanded x_mm ... gamma_deg)")
      ->required();
  compc->add_option("-o,--output", s.comp.output, "output CSV ('-' for stdout)")->required();
  compc->add_option("--method", s.comp.method, "model (exact IK of the identified machine) or paper (Q_a = Q_n - dQ'_n)")
      ->check(CLI::IsMember({"model", "paper"}));
  compc->add_option("--mechanism", s.o.mechanism,
                    "mechanism JSON file (default: the calibration's), or a description (.urdf path or shipped name)");
  compc->add_option("--closures", s.o.closures, "a description's closures YAML (default: the URDF's stem beside it)");
}

void add_identify(Cli& s) {
  IdentifyCommandOptions& c = s.idf;
  auto* idfc = s.add("identify", "identify the geometric errors from laser-tracker measurements",
                     [&s] { std::cout << command_identify(s.o, s.in, s.idf, s.out); });
  idfc->add_option("measurements", s.in, "measurement CSV")->required();
  idfc->add_option("-o,--output", s.out, "calibration JSON to write")->required();
  idfc->add_option("--method", c.method, "paper-linear, linear or bundle")
      ->check(CLI::IsMember({"paper-linear", "linear", "bundle"}));
  idfc->add_option("--robust", c.robust, "robust loss of the bundle: none, huber or cauchy")
      ->check(CLI::IsMember({"none", "huber", "cauchy"}));
  idfc->add_option("--robust-scale", c.robust_scale, "robust loss scale, in sigmas");
  idfc->add_flag("--drop-bad-triangles", c.drop_bad_triangles, "leave out repeats failing the triangle check");
  idfc->add_option("--triangle-tolerance-mm", c.triangle_tolerance_mm, "reflector triangle side tolerance (mm)");
  add_tracker_noise(idfc, "--noise-a-mm", "--noise-b-mm-per-m", "tracker noise", &c.noise, &c.noise_model, true);
  idfc->add_flag("--keep-outliers", c.keep_outliers, "bundle: do not reject gross outliers");
  idfc->add_option("--max-iterations", c.max_iterations, "iterations of the solver");
  idfc->add_flag("--no-covariance", c.no_covariance,
                 "skip the covariance (faster): the calibration has covariance null and no standard deviations");
  idfc->add_flag("--drift-rotation", c.drift_rotation, "estimate the rotation of the tracker's drift too");
  idfc->add_option("--drift-warning-mm", c.drift_warning_mm, "warn when the tracker drifts more than this (mm)");
  idfc->add_option("--fit", c.fit,
                   "parameter set: auto (default: physical for bundle, paper for linear), physical (under --model "
                   "paper x0 z0 tx tz c0 held) or paper (the paper's 35; paper-linear always)")
      ->check(CLI::IsMember({"auto", "physical", "paper"}));
  idfc->add_option("--prior", c.prior, "tolerances JSON (pdcal-tolerances): maximum a posteriori bundle");
  idfc->add_option("--error-set", c.error_set,
                   "a described mechanism's errors: full (default) or a set of its pdcal.error_sets; the identifiable "
                   "ones of the campaign are solved for");
  add_common(idfc, &s.o, false, kDescribedHelp);
  add_closures(idfc, &s.o);
}

void add_import(Cli& s) {
  ImportPointsCommand& c = s.imp;
  auto* ic = s.add("import-points", "a tracker's point list and its plan -> a measurement CSV",
                   [&s] { std::cout << command_import_points(s.o, s.imp); });
  ic->add_option("points", c.points,
                 "point list: name, x, y, z [, time [s]] [, sigma]; or a Leica CSV export, a SpatialAnalyzer "
                 "export, a plain x,y,z list (docs/tracker-import.md)")->required();
  ic->add_option("--plan", c.plan, "the plan CSV the points were measured on")->required();
  ic->add_option("-o,--output", c.output, "measurement CSV to write")->required();
  ic->add_option("--pattern", c.options.pattern, "point names: {config} (plan row), {repeat}, {reflector} (1..3)");
  ic->add_option("--units", c.options.units, "units of x, y, z: mm, m or in (default: the header's, else mm)")
      ->check(CLI::IsMember({"mm", "m", "in"}));
  ic->add_flag("--allow-missing", c.options.allow_missing, "leave missing points empty instead of an error");
  ic->add_option("--order", c.options.order,
                 "how points map to the plan: names (--pattern), plan (measurement order: row, repeat, reflector) "
                 "or auto (default: names when the export has them)")
      ->check(CLI::IsMember({"auto", "names", "plan"}));
  ic->add_option("--repeats", c.options.repeats, "plan order: repeats per plan row (default: from the point count)");
  add_mechanism(ic, &s.o);  // its reflector layout: the units check
}

void run_plan(Cli& s) {
  std::string method = s.pla.method;
  for (char& ch : method) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  if (!s.plots.empty() && method == "maximin")
    throw Error("--plots: a maximin plan has no search to plot (leave --plots out)");
  if (s.host.draws_plots && !s.plots.empty() && s.pla.output == "-")
    throw Error("--plots: the plots are drawn from the written plan: give -o PLAN.csv, not '-'");
  ProgressLine line;
  std::string text;
  if (line.on()) {
    char buf[256];
    auto prog = [&](const PlanProgress& p) {
      std::snprintf(buf, sizeof buf, "plan: cycle %d, %s, %d configurations, %s = %.6g", p.cycle, p.action.c_str(),
                    p.set_size, s.pla.index.c_str(), p.index_value);
      line.show(buf);
    };
    auto stage = [&](const std::string& st, const std::string& d) { line.show("plan: " + st + " (" + d + ")"); };
    text = command_plan(s.o, s.pla, prog, stage);
  } else {
    text = command_plan(s.o, s.pla);
  }
  line.clear();
  (s.pla.output == "-" ? std::cerr : std::cout) << text;
  if (!s.plots.empty() && !s.host.draws_plots)
    std::cerr << s.app.get_name() << ": --plots: no plots drawn here; `pdcal plan --plots DIR` draws them\n";
}

void add_plan(Cli& s) {
  PlanArgs& a = s.pla;
  auto* plc = s.add("plan", "choose the measurement configurations (SFFS on an observability index)",
                    [&s] { run_plan(s); });
  plc->add_option("-n", a.n, "configurations to choose");
  plc->add_option("--index", a.index,
                  "observability index: OT (minimised), O1..O5 (maximised), I (the predicted mean squared tool-pose "
                  "error after calibration, minimised)");
  plc->add_option("--method", a.method,
                  "search: sffs, greedy or exchange; random: the seeded baseline; maximin: space-filling (no index)");
  plc->add_option("--seed", a.seed, "seed of --method random");
  plc->add_option("--candidates", a.candidates,
                  "CSV with x_mm,y_mm,z_mm,alpha_deg,beta_deg (a description: its commanded coordinates' columns; "
                  "default: the workspace grid)");
  plc->add_option("--scaling", a.scaling, "column scaling: none (mm, rad), rms (each column divided by its RMS over the candidates) or expected (0.2 mm, 0.02 deg)");
  plc->add_option("--jacobian", a.jacobian, "auto (paper for --model paper, exact otherwise), paper or exact");
  plc->add_option("--summary", a.summary, "summary JSON (default: the output with .json)");
  plc->add_option("--lever-mm", a.design.lever_mm, "I index: orientation errors weighted into mm by this lever");
  plc->add_option("--repeats", a.design.repeats, "I index and prediction: measurements per configuration");
  add_tracker_noise(plc, "--noise-a-mm", "--noise-b-mm-per-m", "I index and prediction: tracker noise",
                    &a.design.noise, &a.noise_model);
  plc->add_option("--noise-from", a.noise_from,
                  "I index and prediction: the tracker noise of a calibration file (its noise_model: the noise "
                  "estimated from that campaign), instead of the --noise-* flags");
  plc->add_option("--tracker-pose", a.tracker_pose,
                  "I index and prediction: tracker frame in the base frame x_mm,y_mm,z_mm,a_deg,b_deg,c_deg (default: "
                  "the simulation's)");
  plc->add_option("--target-error", a.target_error_mm,
                  "I index: choose the smallest n whose predicted mean position error after calibration is at most "
                  "this (mm); -n is then not used");
  plc->add_flag("!--no-certificate", a.certificate, "skip the continuous relaxation (O1 and I: the efficiency)");
  plc->add_option("--plots", s.plots,
                  "directory for the PNG plots (index per cycle, chosen configurations); pdcal draws them, pdcal_cpp "
                  "does not");
  plc->add_flag("--both-directions", a.both_directions,
                "method maximin: each configuration twice, approached from below and from above");
  plc->add_option("-o,--output", a.output, "plan CSV to write")->required();
  plc->add_option("--drift-check-every", a.drift_check_every,
                  "insert the home pose (drift_check 1) every K configurations of the run, first and last");
  plc->add_option("--workspace-n", a.design.workspace_n,
                  "I index and prediction: workspace configurations the tool-pose error is averaged over");
  plc->add_option("--error-set", a.error_set,
                  "a described mechanism's errors: full (default) or a set of its pdcal.error_sets (the hexapod's "
                  "classic)");
  add_common(plc, &s.o, false, kDescribedHelp);
  add_closures(plc, &s.o);
}

void add_described_study(Cli& s) {
  DescribedStudyCommand& c = s.dst;
  auto* st = s.add("study", "a described mechanism's accuracy study: Monte Carlo over seeds of simulate -> identify, "
                            "judged on the true machine against the covariance's prediction",
                   [&s] { std::cout << command_described_study(s.o, s.dst); });
  st->add_option("--runs", c.runs, "Monte Carlo runs (seeds seed, seed+1, ...)");
  st->add_option("--seed", c.seed, "first seed");
  st->add_option("--plan", c.plan, "identification configurations from a plan CSV (its commanded pose columns)");
  st->add_option("--n-identify", c.n_identify, "random identification configurations (without --plan)");
  st->add_option("--n-verify", c.n_verify, "random verification configurations");
  st->add_option("--repeats", c.repeats, "measurements per configuration");
  st->add_option("--error-set", c.error_set, "the errors drawn (0.2 mm on joint origins and offsets) and identified: full or a set");
  st->add_option("--tolerances", c.tolerances, "the errors drawn within these tolerances instead (pdcal-tolerances JSON)");
  st->add_option("--out", c.out, "directory for study.json");
  add_common(st, &s.o, false, kDescribedHelp);
  add_closures(st, &s.o);
}

void add_second_stage(Cli& s) {
  SecondStageCommand& c = s.ss;
  auto* ssc = s.add("second-stage", "fit actuator error tables and a residual field on what the geometric calibration leaves",
                    [&s] { std::cout << command_second_stage(s.o, s.ss); });
  ssc->add_option("measurements", c.measurements, "measurement CSV (its identify rows)")->required();
  ssc->add_option("--calibration", c.calibration, "geometric calibration JSON of these measurements")->required();
  ssc->add_option("-o,--output", c.output, "calibration JSON to write (version 2 with the stage)")->required();
  ssc->add_option("--forms", c.forms, "tables, field or tables,field");
  ssc->add_option("--folds", c.folds, "folds of the cross-validation");
  ssc->add_option("--max-degree", c.max_degree, "highest total degree of the field's polynomials");
  ssc->add_option("--mechanism", s.o.mechanism, "mechanism JSON file (default: the calibration's), or a description (a "
                  ".urdf or a shipped name) whose described calibration and measurements these are");
  add_closures(ssc, &s.o);
}

void define(Cli& s, const std::string& prog) {
  s.app.name(prog);
  s.app.description("kinematic calibration of the 5-DOF PUU-2PR(RPRR)S parallel mechanism");
  s.app.require_subcommand(1);
  s.app.set_version_flag("--version", prog + " " + version_string(), "print the version and the build's git commit");
  s.app.option_defaults()->always_capture_default();  // the help shows the option structs' defaults
  add_kinematics(s);
  add_model(s);
  add_plan(s);
  add_simulate(s);
  add_identify(s);
  add_import(s);
  add_second_stage(s);
  add_described_study(s);
  for (const auto& [name, help] : s.host.extra_commands)
    if (name != "study")  // pdcal study: a description's runs here (cli.py), the reference's in Python
      s.add(name, help, [] {})->group("Python subcommands (pdcal only)")->allow_extras()->prefix_command();
}

void record(const Cli& s, CliRun* run) {
  for (const auto& [sub, fn] : s.commands)
    if (sub->parsed()) run->command = sub->get_name();
  run->common = s.o;
  run->plots = s.plots;
  run->plan_csv = s.pla.output;
  run->plan_json = plan_summary_path(s.pla);
  run->out_dir = s.va.out;
  run->seed = s.va.seed;
  run->described = is_description(s.o.mechanism);
}

// Parses; returns -1 to go on, else the exit code (help, or a one-line error).
int parse(Cli& s, const std::vector<std::string>& args, const std::string& prog) {
  std::vector<std::string> rev(args.rbegin(), args.rend());  // CLI11 takes them last first
  try {
    s.app.parse(rev);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return s.app.exit(e, std::cout, std::cerr);
    std::string where = prog;
    for (const auto& [sub, fn] : s.commands)
      if (sub->parsed()) where += " " + sub->get_name();
    std::cerr << prog << ": error: " << e.what() << " (see " << where << " --help)\n";
    return kExitBadInput;
  }
  return -1;
}

int execute(Cli& s, const std::string& prog) {
  try {
    for (auto& [sub, fn] : s.commands)
      if (sub->parsed()) fn();
    return kExitOk;
  } catch (const Error& e) {
    std::cerr << prog << ": error: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const nlohmann::json::exception& e) {  // a JSON value a reader did not check
    std::cerr << prog << ": error: bad JSON input: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const std::bad_alloc&) {  // a size asked for that does not fit in memory
    std::cerr << prog << ": error: out of memory (an input or a count too large?)\n";
    return kExitBadInput;
  } catch (const std::invalid_argument& e) {  // a value a library rejected
    std::cerr << prog << ": error: invalid value: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const std::out_of_range& e) {
    std::cerr << prog << ": error: value out of range: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::cerr << prog << ": internal error: " << e.what() << "\n";
  } catch (...) {
    std::cerr << prog << ": internal error: unknown exception\n";
  }
  return kExitInternal;
}

}  // namespace

std::vector<CliOptionDoc> common_option_docs() {
  CLI::App app;
  app.option_defaults()->always_capture_default();
  CommonOptions o;
  add_common(&app, &o);
  std::vector<CliOptionDoc> docs;
  for (const CLI::Option* opt : app.get_options())
    if (opt != app.get_help_ptr()) docs.push_back({opt->get_name(), opt->get_description(), opt->get_default_str()});
  return docs;
}

int run_cli(const std::vector<std::string>& args, const std::string& prog, const CliHost& host, CliRun* run) {
  Cli s;
  s.host = host;
  define(s, prog);
  int code = parse(s, args, prog);
  if (code < 0) {
    if (run) record(s, run);
    code = execute(s, prog);
  }
  std::cout.flush();
  std::fflush(stdout);
  return code;
}

}  // namespace pdcal
