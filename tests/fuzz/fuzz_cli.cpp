// Command-line arguments of pdcal_cpp. The input is the argument list, one argument per line.
// The one CLI definition, run_cli of cpp/app/cli.cpp (compiled into this target), parses it;
// the commands it calls are the stubs below, which check the parsed values with the engine's
// own option parsers and run nothing: no file is read or written.
#include <iostream>
#include <vector>

#include "app/cli.hpp"
#include "app/commands.hpp"
#include "app/commands_campaign.hpp"
#include "app/commands_described.hpp"
#include "app/commands_identify.hpp"
#include "app/commands_import.hpp"
#include "app/commands_model.hpp"
#include "app/commands_plan.hpp"
#include "app/commands_second_stage.hpp"
#include "fuzz_util.hpp"

namespace {
int cli(const std::vector<std::string>& args) { return pdcal::run_cli(args, "pdcal_cpp"); }
void check_common(const pdcal::CommonOptions& o) { pdcal::structural_model_from_string(o.model); }
}  // namespace

// ---- the commands: option checks only -----------------------------------------------------
namespace pdcal {
// (run_cli records whether --mechanism names a description; the real test is commands.cpp's, whose
// object would bring the real commands along)
bool is_description(const std::string& mechanism) {
  return mechanism.size() > 5 && mechanism.rfind(".urdf") == mechanism.size() - 5;
}
void command_ik(const CommonOptions& o, const std::string&, const std::string&) { check_common(o); }
void command_fk(const CommonOptions& o, const std::string&, const std::string&) { check_common(o); }
std::string command_workspace(const CommonOptions& o, const std::string&, const std::function<void(double)>&) {
  check_common(o);
  return "";
}
std::string command_simulate(const CommonOptions& o, const SimulateCommand& c) {
  check_common(o);
  noise_kind_from_string(c.noise);
  if (!c.tracker_pose.empty()) pdcal_fuzz::require_finite(parse_tracker_pose(c.tracker_pose).matrix(), "tracker pose");
  return "";
}
void command_compensate(const CommonOptions& o, const CompensateCommand& c) {
  check_common(o);
  compensation_method_from_string(c.method);
}
std::string command_identifiability(const CommonOptions& o, const IdentifiabilityArgs&) {
  check_common(o);
  return "";
}
std::string command_identify(const CommonOptions& o, const std::string&, const IdentifyCommandOptions& io,
                             const std::string&) {
  check_common(o);
  noise_model_from_string(io.noise_model);
  parameter_set_from_string(io.fit);
  return "";
}
std::string command_import_points(const CommonOptions& o, const ImportPointsCommand&) {
  check_common(o);
  return "";
}
std::string command_validate_model(const CommonOptions& o, const ValidateModelArgs&) {
  check_common(o);
  return "";
}
std::string command_plan(const CommonOptions& o, const PlanArgs& a, const std::function<void(const PlanProgress&)>&,
                         const PlanStageFn&) {
  check_common(o);
  noise_model_from_string(a.noise_model);
  return "";
}
std::string plan_summary_path(const PlanArgs& a) { return a.summary; }
std::string command_second_stage(const CommonOptions& o, const SecondStageCommand&) {
  check_common(o);
  return "";
}
std::string command_described_study(const CommonOptions& o, const DescribedStudyCommand&) {
  check_common(o);
  return "";
}
}  // namespace pdcal

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  // Help and error texts go nowhere (libFuzzer and the sanitizers write to stderr directly).
  std::cout.setstate(std::ios::badbit);
  std::cerr.setstate(std::ios::badbit);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::vector<std::string> args;
  std::string cur;
  for (std::size_t i = 0; i < size; ++i) {
    const char ch = static_cast<char>(data[i]);
    if (ch == '\n') {
      args.push_back(cur);
      cur.clear();
    } else if (ch != '\0') {
      cur += ch;
    }
  }
  if (!cur.empty()) args.push_back(cur);
  int rc = -1;
  try {
    rc = cli(args);
  } catch (const std::exception& e) {
    pdcal_fuzz::broken(std::string("an exception escaped the CLI: ") + e.what());
  } catch (...) {
    pdcal_fuzz::broken("an exception escaped the CLI (not a std::exception)");
  }
  if (rc != pdcal::kExitOk && rc != pdcal::kExitBadInput)
    pdcal_fuzz::broken("exit status " + std::to_string(rc) + ", expected 0 or 2");
  return 0;
}
