// The measurement CSV of a described mechanism: pdcal/described_measurement.hpp.
#include "pdcal/described_measurement.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <tuple>

#include "calib/csv_fields.hpp"
#include "core/table.hpp"

namespace pdcal {

namespace {

enum class Kind { Set, Config, Repeat, Target, Actuator, Point, Time };
struct Column {
  std::string name;
  Kind kind;
  int index;    // Target: position in commanded; Actuator: actuator; Point: 3 * reflector + axis
  bool angle;   // a _deg column (degrees in the file)
};

std::vector<Column> columns(const Description& d) {
  std::vector<Column> c{{"set", Kind::Set, 0, false}, {"config", Kind::Config, 0, false}, {"repeat", Kind::Repeat, 0, false}};
  for (std::size_t i = 0; i < d.commanded.size(); ++i)
    c.push_back({pose_column(d.commanded[i]), Kind::Target, static_cast<int>(i), d.commanded[i] >= 3});
  for (std::size_t a = 0; a < d.actuated.size(); ++a) {
    const std::string n = actuator_column(d, static_cast<int>(a));
    c.push_back({n, Kind::Actuator, static_cast<int>(a), n.compare(n.size() - 4, 4, "_deg") == 0});
  }
  for (std::size_t k = 0; k < d.reflectors.size(); ++k)
    for (int x = 0; x < 3; ++x)
      c.push_back({"m" + std::to_string(k + 1) + "xyz"[x] + "_mm", Kind::Point, static_cast<int>(3 * k) + x, false});
  return c;
}

std::string stem(const std::string& name) {
  const std::size_t us = name.rfind('_');
  return us == std::string::npos ? name : name.substr(0, us);
}

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + v[i];
  return s;
}

// The field index of each column; Error naming every defect of the header.
std::vector<int> parse_header(const std::vector<Column>& cols, const CsvLine& l, const std::string& source,
                              const std::string& mechanism, int* time_field) {
  std::vector<int> field(cols.size(), -1);
  *time_field = -1;
  std::vector<std::string> errors, unknown;
  std::vector<bool> reported(cols.size(), false);
  for (std::size_t f = 0; f < l.fields.size(); ++f) {
    const std::string& name = l.fields[f];
    if (name == "time_s") {
      if (*time_field >= 0) errors.push_back("column time_s: appears twice");
      *time_field = static_cast<int>(f);
      continue;
    }
    auto it = std::find_if(cols.begin(), cols.end(), [&](const Column& c) { return c.name == name; });
    if (it != cols.end()) {
      const auto k = static_cast<std::size_t>(it - cols.begin());
      if (field[k] >= 0) errors.push_back("column " + name + ": appears twice");
      field[k] = static_cast<int>(f);
      continue;
    }
    auto same = std::find_if(cols.begin(), cols.end(), [&](const Column& c) { return c.kind != Kind::Set && stem(c.name) == stem(name); });
    if (same != cols.end() && stem(name) != name) {
      reported[static_cast<std::size_t>(same - cols.begin())] = true;
      errors.push_back("column " + name + ": wrong unit, expected " + same->name);
      continue;
    }
    unknown.push_back(name.empty() ? "(empty)" : name);
  }
  if (!unknown.empty())
    errors.push_back("unknown column" + std::string(unknown.size() > 1 ? "s " : " ") + join(unknown) + " (not of " +
                     mechanism + "'s measurements)");
  std::vector<std::string> missing;
  for (std::size_t k = 0; k < cols.size(); ++k)
    if (field[k] < 0 && !reported[k]) missing.push_back(cols[k].name);
  if (!missing.empty()) errors.push_back("missing column" + std::string(missing.size() > 1 ? "s " : " ") + join(missing));
  if (!errors.empty()) throw Error(where(source, l.line) + "header: " + join(errors));
  return field;
}

DescribedMeasurementRow parse_row(const Description& d, const std::vector<Column>& cols, const std::vector<int>& field,
                                  int time_field, const CsvLine& l, std::size_t n_fields, const std::string& source) {
  if (l.fields.size() != n_fields)
    throw Error(where(source, l.line) + std::to_string(l.fields.size()) + " fields, the header has " +
                std::to_string(n_fields));
  DescribedMeasurementRow r;
  r.line = l.line;
  r.target.resize(static_cast<Eigen::Index>(d.commanded.size()));
  r.actuators.resize(static_cast<Eigen::Index>(d.actuated.size()));
  r.points.resize(3, static_cast<Eigen::Index>(d.reflectors.size()));
  for (std::size_t k = 0; k < cols.size(); ++k) {
    const Column& c = cols[k];
    const std::string& s = l.fields[static_cast<std::size_t>(field[k])];
    std::string why;
    const auto fail = [&] { throw Error(where(source, l.line) + "column " + c.name + ": " + why); };
    if (c.kind == Kind::Set) {
      if (s != "identify" && s != "verify" && s != "drift") {
        why = "'" + s + "' is not a set, expected identify, verify or drift";
        fail();
      }
      r.set = s;
      continue;
    }
    if (c.kind == Kind::Config || c.kind == Kind::Repeat) {
      if (!parse_index(s, c.kind == Kind::Config ? r.config : r.repeat, why)) fail();
      continue;
    }
    double v = std::nan("");
    if (c.kind == Kind::Point && s.empty()) {
      r.points(c.index % 3, c.index / 3) = v;  // not observed: checked below, whole reflectors only
      continue;
    }
    if (!parse_number(s, v, why)) fail();
    if (c.angle) v *= kDeg;
    if (c.kind == Kind::Target) r.target[c.index] = v;
    if (c.kind == Kind::Actuator) r.actuators[c.index] = v;
    if (c.kind == Kind::Point) r.points(c.index % 3, c.index / 3) = v;
  }
  if (time_field >= 0) {
    std::string why;
    if (!parse_number(l.fields[static_cast<std::size_t>(time_field)], r.time_s, why))
      throw Error(where(source, l.line) + "column time_s: " + why);
    if (r.time_s < 0) throw Error(where(source, l.line) + "column time_s: negative (seconds since the campaign's start)");
  }
  for (Eigen::Index k = 0; k < r.points.cols(); ++k) {
    const int missing = static_cast<int>(r.points.col(k).array().isNaN().count());
    if (missing == 1 || missing == 2)
      throw Error(where(source, l.line) + "reflector m" + std::to_string(k + 1) + ": " + std::to_string(missing) +
                  " of its 3 cells empty (a reflector not observed has all three empty)");
  }
  return r;
}

}  // namespace

