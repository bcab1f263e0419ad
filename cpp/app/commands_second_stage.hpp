// `second-stage` (both CLIs): fits the second compensation stage on the identification rows
// of a campaign's measurements and a geometric calibration of them, and writes the
// calibration with it (version 2). second_stage_fit.hpp has the method. With --mechanism naming a
// description: its described calibration and measurements (described_second_stage_fit.hpp), the
// stage under the calibration file's "second_stage" key.
#pragma once
#include <string>

#include "app/commands.hpp"
#include "pdcal/described_second_stage_fit.hpp"
#include "pdcal/second_stage_fit.hpp"

namespace pdcal {

struct SecondStageCommand {
  std::string measurements;       // measurement CSV (the campaign the calibration was identified from)
  std::string calibration;        // geometric calibration JSON
  std::string output;             // calibration JSON to write
  std::string forms = "tables,field";  // tables | field | tables,field
  int folds = SecondStageOptions{}.folds;
  int max_degree = SecondStageOptions{}.max_degree;
};
// Parses "tables", "field", "tables,field" into the options; throws Error naming --forms.
SecondStageOptions second_stage_options(const SecondStageCommand& c);
// Fits, writes the calibration, returns the summary text.
std::string command_second_stage(const CommonOptions& o, const SecondStageCommand& c);
// The summary of a fit (the chosen sizes, the residuals, the cross-validation table).
std::string format_second_stage_fit(const SecondStageFit& f);
// The same of a described mechanism's fit (second-stage --mechanism DESCRIPTION).
std::string format_described_second_stage_fit(const DescribedSecondStageFit& f);

}  // namespace pdcal
