// The CSV tables of the CLIs (poses, actuators, targets, plan): parse_table, then the
// columns the command reads, converted to engine units.
#pragma once
#include <vector>

#include "core/table.hpp"
#include "fuzz_util.hpp"

namespace pdcal_fuzz {

inline void fuzz_table(const std::uint8_t* data, std::size_t size, const std::vector<std::string>& columns) {
  run([&] {
    const pdcal::Table t = pdcal::parse_table(text(data, size), kSource);
    require_finite(t.data, "table data");
    require_finite(pdcal::table_columns(t, columns), "table columns");
    // What the commands write back must read back.
    const pdcal::Table again = pdcal::parse_table(pdcal::format_table(t), kSource);
    if (again.columns != t.columns || again.data != t.data) broken("the table does not survive format_table");
  });
}

}  // namespace pdcal_fuzz
