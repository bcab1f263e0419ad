// Command-line arguments of pdcal_cpp. The input is the argument list, one argument per line.
// The CLI11 definition of cpp/app/main.cpp (compiled into this target with `main` renamed
// pdcal_cpp_main) parses it; the commands it calls are the stubs below, which check the parsed
// values with the engine's own option parsers and run nothing: no file is read or written.
// Once the CLI lives in run_cli(args, prog) (cpp/app/cli.cpp), cli() calls that instead.
#include <iostream>
#include <vector>

#include "app/commands.hpp"
#include "app/commands_campaign.hpp"
#include "app/commands_identify.hpp"
#include "app/commands_model.hpp"
#include "app/commands_plan.hpp"
#include "fuzz_util.hpp"

int pdcal_cpp_main(int argc, char** argv);

namespace {
int cli(const std::vector<std::string>& args) {
  std::vector<std::string> storage{"pdcal_cpp"};
  storage.insert(storage.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : storage) argv.push_back(a.data());
  argv.push_back(nullptr);
  return pdcal_cpp_main(static_cast<int>(storage.size()), argv.data());
}
void check_common(const pdcal::CommonOptions& o) { pdcal::structural_model_from_string(o.model); }
}  // namespace

// ---- the commands: option checks only -----------------------------------------------------
namespace pdcal {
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
std::string command_identify(const CommonOptions& o, const std::string&, const IdentifyCommandOptions&,
                             const std::string&) {
  check_common(o);
  return "";
}
std::string command_validate_model(const CommonOptions& o, unsigned, const std::string&) {
  check_common(o);
  return "";
}
std::string command_plan(const CommonOptions& o, const PlanArgs&, const std::function<void(const PlanProgress&)>&,
                         const PlanStageFn&) {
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
  if (rc != 0 && rc != 2) pdcal_fuzz::broken("exit status " + std::to_string(rc) + ", expected 0 or 2");
  return 0;
}
