// Numeric CSV tables with named columns (units in the names): reading with errors that
// name the file, line and column; writing whole or not at all.
#pragma once
#include <string>
#include <vector>

#include "pdcal/common.hpp"

namespace pdcal {

// One non-empty line of a CSV text: its 1-based line number and its comma-separated fields.
struct CsvLine {
  int line = 0;
  std::vector<std::string> fields;
};
// The CSV rules of every file the engine reads: lines split at '\n'; a line that is empty after
// trimming is skipped; fields are split at every ',' (no quoting, no comments) and trimmed of
// spaces, tabs, '\r', '\f' and '\v'; a trailing ',' gives a last, empty field.
std::vector<CsvLine> csv_lines(const std::string& text);

// A numeric table: header and rows.
struct Table {
  std::string source;                // file name for messages
  std::vector<std::string> columns;  // header
  MatrixXdR data;                    // rows x columns, as written (no unit conversion)
  int column(const std::string& name) const;  // -1 when absent
};

// Parses a numeric CSV table; throws Error naming the source, line and column.
Table parse_table(const std::string& text, const std::string& source);
// read_file + parse_table, with the path as the source.
Table read_table(const std::string& path);
// The named columns, in that order, converted to engine units (_deg -> rad). A missing
// column is an error naming it and, when a column of the same quantity has another unit
// (x_m for x_mm), saying which unit is expected.
MatrixXdR table_columns(const Table& t, const std::vector<std::string>& names);
// Sets (or adds) columns from engine units (_deg columns converted to degrees).
void set_table_columns(Table* t, const std::vector<std::string>& names, const MatrixXdR& values);
// The table as CSV (format_double numbers); throws Error on a non-finite value.
std::string format_table(const Table& t);
// format_table written with write_file_atomic.
void write_table(const std::string& path, const Table& t);

// Column names used by the CLIs.
const std::vector<std::string>& pose5_columns();   // x_mm y_mm z_mm alpha_deg beta_deg
const std::vector<std::string>& q_columns();       // g1_mm .. g5_mm
const std::vector<std::string>& pose6_columns();   // pose5 + gamma_deg
const std::vector<std::string>& tool6_columns();   // tool_x_mm .. tool_gamma_deg
const std::vector<std::string>& tool_target_columns();  // tool_x_mm tool_y_mm tool_z_mm alpha_deg beta_deg (compensate)

}  // namespace pdcal
