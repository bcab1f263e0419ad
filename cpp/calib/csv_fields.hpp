// The fields of the measurement files (the reference's and a described mechanism's): numbers and
// indices as the readers take them, angles as the writers give them, and the place in messages.
#pragma once
#include <string>

namespace pdcal {

// "SOURCE:LINE: " (or "SOURCE: " without a line; "<measurements>" without a source).
std::string where(const std::string& source, int line);
// Locale-independent number parsing (from_chars); a leading '+' is allowed. Returns false and
// sets `why` when the field is not a finite number.
bool parse_number(const std::string& field, double& value, std::string& why);
// A non-negative integer (written as an integer or an integer-valued number).
bool parse_index(const std::string& field, int& value, std::string& why);
// Degrees for the file: among the doubles next to r / kDeg, the shortest one that parses back
// (times kDeg) to exactly r.
std::string format_angle(double r);

}  // namespace pdcal
