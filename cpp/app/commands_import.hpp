// `import-points`: a tracker's point list and its plan -> a measurement CSV (both CLIs).
#pragma once
#include <string>

#include "app/commands.hpp"
#include "pdcal/import_points.hpp"

namespace pdcal {

struct ImportPointsCommand {
  std::string points, plan, output;
  ImportPointsOptions options;
};
// Reads both files, writes the measurement CSV (whole or not at all); returns a summary line.
// The mechanism of o (--mechanism) gives the reflector layout of the units check.
std::string command_import_points(const CommonOptions& o, const ImportPointsCommand& c);

}  // namespace pdcal
