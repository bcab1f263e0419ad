// File-level commands of the error-model area, shared by both CLIs (pdcal_cpp and the Python
// pdcal): `identifiability` and `validate-model`. Each throws pdcal::Error on bad input.
#pragma once
#include <string>

#include "app/commands.hpp"
#include "pdcal/described_identifiability.hpp"
#include "pdcal/described_validation.hpp"
#include "pdcal/identifiability.hpp"
#include "pdcal/validation.hpp"

namespace pdcal {

struct IdentifiabilityArgs {
  int n = 60;                  // configurations drawn from the grid (when no file is given)
  unsigned seed = 1;
  std::string configurations;  // CSV with x_mm,y_mm,z_mm,alpha_deg,beta_deg; empty: draw from the grid
  std::string order;  // comma-separated error names; empty: the paper's order; "paper-reordered": paper_reordered_names()
  std::string scaling = "none";
  std::string method = "auto";  // auto | paper | exact
  double relative_tolerance = 0;
  std::string output;           // JSON file; empty: none
  std::string error_set;        // a described mechanism's: full (empty) or one of its pdcal.error_sets
  std::string prior;            // a described mechanism's tolerances file (its generic names); empty: none
};
// Parses "b1y,b2y, l2" into names (spaces trimmed); throws Error on an empty name.
std::vector<std::string> parse_name_list(const std::string& s, const std::string& what);
// Runs the analysis; returns the terminal text; writes the JSON when args.output is set.
ModelIdentifiability run_identifiability(const CommonOptions& o, const IdentifiabilityArgs& a);
// On a described mechanism (--mechanism FILE.urdf or a shipped name): its generic errors
// (described_identifiability), the configurations drawn from its workspace grid or read from
// --configurations (its commanded coordinates' columns).
DescribedIdentifiability run_described_identifiability(const CommonOptions& o, const IdentifiabilityArgs& a);
std::string command_identifiability(const CommonOptions& o, const IdentifiabilityArgs& a);

struct ValidateModelArgs {
  unsigned seed = ValidationOptions{}.seed;
  std::string out;                // directory; empty: none
  std::string error_set;          // a described mechanism's: full (empty) or one of its pdcal.error_sets
  int n = DescribedValidationOptions{}.n;
};
// validate-model: runs validate_model and returns the terminal table; with out_dir writes
// validation.json and one CSV per case (validation_<case>.csv) there (the directory is
// created). The Python CLI adds the PNG plots. On a described mechanism: validate_described_model
// (its generic errors over its workspace grid), validation.json and validation_described.csv.
ValidationResult run_validate_model(const CommonOptions& o, unsigned seed);
std::string command_validate_model(const CommonOptions& o, const ValidateModelArgs& a);

}  // namespace pdcal
