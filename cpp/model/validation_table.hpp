// The validation's rows as a CSV table (internal: the table type is core/table.hpp's).
#pragma once
#include "core/table.hpp"
#include "pdcal/validation.hpp"

namespace pdcal {

// The rows of a case as a table (file units: mm, degrees, percent), the columns of validation_case_csv.
Table validation_case_table(const ValidationCase& c);

}  // namespace pdcal
