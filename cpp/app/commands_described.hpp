// The campaign's file-level commands on a described mechanism (docs/mechanisms.md), shared by both
// CLIs: `simulate --mechanism M` and `identify --mechanism M` (the commands dispatch here when
// --mechanism names a description). File units (mm, deg); outputs written whole.
#pragma once
#include <string>

#include "app/commands_campaign.hpp"
#include "app/commands_identify.hpp"
#include "pdcal/described_identification.hpp"
#include "pdcal/described_simulation.hpp"
#include "pdcal/described_study.hpp"

namespace pdcal {

// The simulation the command describes: --errors (a description's errors file) and/or
// --tolerances (drawn with --seed), else the study's tolerances over --error-set; the identify and
// verify targets from CSVs with the commanded pose columns (a plan) or drawn from the grid.
DescribedSimulation described_simulation_from_command(const DescribedModel& m, const CommonOptions& o,
                                                      const SimulateCommand& c);
std::string command_described_simulate(const CommonOptions& o, const SimulateCommand& c);

// The identification options of the command on a description; Error on the reference's options.
DescribedIdentifyOptions described_identify_options(const DescribedModel& m, const CommonOptions& o,
                                                    const IdentifyCommandOptions& io);
std::string command_described_identify(const CommonOptions& o, const std::string& measurements,
                                       const IdentifyCommandOptions& io, const std::string& out);

// study --mechanism M: the Monte Carlo of pdcal/described_study.hpp (pdcal study runs it for a description).
struct DescribedStudyCommand {
  int runs = 20;
  std::uint64_t seed = 1;
  std::string plan;  // identify targets (a plan CSV); empty: --n-identify drawn per seed
  int n_identify = 40, n_verify = 20, repeats = 3;
  std::string error_set;
  std::string tolerances;
  std::string out;   // directory for study.json
};
std::string command_described_study(const CommonOptions& o, const DescribedStudyCommand& c);

}  // namespace pdcal