std::vector<std::string> described_measurement_columns(const Description& d) {
  std::vector<std::string> v;
  for (const Column& c : columns(d)) v.push_back(c.name);
  return v;
}

DescribedMeasurementTable parse_described_measurements(const Description& d, const std::string& text,
                                                       const std::string& source) {
  const std::vector<CsvLine> lines = csv_lines(text);
  if (lines.empty()) throw Error(where(source, 0) + "empty file, expected a header and measurement rows");
  const std::vector<Column> cols = columns(d);
  int time_field = -1;
  const std::vector<int> field = parse_header(cols, lines[0], source, d.name, &time_field);
  DescribedMeasurementTable t;
  t.source = source;
  std::map<std::tuple<std::string, int, int>, int> seen;
  for (std::size_t i = 1; i < lines.size(); ++i) {
    DescribedMeasurementRow r = parse_row(d, cols, field, time_field, lines[i], lines[0].fields.size(), source);
    const auto key = std::make_tuple(r.set, r.config, r.repeat);
    if (auto it = seen.find(key); it != seen.end())
      throw Error(where(source, r.line) + r.set + " config " + std::to_string(r.config) + " repeat " +
                  std::to_string(r.repeat) + " appears twice (also line " + std::to_string(it->second) + ")");
    seen[key] = r.line;
    t.rows.push_back(std::move(r));
  }
  if (t.rows.empty()) throw Error(where(source, 0) + "no measurement rows after the header");
  return t;
}

DescribedMeasurementTable read_described_measurements(const Description& d, const std::string& path) {
  return parse_described_measurements(d, read_file(path), path);
}

std::string format_described_measurements(const Description& d, const DescribedMeasurementTable& t) {
  const std::vector<Column> cols = columns(d);
  const bool timed = std::any_of(t.rows.begin(), t.rows.end(), [](const DescribedMeasurementRow& r) { return r.time_s >= 0; });
  std::string s;
  for (std::size_t k = 0; k < cols.size(); ++k) s += (k ? "," : "") + cols[k].name;
  s += timed ? ",time_s\n" : "\n";
  for (const DescribedMeasurementRow& r : t.rows) {
    for (std::size_t k = 0; k < cols.size(); ++k) {
      const Column& c = cols[k];
      if (k) s += ",";
      double v = 0;
      switch (c.kind) {
        case Kind::Set: s += r.set; continue;
        case Kind::Config: s += std::to_string(r.config); continue;
        case Kind::Repeat: s += std::to_string(r.repeat); continue;
        case Kind::Target: v = r.target[c.index]; break;
        case Kind::Actuator: v = r.actuators[c.index]; break;
        case Kind::Point: v = r.points(c.index % 3, c.index / 3); break;
        case Kind::Time: break;
      }
      if (std::isnan(v) && c.kind == Kind::Point) continue;  // not observed: empty
      if (!std::isfinite(v)) throw Error(t.source + ": " + r.set + " config " + std::to_string(r.config) + ": " + c.name + " is not finite");
      s += c.angle ? format_angle(v) : format_double(v);
    }
    if (timed) s += "," + format_double(std::max(0.0, r.time_s));
    s += "\n";
  }
  return s;
}

}  // namespace pdcal
