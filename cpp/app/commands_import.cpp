#include "app/commands_import.hpp"

#include <iostream>

#include "pdcal/common.hpp"

namespace pdcal {

std::string command_import_points(const CommonOptions& o, const ImportPointsCommand& c) {
  if (c.output.empty()) throw Error("import-points: an output file (-o) is required");
  ImportPointsOptions io = c.options;
  io.layout = load_mechanism(o).nominal().reflectors;
  const MeasurementTable t = read_import_points(c.points, c.plan, io);
  write_file_atomic(c.output, format_measurements(t));
  for (const std::string& n : t.notes) std::cerr << "note: import-points: " << n << "\n";
  return "imported " + std::to_string(t.rows.size()) + " measurements from " + c.points + " into " + c.output + "\n";
}

}  // namespace pdcal
