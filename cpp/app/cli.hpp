// The one command-line definition of the engine commands (ik, fk, workspace, identifiability,
// validate-model, plan, simulate, identify, compensate): flags, help, defaults, messages and
// exit codes. pdcal_cpp's main() and the Python `pdcal` (through pdcal._core.run_cli) both
// run it, so that both programs parse and answer alike.
#pragma once
#include <string>
#include <utility>
#include <vector>

#include "app/commands.hpp"

namespace pdcal {

// Exit codes of run_cli.
constexpr int kExitOk = 0;        // done (also --help)
constexpr int kExitBadInput = 2;  // pdcal::Error or a command-line error: one line on stderr
constexpr int kExitInternal = 3;  // any other exception: one line on stderr

// What the calling program adds to the definition.
struct CliHost {
  // Subcommands the host runs itself (name, one-line help): listed in the top-level help only.
  std::vector<std::pair<std::string, std::string>> extra_commands;
  // The host draws the plots of plan --plots and validate-model --out after run_cli returns.
  bool draws_plots = false;
};

// What ran, for the host's own additions (the plots).
struct CliRun {
  std::string command;         // the subcommand that ran; empty for the top-level --help
  CommonOptions common;        // --mechanism, --errors, --model, --threads
  std::string plots;           // plan --plots
  std::string plan_csv;        // plan -o
  std::string plan_json;       // the plan's summary JSON (empty when none was written)
  std::string out_dir;         // validate-model --out
  unsigned seed = 1;           // validate-model --seed
  bool described = false;      // --mechanism named a description (URDF), not the reference or its JSON
};

// The options the engine commands share (--mechanism, --errors, --model, --threads): flag,
// help and default as the help shows them, for the host's own subcommands.
struct CliOptionDoc {
  std::string flag, help, default_value;
};
std::vector<CliOptionDoc> common_option_docs();

// Parses args (without the program name) and runs the command: output on std::cout,
// messages and progress (a line rewritten in place, only when stderr is a terminal) on
// std::cerr; std::cout is flushed before returning. Returns an exit code (kExit*).
int run_cli(const std::vector<std::string>& args, const std::string& prog, const CliHost& host = {},
            CliRun* run = nullptr);

}  // namespace pdcal
