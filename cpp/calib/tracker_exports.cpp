// Tracker exports as the vendors' software writes them (calib/tracker_exports.hpp): Leica's CSV
// export (units in brackets after two spaces, Latin-1 µ and °, time stamps with a leading
// quote, a Delete flag), a SpatialAnalyzer point export and a plain x,y,z list.
#include "calib/tracker_exports.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>
#include <regex>

namespace pdcal {
namespace detail {

double unit_scale(const std::string& u, const std::string& where) {
  if (u == "mm") return 1.0;
  if (u == "m") return 1000.0;
  if (u == "in") return 25.4;
  throw Error(where + "unit '" + u + "': expected mm, m or in");
}

double export_number(const std::string& s, const std::string& at) {
  try {
    std::size_t used = 0;
    const double v = std::stod(s, &used);
    if (used == s.size() && std::isfinite(v)) return v;
  } catch (const std::exception&) {
  }
  throw Error(at + "'" + s + "' is not a finite number");
}

namespace {

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

// Latin-1 bytes (the Leica export's µ and °) as UTF-8, for messages; UTF-8 stays as it is.
std::string printable(const std::string& s) {
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    const bool utf8_pair = c >= 0xc2 && c <= 0xdf && i + 1 < s.size() && (static_cast<unsigned char>(s[i + 1]) & 0xc0) == 0x80;
    if (utf8_pair) {
      out += s.substr(i++, 2);
    } else if (c >= 0x80) {
      out += static_cast<char>(0xc0 | (c >> 6));
      out += static_cast<char>(0x80 | (c & 0x3f));
    } else {
      out += static_cast<char>(c);
    }
  }
  return out;
}

// "X  [mm]" -> ("x", "mm"); "U(95) X  [mm]" -> ("u(95) x", "mm"); "Temperature  [°C]" ->
// ("temperature", "°C" in UTF-8); "Q0" -> ("q0", "").
void leica_name(const std::string& field, std::string* base, std::string* unit) {
  const std::size_t open = field.rfind('[');
  const std::size_t close = field.rfind(']');
  if (open == std::string::npos || close == std::string::npos || close < open) {
    *base = lower(field);
    unit->clear();
    return;
  }
  std::string b = field.substr(0, open);
  while (!b.empty() && std::isspace(static_cast<unsigned char>(b.back()))) b.pop_back();
  *base = lower(b);
  *unit = printable(field.substr(open + 1, close - open - 1));
}

// Seconds since 1970 of "'11.10.2022 15:06:48.043" (Leica: day.month.year, a leading quote)
// or "2022-10-11 15:06:48.043"; false when it is neither.
bool time_stamp(const std::string& field, double* t) {
  static const std::regex dmy(R"(^'?(\d{1,2})\.(\d{1,2})\.(\d{4})[ T]+(\d{1,2}):(\d{2}):(\d{2}(?:\.\d+)?)$)");
  static const std::regex iso(R"(^'?(\d{4})-(\d{1,2})-(\d{1,2})[ T]+(\d{1,2}):(\d{2}):(\d{2}(?:\.\d+)?)$)");
  std::smatch m;
  int y, mo, d;
  if (field.size() > 40) return false;  // no time stamp is longer (and the regex engine recurses per character)
  if (std::regex_match(field, m, dmy)) {
    d = std::stoi(m[1]);
    mo = std::stoi(m[2]);
    y = std::stoi(m[3]);
  } else if (std::regex_match(field, m, iso)) {
    y = std::stoi(m[1]);
    mo = std::stoi(m[2]);
    d = std::stoi(m[3]);
  } else {
    return false;
  }
  const int h = std::stoi(m[4]), mi = std::stoi(m[5]);
  const double s = std::stod(m[6]);
  if (mo < 1 || mo > 12 || d < 1 || d > 31 || h > 23 || mi > 59 || s >= 61) return false;
  // Days from the civil date (H. Hinnant's algorithm).
  const int yy = y - (mo <= 2 ? 1 : 0);
  const int era = yy / 400, yoe = yy - era * 400;
  const int doy = (153 * (mo + (mo > 2 ? -3 : 9)) + 2) / 5 + d - 1;
  const int doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
  const double days = era * 146097.0 + doe - 719468.0;
  *t = days * 86400.0 + h * 3600.0 + mi * 60.0 + s;
  return true;
}

// The columns of an export: each known quantity's field and unit.
struct Columns {
  std::map<std::string, int> field;  // x, y, z, u95, u95x, u95y, u95z, time, temperature, pressure, humidity, delete, name
  std::map<std::string, std::string> unit;
  std::vector<std::string> ignored;  // vendor columns pdcal does not use
};

// The quantity a header name stands for ("" when pdcal does not use it).
std::string quantity(const std::string& base, const std::string& format) {
  static const std::map<std::string, std::string> leica = {
      {"x", "x"}, {"y", "y"}, {"z", "z"}, {"u(95)", "u95"}, {"u(95) x", "u95x"}, {"u(95) y", "u95y"},
      {"u(95) z", "u95z"}, {"time stamp", "time"}, {"temperature", "temperature"}, {"pressure", "pressure"},
      {"humidity", "humidity"}, {"delete", "delete"}};
  static const std::map<std::string, std::string> sa = {
      {"x", "x"}, {"y", "y"}, {"z", "z"}, {"point", "name"}, {"point name", "name"}, {"name", "name"},
      {"target", "name"}, {"time stamp", "time"}, {"timestamp", "time"}};
  const auto& m = format == "leica" ? leica : sa;
  const auto it = m.find(base);
  return it == m.end() ? std::string() : it->second;
}

Columns export_columns(const CsvLine& h, const std::string& format, const std::string& at) {
  static const std::regex paren(R"(^(.*?)\s*(?:\(([^()]*)\)|_(mm|m|in))$)");  // SA: "X (mm)", "x_mm"
  Columns c;
  for (std::size_t f = 0; f < h.fields.size(); ++f) {
    std::string base, unit;
    leica_name(h.fields[f], &base, &unit);
    std::smatch m;
    const std::string orig = base;
    if (format != "leica" && unit.empty() && orig.size() < 64 && std::regex_match(orig, m, paren) && quantity(m[1], format) != "") {
      base = m[1];
      unit = m[2].matched ? std::string(m[2]) : std::string(m[3]);
    }
    const std::string q = quantity(base, format);
    if (q.empty()) {
      c.ignored.push_back(printable(h.fields[f]));
      continue;
    }
    if (c.field.count(q)) throw Error(at + "column " + printable(h.fields[f]) + ": appears twice");
    c.field[q] = static_cast<int>(f);
    c.unit[q] = unit;
  }
  for (const char* q : {"x", "y", "z"})
    if (!c.field.count(q)) throw Error(at + "header: missing column " + std::string(1, static_cast<char>(std::toupper(*q))) +
                                       (format == "leica" ? "  [mm] (the tracker's export has X, Y, Z)" : ""));
  if (format == "spatialanalyzer" && !c.field.count("name"))
    throw Error(at + "header: missing column Point Name (a SpatialAnalyzer export names its points)");
  return c;
}

// The length unit of x, y, z (one for all: else the file mixes units), or of one U(95) column.
std::string length_unit(const Columns& c, const std::string& units, const std::string& at) {
  std::string u;
  for (const char* q : {"x", "y", "z"}) {
    const std::string& v = lower(c.unit.at(q));
    if (!u.empty() && !v.empty() && v != u)
      throw Error(at + "mixed units: column " + std::string(1, static_cast<char>(std::toupper(*q))) + " is in " + v +
                  ", the others in " + u);
    if (!v.empty()) u = v;
  }
  if (!units.empty() && !u.empty() && units != u) throw Error(at + "the header says " + u + ", --units says " + units);
  if (u.empty()) u = units.empty() ? "mm" : units;
  unit_scale(u, at + "column X: ");
  return u;
}

double environment_value(const std::string& q, const std::string& unit, double v, const std::string& at) {
  if (q == "temperature") {
    if (!unit.empty() && unit.back() == 'F') return (v - 32.0) * 5.0 / 9.0;
    if (!unit.empty() && unit.back() != 'C') throw Error(at + "column Temperature: unit '" + unit + "': expected °C or °F");
  }
  if (q == "pressure") {
    const std::string u = lower(unit);
    if (u == "kpa") return 10 * v;
    if (u == "mmhg") return v * 1.333224;
    if (!u.empty() && u != "mbar" && u != "hpa") throw Error(at + "column Pressure: unit '" + unit + "': expected mBar, hPa, kPa or mmHg");
  }
  return v;
}

// One data row: its point (or nothing: Delete = TRUE, noted).
bool export_row(const CsvLine& l, const Columns& c, double scale, const std::string& src, ExportPoints* out,
                ExportPoint* p) {
  const std::string at = src + ":" + std::to_string(l.line) + ": ";
  auto field = [&](const std::string& q) { return l.fields[static_cast<std::size_t>(c.field.at(q))]; };
  if (c.field.count("delete") && lower(field("delete")) == "true") {
    out->notes.push_back(at + "row flagged Delete = TRUE: skipped");
    return false;
  }
  p->line = l.line;
  if (c.field.count("name")) p->name = field("name");
  if (c.field.count("time")) {  // also of a point not measured: its row's time
    double t = 0;
    if (!time_stamp(field("time"), &t))
      throw Error(at + "column Time Stamp: '" + field("time") + "' is not a time stamp (dd.mm.yyyy hh:mm:ss.sss)");
    p->time = t;
  }
  const char* xyz[3] = {"x", "y", "z"};
  if (field("x").empty() && field("y").empty() && field("z").empty()) {  // a point not measured: its place kept
    p->x.setConstant(std::nan(""));
    out->notes.push_back(at + "X, Y and Z empty: the point was not measured (its place in the order is kept)");
    return true;
  }
  for (int k = 0; k < 3; ++k) p->x[k] = export_number(field(xyz[k]), at + "column " + std::string(1, static_cast<char>(std::toupper(*xyz[k]))) + ": ") * scale;
  const char* u95[3] = {"u95x", "u95y", "u95z"};
  for (int k = 0; k < 3; ++k) {
    const std::string q = c.field.count(u95[k]) ? u95[k] : "u95";
    if (!c.field.count(q) || field(q).empty()) continue;
    const double s = unit_scale(lower(c.unit.at(q)).empty() ? "mm" : lower(c.unit.at(q)), at + "column U(95): ");
    const double u = export_number(field(q), at + "column U(95): ") * s;
    if (!(u > 0)) throw Error(at + "column U(95): must be positive");
    p->sigma[k] = u / 1.959963984540054;
  }
  const char* env[3] = {"temperature", "pressure", "humidity"};
  for (int k = 0; k < 3; ++k)
    if (c.field.count(env[k]) && !field(env[k]).empty())
      p->environment[k] = environment_value(env[k], c.unit.at(env[k]), export_number(field(env[k]), at + "column " + env[k] + ": "), at);
  return true;
}

// Times from the first point's; a repeated stamp is an error; U(95) far above the others flagged.
void check_points(const std::string& src, const Columns& c, ExportPoints* out) {
  std::map<double, int> seen;
  double t0 = 1e300;
  for (const ExportPoint& p : out->points)
    if (p.time != MeasurementRow::kNoTime) {
      auto [it, fresh] = seen.emplace(p.time, p.line);
      if (!fresh)
        throw Error(src + ":" + std::to_string(p.line) + ": column Time Stamp: the same time stamp as line " +
                    std::to_string(it->second) + " (a row exported twice?)");
      t0 = std::min(t0, p.time);
    }
  for (ExportPoint& p : out->points)
    if (p.time != MeasurementRow::kNoTime) p.time -= t0;
  std::vector<double> u;
  for (const ExportPoint& p : out->points)
    if (p.sigma.allFinite()) u.push_back(p.sigma.norm());
  if (u.size() >= 5) {
    std::nth_element(u.begin(), u.begin() + static_cast<std::ptrdiff_t>(u.size() / 2), u.end());
    const double med = u[u.size() / 2];
    for (const ExportPoint& p : out->points)
      if (p.sigma.allFinite() && p.sigma.norm() > 5 * med)
        out->notes.push_back(src + ":" + std::to_string(p.line) + ": U(95) " + format_double(1.96 * p.sigma.norm()) +
                             " mm is " + format_double(std::round(p.sigma.norm() / med * 10) / 10) +
                             " times the median of the points: flagged (the point is kept; its uncertainty weighs it)");
  }
  if (!c.ignored.empty()) {
    std::string cols;
    for (const std::string& n : c.ignored) cols += (cols.empty() ? "" : ", ") + n;
    out->notes.push_back(src + ": columns not used by pdcal (ignored): " + cols);
  }
}

bool all_numbers(const CsvLine& l) {
  for (const std::string& f : l.fields) {
    try {
      std::size_t used = 0;
      std::stod(f, &used);
      if (used != f.size()) return false;
    } catch (const std::exception&) {
      return false;
    }
  }
  return true;
}

}  // namespace

std::string export_format(const CsvLine& first) {
  if (first.fields.size() == 3 && all_numbers(first)) return "xyz";
  bool leica = false, collection = false, group = false, name = false;
  std::vector<std::string> bases;
  for (const std::string& f : first.fields) {
    const std::string l = lower(f);
    leica = leica || f.find("  [") != std::string::npos || l.rfind("u(95)", 0) == 0 || l == "time stamp";
    collection = collection || l == "collection";
    group = group || l == "group";
    name = name || l == "name" || l == "point";
    std::string b, u;
    leica_name(f, &b, &u);
    bases.push_back(b.substr(0, b.find_first_of(" (_")));
  }
  if (leica) return "leica";
  if (collection || group) return "spatialanalyzer";
  if (!name && bases.size() == 3 && bases[0] == "x" && bases[1] == "y" && bases[2] == "z") return "xyz";
  return "pdcal";
}

ExportPoints read_export(const std::vector<CsvLine>& lines, const std::string& format, const std::string& src,
                         const std::string& units) {
  ExportPoints out;
  out.format = format;
  const bool headerless = format == "xyz" && all_numbers(lines[0]);
  CsvLine header = lines[0];
  if (headerless) header.fields = {"x", "y", "z"};
  const std::string at = src + ":" + std::to_string(lines[0].line) + ": ";
  const Columns c = export_columns(header, format, at);
  out.named = c.field.count("name") > 0;
  out.unit = length_unit(c, units, at);
  const double scale = unit_scale(out.unit, at);
  for (std::size_t i = headerless ? 0 : 1; i < lines.size(); ++i) {
    const CsvLine& l = lines[i];
    if (l.fields.size() != header.fields.size())
      throw Error(src + ":" + std::to_string(l.line) + ": expected " + std::to_string(header.fields.size()) +
                  " fields, found " + std::to_string(l.fields.size()));
    ExportPoint p;
    if (export_row(l, c, scale, src, &out, &p)) out.points.push_back(p);
  }
  if (out.points.empty()) throw Error(src + ": no points after the header");
  check_points(src, c, &out);
  return out;
}

}  // namespace detail
}  // namespace pdcal
