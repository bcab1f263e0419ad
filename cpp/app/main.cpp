// pdcal_cpp: the compiled CLI. Same flags and formats as the Python `pdcal`; both call the
// engine's commands (pdcal/commands.hpp). Exit 0 on success, 2 on bad input.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <unistd.h>
#include <iostream>

#include "app/commands.hpp"
#include "app/commands_campaign.hpp"
#include "app/commands_identify.hpp"
#include "app/commands_model.hpp"
#include "app/commands_plan.hpp"

namespace {
void add_common(CLI::App* c, pdcal::CommonOptions* o, bool errors = true) {
  c->add_option("--mechanism", o->mechanism, "mechanism JSON file (default: the embedded reference mechanism)");
  if (errors) c->add_option("--errors", o->errors, "geometric errors JSON file ({\"errors\": {\"g1_mm\": ...}})");
  c->add_option("--model", o->model, "structural model of the PUU limb: paper or joint-axes")
      ->check(CLI::IsMember({"paper", "joint-axes"}));
  c->add_option("--threads", o->threads, "threads for batch work (0: all cores)");
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"pdcal_cpp: kinematic calibration of the 5-DOF PUU-2PR(RPRR)S parallel mechanism"};
  app.require_subcommand(1);
  pdcal::CommonOptions o;
  std::string in, out;

  auto* ik = app.add_subcommand("ik", "inverse kinematics: poses -> gamma and actuator commands");
  ik->add_option("--poses", in, "CSV with x_mm,y_mm,z_mm,alpha_deg,beta_deg")->required();
  ik->add_option("-o,--output", out, "output CSV ('-' for stdout)")->required();
  add_common(ik, &o);

  auto* fk = app.add_subcommand("fk", "forward kinematics: actuator commands -> pose and tool pose");
  fk->add_option("--actuators", in, "CSV with g1_mm..g5_mm")->required();
  fk->add_option("-o,--output", out, "output CSV ('-' for stdout)")->required();
  add_common(fk, &o);

  auto* ws = app.add_subcommand("workspace", "check the candidate grid: reachability, limits, conditioning");
  ws->add_option("-o,--output", out, "write the grid with its checks to this CSV");
  add_common(ws, &o, false);

  pdcal::SimulateCommand sim;
  auto* simc = app.add_subcommand("simulate", "virtual prototype: simulated laser-tracker measurements and the truth");
  simc->add_option("-o,--output", sim.output, "measurement CSV to write")->required();
  simc->add_option("--truth", sim.truth, "truth JSON to write (errors, tracker pose, true and target tool poses)");
  simc->add_option("--seed", sim.seed, "seed of the random errors (without --errors), configurations and noise");
  simc->add_option("--identify", sim.identify, "identification targets CSV (x_mm..beta_deg, e.g. a plan)");
  simc->add_option("--verify", sim.verify, "verification targets CSV (x_mm..beta_deg)");
  simc->add_option("--n-identify", sim.n_identify, "random identification configurations from the grid");
  simc->add_option("--n-verify", sim.n_verify, "random verification configurations from the grid");
  simc->add_option("--tracker-pose", sim.tracker_pose, "tracker frame in the base frame: x_mm,y_mm,z_mm,a_deg,b_deg,c_deg");
  simc->add_option("--noise", sim.noise, "none, pose (the paper's) or point (tracker)")
      ->check(CLI::IsMember({"none", "pose", "point"}));
  simc->add_option("--repeats", sim.repeats, "measurements per configuration");
  simc->add_option("--point-sigma-a-mm", sim.point_a_mm, "point noise: constant part (mm)");
  simc->add_option("--point-sigma-b-mm-per-m", sim.point_b_mm_per_m, "point noise: part per metre of distance");
  simc->add_option("--pose-sigma-mm", sim.pose_sigma_mm, "pose noise: sigma of each position coordinate (mm)");
  simc->add_option("--pose-sigma-deg", sim.pose_sigma_deg, "pose noise: sigma of each Euler angle (deg)");
  add_common(simc, &o);

  pdcal::CompensateCommand comp;
  auto* compc = app.add_subcommand("compensate", "actuator commands for tool targets with a calibration");
  compc->add_option("--calibration", comp.calibration, "calibration JSON")->required();
  compc->add_option("--targets", comp.targets, "CSV with tool_x_mm,tool_y_mm,tool_z_mm,alpha_deg,beta_deg")->required();
  compc->add_option("-o,--output", comp.output, "output CSV ('-' for stdout)")->required();
  compc->add_option("--method", comp.method, "model (exact IK of the identified machine) or paper (Q_a = Q_n - dQ'_n)")
      ->check(CLI::IsMember({"model", "paper"}));
  compc->add_option("--mechanism", o.mechanism, "mechanism JSON file (default: the calibration's)");

