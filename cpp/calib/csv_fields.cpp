// The fields of the measurement files: calib/csv_fields.hpp.
#include "calib/csv_fields.hpp"

#include <charconv>
#include <climits>
#include <cmath>
#include <vector>

#include "pdcal/common.hpp"

namespace pdcal {

// "SOURCE:LINE: " (or "SOURCE: " without a line).
std::string where(const std::string& source, int line) {
  std::string s = source.empty() ? std::string("<measurements>") : source;
  return line > 0 ? s + ":" + std::to_string(line) + ": " : s + ": ";
}

// Locale-independent number parsing (from_chars); a leading '+' is allowed.
// Returns false and sets `why` when the field is not a finite number.
bool parse_number(const std::string& field, double& value, std::string& why) {
  if (field.empty()) {
    why = "empty field, expected a number";
    return false;
  }
  const char* b = field.data();
  const char* e = b + field.size();
  if (*b == '+' && e - b > 1 && b[1] != '-' && b[1] != '+') ++b;
  auto res = std::from_chars(b, e, value);
  if (res.ec == std::errc::result_out_of_range) {
    why = "'" + field + "' is out of the range of a double";
    return false;
  }
  if (res.ec != std::errc() || res.ptr != e) {
    why = "'" + field + "' is not a number";
    return false;
  }
  if (!std::isfinite(value)) {
    why = "'" + field + "' is not finite (NaN and inf are not measurements)";
    return false;
  }
  return true;
}

// A non-negative integer (written as an integer or an integer-valued number).
bool parse_index(const std::string& field, int& value, std::string& why) {
  double v = 0;
  if (!parse_number(field, v, why)) {
    if (why.find("not a number") != std::string::npos) why = "'" + field + "' is not an integer";
    return false;
  }
  if (v != std::floor(v)) {
    why = "'" + field + "' is not an integer";
    return false;
  }
  if (v < 0) {
    why = "'" + field + "' is negative, expected a non-negative integer";
    return false;
  }
  if (v > INT_MAX) {
    why = "'" + field + "' is too large";
    return false;
  }
  value = static_cast<int>(v);
  return true;
}

// Degrees for the file: among the doubles next to r / kDeg, the shortest one that
// parses back (times kDeg) to exactly r.
std::string format_angle(double r) {
  double d = r / kDeg;
  if (!std::isfinite(d)) return format_double(d);
  std::vector<double> cand{d};
  double up = d, down = d;
  for (int k = 0; k < 3; ++k) {
    up = std::nextafter(up, HUGE_VAL);
    down = std::nextafter(down, -HUGE_VAL);
    cand.push_back(up);
    cand.push_back(down);
  }
  std::string best;
  for (double c : cand) {
    if (c * kDeg != r) continue;
    std::string s = format_double(c);
    if (best.empty() || s.size() < best.size()) best = s;
  }
  return best.empty() ? format_double(d) : best;
}

}  // namespace pdcal
