// pdcal_cpp: the compiled CLI. Same flags and formats as the Python `pdcal`; both call the
// engine's commands (pdcal/commands.hpp). Exit 0 on success, 2 on bad input.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>

#include "pdcal/commands.hpp"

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
  } catch (const std::exception& e) {
    std::cerr << "pdcal_cpp: error: " << e.what() << "\n";
    return 2;
  }
  return 0;
}