  pdcal::IdentifiabilityArgs ida;
  auto* idc = app.add_subcommand("identifiability", "rank, redundant and identifiable errors of the stacked J (QR, SVD)");
  idc->add_option("--n", ida.n, "configurations drawn from the workspace grid");
  idc->add_option("--seed", ida.seed, "seed of the drawn configurations");
  idc->add_option("--configurations", ida.configurations, "CSV with x_mm,y_mm,z_mm,alpha_deg,beta_deg instead");
  idc->add_option("--order", ida.order, "column order: comma-separated error names (the rest follow), or paper-reordered");
  idc->add_option("--scaling", ida.scaling, "column scaling: none (mm, rad), unit (unit column norm) or expected");
  idc->add_option("--method", ida.method, "Jacobian: auto (paper for --model paper, exact otherwise), paper, exact");
  idc->add_option("--rtol", ida.relative_tolerance, "relative tolerance of the rank decisions (0: 1e-9)");
  idc->add_option("-o,--output", ida.output, "JSON file to write");
  add_common(idc, &o, false);

  pdcal::IdentifyCommandOptions idf;
  std::string idf_in, idf_out;
  auto* idfc = app.add_subcommand("identify", "identify the geometric errors from laser-tracker measurements");
  idfc->add_option("measurements", idf_in, "measurement CSV")->required();
  idfc->add_option("-o,--output", idf_out, "calibration JSON to write")->required();
  idfc->add_option("--method", idf.method, "paper-linear, linear or bundle")
      ->check(CLI::IsMember({"paper-linear", "linear", "bundle"}));
  idfc->add_option("--robust", idf.robust, "robust loss of the bundle: none, huber or cauchy")
      ->check(CLI::IsMember({"none", "huber", "cauchy"}));
  idfc->add_option("--robust-scale", idf.robust_scale, "robust loss scale, in sigmas");
  idfc->add_flag("--drop-bad-triangles", idf.drop_bad_triangles, "leave out repeats failing the triangle check");
  idfc->add_option("--triangle-tolerance-mm", idf.triangle_tolerance_mm, "reflector triangle side tolerance (mm)");
  idfc->add_option("--noise-a-mm", idf.noise_a_mm, "tracker noise: constant part (mm)");
  idfc->add_option("--noise-b-mm-per-m", idf.noise_b_mm_per_m, "tracker noise: part per metre of distance");
  idfc->add_option("--max-iterations", idf.max_iterations, "iterations of the solver");
  add_common(idfc, &o, false);

  unsigned vseed = 1;
  std::string vout;
  auto* vmc = app.add_subcommand("validate-model", "linear error model vs the exact perturbed kinematics (Figs. 10-12)");
  vmc->add_option("--seed", vseed, "seed of the random errors (the paper's ranges)");
  vmc->add_option("--out", vout, "directory for validation.json and the CSV files");
  add_common(vmc, &o, false);

  pdcal::PlanArgs pla;
  std::string pl_plots;
  auto* plc = app.add_subcommand("plan", "choose the measurement configurations (SFFS on an observability index)");
  plc->add_option("-n", pla.n, "configurations to choose");
  plc->add_option("--index", pla.index, "observability index: OT (minimised), O1..O5 (maximised)");
  plc->add_option("--method", pla.method, "search: sffs, greedy or exchange; random: the seeded baseline");
  plc->add_option("--seed", pla.seed, "seed of --method random");
  plc->add_option("--candidates", pla.candidates, "CSV with x_mm,y_mm,z_mm,alpha_deg,beta_deg (default: the workspace grid)");
  plc->add_option("--scaling", pla.scaling, "column scaling: none (mm, rad), rms (1/RMS per configuration) or expected (0.2 mm, 0.02 deg)");
  plc->add_option("--jacobian", pla.jacobian, "auto (paper for --model paper, exact otherwise), paper or exact");
  plc->add_option("--summary", pla.summary, "summary JSON (default: the output with .json)");
  plc->add_option("--plots", pl_plots, "plot directory (the Python pdcal draws the plots; ignored here)");
  plc->add_option("-o,--output", pla.output, "plan CSV to write")->required();
  add_common(plc, &o, false);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
  }
  try {
    if (*ik) pdcal::command_ik(o, in, out);
    if (*fk) pdcal::command_fk(o, in, out);
    if (*ws) std::cout << pdcal::command_workspace(o, out);
    if (*simc) std::cout << pdcal::command_simulate(o, sim);
    if (*compc) pdcal::command_compensate(o, comp);
    if (*idc) std::cout << pdcal::command_identifiability(o, ida);
    if (*idfc) std::cout << pdcal::command_identify(o, idf_in, idf, idf_out);
    if (*vmc) std::cout << pdcal::command_validate_model(o, vseed, vout);
    if (*plc) {
      const bool tty = isatty(2) != 0;
      auto prog = [&](const pdcal::PlanProgress& p) {
        std::fprintf(stderr, "plan: cycle %d, %s, %d configurations, %s = %.6g\n", p.cycle, p.action.c_str(),
                     p.set_size, pla.index.c_str(), p.index_value);
      };
      auto stage = [&](const std::string& st, const std::string& d) {
        std::fprintf(stderr, "plan: %s (%s)\n", st.c_str(), d.c_str());
      };
      const std::string text = tty ? pdcal::command_plan(o, pla, prog, stage) : pdcal::command_plan(o, pla);
      (pla.output == "-" ? std::cerr : std::cout) << text;
      if (!pl_plots.empty()) std::cerr << "pdcal_cpp: --plots: no plots drawn here; `pdcal plan --plots DIR` draws them\n";
    }
  } catch (const std::exception& e) {
    std::cerr << "pdcal_cpp: error: " << e.what() << "\n";
    return 2;
  }
  return 0;
}
