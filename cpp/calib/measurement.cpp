// Laser-tracker measurements: CSV, tool pose from reflectors, repeats, registration.
#include "pdcal/measurement.hpp"

#include <Eigen/SVD>
#include <algorithm>
#include <charconv>
#include <climits>
#include <cmath>
#include <map>
#include <sstream>
#include <tuple>
#include <utility>

#include "calib/csv_fields.hpp"
#include "core/table.hpp"
#include "pdcal/mechanism.hpp"
#include "pdcal/rotation.hpp"

namespace pdcal {

namespace {

// ---- column layout ----------------------------------------------------------

// What a column holds, and where its value goes in a MeasurementRow.
enum class Kind { Set, Config, Repeat, Target, Command, Point };

struct Column {
  std::string name;  // full name, with the unit
  std::string base;  // name without the unit ("x", "alpha", "g1", "m2y")
  std::string unit;  // "mm", "deg" or "" (no unit)
  Kind kind;
  int index;  // Target/Command: 0..4; Point: 3 * reflector + coordinate
};

const std::vector<Column>& columns() {
  static const std::vector<Column> cols = [] {
    std::vector<Column> c;
    c.push_back({"set", "set", "", Kind::Set, 0});
    c.push_back({"config", "config", "", Kind::Config, 0});
    c.push_back({"repeat", "repeat", "", Kind::Repeat, 0});
    const char* target[5] = {"x", "y", "z", "alpha", "beta"};
    for (int i = 0; i < 5; ++i) {
      std::string unit = i < 3 ? "mm" : "deg";
      c.push_back({std::string(target[i]) + "_" + unit, target[i], unit, Kind::Target, i});
    }
    for (int i = 0; i < 5; ++i) {
      std::string base = "g" + std::to_string(i + 1);
      c.push_back({base + "_mm", base, "mm", Kind::Command, i});
    }
    const char* xyz = "xyz";
    for (int m = 0; m < 3; ++m)
      for (int k = 0; k < 3; ++k) {
        std::string base = "m" + std::to_string(m + 1) + xyz[k];
        c.push_back({base + "_mm", base, "mm", Kind::Point, 3 * m + k});
      }
    return c;
  }();
  return cols;
}

std::string unit_word(const std::string& unit) { return unit == "deg" ? "degrees" : "millimetres"; }

// ---- small text helpers -------------------------------------------------------

std::string join(const std::vector<std::string>& v, const std::string& sep = ", ") {
  std::string out;
  for (std::size_t i = 0; i < v.size(); ++i) out += (i ? sep : "") + v[i];
  return out;
}

std::string join_lines(const std::vector<int>& v) {
  std::vector<std::string> s;
  for (int l : v) s.push_back(std::to_string(l));
  return join(s);
}

const char* kTargetNames[5] = {"x_mm", "y_mm", "z_mm", "alpha_deg", "beta_deg"};

// Repeats of one configuration must share the target and the commands (they are the
// same commanded configuration). Values of one file are compared exactly up to a
// rounding-level tolerance.
void check_same_configuration(const MeasurementRow& first, const MeasurementRow& r, const std::string& source) {
  auto differ = [](double a, double b) { return std::abs(a - b) > 1e-9 * std::max(1.0, std::abs(a)); };
  for (int i = 0; i < 5; ++i) {
    bool t = differ(first.target(i), r.target(i));
    bool c = differ(first.q(i), r.q(i));
    if (!t && !c) continue;
    std::string col = t ? kTargetNames[i] : "g" + std::to_string(i + 1) + "_mm";
    double scale = (t && i >= 3) ? 1.0 / kDeg : 1.0;
    double a = (t ? first.target(i) : first.q(i)) * scale, b = (t ? r.target(i) : r.q(i)) * scale;
    throw Error(where(source, r.line) + "column " + col + ": " + r.set + " config " + std::to_string(r.config) +
                " repeat " + std::to_string(r.repeat) + " has " + format_double(b) + " but repeat " +
                std::to_string(first.repeat) + " (line " + std::to_string(first.line) + ") has " +
                format_double(a) + ": inconsistent repeats, the repeats of a configuration must share the " +
                "target and the commands");
  }
}

int set_order(const std::string& set) {
  if (set == "identify") return 0;
  if (set == "verify") return 1;
  if (set == "drift") return 2;
  return -1;
}

Vec3 triangle_sides(const Mat3& p) {
  return Vec3((p.col(1) - p.col(2)).norm(), (p.col(2) - p.col(0)).norm(), (p.col(0) - p.col(1)).norm());
}

std::string vec_str(const Vec3& v) {
  std::ostringstream s;
  s.precision(6);
  s << std::fixed << "[" << v(0) << ", " << v(1) << ", " << v(2) << "]";
  return s.str();
}

std::string mm_str(double v) {
  std::ostringstream s;
  s.precision(4);
  s << std::fixed << v;
  return s.str();
}

}  // namespace

// ---- the measurement CSV ------------------------------------------------------

const std::vector<std::string>& measurement_columns() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const auto& c : columns()) n.push_back(c.name);
    return n;
  }();
  return names;
}

namespace {

// The header: the field index of each known column.
struct Header {
  int line = 0;
  std::size_t n_fields = 0;
  std::vector<int> field_of;  // per columns() entry
  int time_field = -1;        // the optional column time_s
  std::array<int, 5> approach_field{{-1, -1, -1, -1, -1}};  // optional approach_g1..approach_g5
  std::array<int, 12> extra_field{{-1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1}};  // optional extra_column(i)
};

// The optional column approach_g<i>: its actuator index 0..4, else -1.
// The optional number columns: environment_columns() (0..2), then sigma_columns() (3..11).
const std::string& extra_column(std::size_t i) { return i < 3 ? environment_columns()[i] : sigma_columns()[i - 3]; }
int extra_index(const std::string& name) {
  for (std::size_t i = 0; i < 12; ++i)
    if (extra_column(i) == name) return static_cast<int>(i);
  return -1;
}
double& extra_value(MeasurementRow& r, std::size_t i) {
  return i < 3 ? r.environment[static_cast<Eigen::Index>(i)]
               : r.sigma(static_cast<Eigen::Index>((i - 3) % 3), static_cast<Eigen::Index>((i - 3) / 3));
}
double extra_value(const MeasurementRow& r, std::size_t i) {
  return i < 3 ? r.environment[static_cast<Eigen::Index>(i)]
               : r.sigma(static_cast<Eigen::Index>((i - 3) % 3), static_cast<Eigen::Index>((i - 3) / 3));
}

int approach_column(const std::string& name) {
  for (int i = 0; i < 5; ++i)
    if (name == "approach_g" + std::to_string(i + 1)) return i;
  return -1;
}

// A header name that is no column: a known quantity with a wrong (or no) unit gives its error
// and marks the quantity (reported, not "missing"); else false.
bool wrong_unit_error(const std::string& name, std::vector<bool>* wrong_unit, std::vector<std::string>* errors) {
  const auto& cols = columns();
  std::size_t us = name.rfind('_');
  std::string base = us == std::string::npos ? name : name.substr(0, us);
  auto known = std::find_if(cols.begin(), cols.end(),
                            [&](const Column& c) { return !c.unit.empty() && (c.base == base || c.base == name); });
  if (known == cols.end()) return false;
  std::string unit = (known->base == name) ? "" : name.substr(us + 1);
  (*wrong_unit)[static_cast<std::size_t>(known - cols.begin())] = true;
  errors->push_back("column " + name + ": " +
                    (unit.empty() ? std::string("no unit in the name") : "wrong unit '" + unit + "'") + ", expected " +
                    known->name + " (" + unit_word(known->unit) + ")");
  return true;
}

Header parse_header(const CsvLine& l, const std::string& source) {
  const auto& cols = columns();
  Header h;
  h.line = l.line;
  h.n_fields = l.fields.size();
  h.field_of.assign(cols.size(), -1);
  std::vector<std::string> unknown, errors;
  std::vector<bool> wrong_unit(cols.size(), false);
  for (std::size_t f = 0; f < l.fields.size(); ++f) {
    const std::string& name = l.fields[f];
    if (name.empty()) {
      errors.push_back("field " + std::to_string(f + 1) + " of the header is empty");
      continue;
    }
    auto it = std::find_if(cols.begin(), cols.end(), [&](const Column& c) { return c.name == name; });
    if (it != cols.end()) {
      std::size_t k = static_cast<std::size_t>(it - cols.begin());
      if (h.field_of[k] >= 0)
        errors.push_back("column " + name + ": appears twice (fields " + std::to_string(h.field_of[k] + 1) + " and " +
                         std::to_string(f + 1) + ")");
      else
        h.field_of[k] = static_cast<int>(f);
      continue;
    }
    if (name == "time_s" && h.time_field < 0) {
      h.time_field = static_cast<int>(f);
      continue;
    }
    const int x = extra_index(name);
    if (x >= 0) {
      int& slot = h.extra_field[static_cast<std::size_t>(x)];
      if (slot >= 0) errors.push_back("column " + name + ": appears twice");
      slot = static_cast<int>(f);
      continue;
    }
    const int a = approach_column(name);
    if (a >= 0) {
      if (h.approach_field[static_cast<std::size_t>(a)] >= 0)
        errors.push_back("column " + name + ": appears twice");
      h.approach_field[static_cast<std::size_t>(a)] = static_cast<int>(f);
      continue;
    }
    if (!wrong_unit_error(name, &wrong_unit, &errors)) unknown.push_back(name);
  }
  if (!unknown.empty())
    errors.push_back(std::string(unknown.size() == 1 ? "unknown column " : "unknown columns ") + join(unknown) +
                     " (extra columns are not ignored; remove them)");
  std::vector<std::string> missing;
  for (std::size_t k = 0; k < cols.size(); ++k)
    if (h.field_of[k] < 0 && !wrong_unit[k]) missing.push_back(cols[k].name);
  if (!missing.empty())
    errors.push_back(std::string(missing.size() == 1 ? "missing column " : "missing columns ") + join(missing));
  if (!errors.empty()) throw Error(where(source, l.line) + "header: " + join(errors, "; "));
  return h;
}

// Sets the value of column c in row from its field; false (and why) when the field is bad.
bool set_field(const Column& c, const std::string& field, MeasurementRow* row, std::string* why) {
  double v = 0;
  switch (c.kind) {
    case Kind::Set:
      if (set_order(field) < 0) {
        *why = "'" + field + "' is not a set, expected identify or verify (or drift: the reference repeats)";
        return false;
      }
      row->set = field;
      return true;
    case Kind::Config: return parse_index(field, row->config, *why);
    case Kind::Repeat: return parse_index(field, row->repeat, *why);
    case Kind::Target:
      if (!parse_number(field, v, *why)) return false;
      row->target(c.index) = c.unit == "deg" ? v * kDeg : v;
      return true;
    case Kind::Command:
      if (!parse_number(field, v, *why)) return false;
      row->q(c.index) = v;
      return true;
    case Kind::Point:
      if (!parse_number(field, v, *why)) return false;
      row->points(c.index % 3, c.index / 3) = v;
      return true;
  }
  return true;
}

// A reflector is observed (three numbers) or not (three empty cells); a half-filled triple is
// an error naming the row and the first empty column.
void check_reflector_triples(const MeasurementRow& row, const std::string& source) {
  const char* xyz = "xyz";
  for (int m = 0; m < 3; ++m) {
    const int n_empty = static_cast<int>(row.points.col(m).array().isNaN().count());
    if (n_empty == 0 || n_empty == 3) continue;
    int k = 0;
    while (!std::isnan(row.points(k, m))) ++k;
    const std::string col = "m" + std::to_string(m + 1) + xyz[k] + "_mm";
    throw Error(where(source, row.line) + "column " + col + ": empty field, but reflector M" + std::to_string(m + 1) +
                " has " + std::to_string(3 - n_empty) +
                " of its three cells filled: leave all three empty (not observed) or give all three");
  }
}

MeasurementRow parse_row(const CsvLine& l, const Header& h, const std::string& source) {
  if (l.fields.size() != h.n_fields)
    throw Error(where(source, l.line) + "wrong number of fields: expected " + std::to_string(h.n_fields) +
                " (as the header on line " + std::to_string(h.line) + "), found " + std::to_string(l.fields.size()));
  const auto& cols = columns();
  MeasurementRow row;
  row.line = l.line;
  for (std::size_t k = 0; k < cols.size(); ++k) {
    const std::string& field = l.fields[static_cast<std::size_t>(h.field_of[k])];
    if (cols[k].kind == Kind::Point && field.empty()) {  // not observed: the whole triple must be empty
      row.points(cols[k].index % 3, cols[k].index / 3) = std::nan("");
      continue;
    }
    std::string why;
    if (!set_field(cols[k], field, &row, &why))
      throw Error(where(source, l.line) + "column " + cols[k].name + ": " + why);
  }
  check_reflector_triples(row, source);
  if (h.time_field >= 0) {
    std::string why;
    if (!parse_number(l.fields[static_cast<std::size_t>(h.time_field)], row.time_s, why) ||
        (row.time_s < 0 && (why = "negative, expected seconds since the campaign's start", true)))
      throw Error(where(source, l.line) + "column time_s: " + why);
  }
  for (std::size_t k = 0; k < h.extra_field.size(); ++k) {
    if (h.extra_field[k] < 0) continue;
    const std::string& f = l.fields[static_cast<std::size_t>(h.extra_field[k])];
    std::string why;
    double v = 0;
    if (f.empty()) continue;
    if (!parse_number(f, v, why) || (k >= 3 && !(v > 0) && (why = "must be positive (mm)", true)))
      throw Error(where(source, l.line) + "column " + extra_column(k) + ": " + why);
    extra_value(row, k) = v;
  }
  for (std::size_t a = 0; a < 5; ++a) {
    if (h.approach_field[a] < 0) continue;
    const std::string& f = l.fields[static_cast<std::size_t>(h.approach_field[a])];
    if (f == "1" || f == "+1") row.approach[a] = 1;
    else if (f == "-1") row.approach[a] = -1;
    else if (f == "0") row.approach[a] = 0;
    else
      throw Error(where(source, l.line) + "column approach_g" + std::to_string(a + 1) + ": '" + f +
                  "' is not an approach direction, expected 1, -1 or 0");
  }
  return row;
}

}  // namespace

MeasurementTable parse_measurements(const std::string& text, const std::string& source) {
  MeasurementTable table;
  table.source = source;
  const std::vector<CsvLine> lines = csv_lines(text);
  if (lines.empty()) throw Error(where(source, 0) + "empty file, expected a header line naming the columns");
  const Header h = parse_header(lines[0], source);
  // (set, config) -> index of its first row; (set, config, repeat) -> line.
  std::map<std::pair<std::string, int>, std::size_t> first_of_config;
  std::map<std::tuple<std::string, int, int>, int> line_of_key;
  for (std::size_t i = 1; i < lines.size(); ++i) {
    MeasurementRow row = parse_row(lines[i], h, source);
    // Unique (set, config, repeat); repeats of a configuration agree.
    auto key = std::make_tuple(row.set, row.config, row.repeat);
    auto dup = line_of_key.find(key);
    if (dup != line_of_key.end())
      throw Error(where(source, row.line) + "column repeat: " + row.set + " config " + std::to_string(row.config) +
                  " repeat " + std::to_string(row.repeat) + " duplicates line " + std::to_string(dup->second));
    line_of_key[key] = row.line;
    auto cfg = std::make_pair(row.set, row.config);
    auto first = first_of_config.find(cfg);
    if (first != first_of_config.end())
      check_same_configuration(table.rows[first->second], row, source);
    else
      first_of_config[cfg] = table.rows.size();
    table.rows.push_back(std::move(row));
  }
  if (table.rows.empty()) throw Error(where(source, h.line) + "no data rows after the header");
  return table;
}

const std::array<std::string, 3>& environment_columns() {
  static const std::array<std::string, 3> names = {"temperature_c", "pressure_hpa", "humidity_pct"};
  return names;
}

const std::array<std::string, 9>& sigma_columns() {
  static const std::array<std::string, 9> names = {"m1x_sigma_mm", "m1y_sigma_mm", "m1z_sigma_mm",
                                                   "m2x_sigma_mm", "m2y_sigma_mm", "m2z_sigma_mm",
                                                   "m3x_sigma_mm", "m3y_sigma_mm", "m3z_sigma_mm"};
  return names;
}

MeasurementTable read_measurements(const std::string& path) { return parse_measurements(read_file(path), path); }

std::string format_measurements(const MeasurementTable& table) {
  const auto& cols = columns();
  const bool timed = std::any_of(table.rows.begin(), table.rows.end(),
                                 [](const MeasurementRow& r) { return r.time_s != MeasurementRow::kNoTime; });
  // The approach columns only when some row records a direction.
  bool approach = false;
  for (const auto& r : table.rows)
    for (int a : r.approach) approach = approach || a != 0;
  const bool env = std::any_of(table.rows.begin(), table.rows.end(),
                               [](const MeasurementRow& r) { return r.environment.array().isFinite().any(); });
  const bool sig = std::any_of(table.rows.begin(), table.rows.end(),
                               [](const MeasurementRow& r) { return r.sigma.array().isFinite().any(); });
  std::string out = join(measurement_columns(), ",") + (timed ? ",time_s" : "");
  if (approach)
    for (int a = 1; a <= 5; ++a) out += ",approach_g" + std::to_string(a);
  if (env)
    for (const std::string& n : environment_columns()) out += "," + n;
  if (sig)
    for (const std::string& n : sigma_columns()) out += "," + n;
  out += "\n";
  for (const auto& r : table.rows) {
    std::vector<std::string> f;
    f.reserve(cols.size());
    for (const auto& c : cols) {
      switch (c.kind) {
        case Kind::Set: f.push_back(r.set); break;
        case Kind::Config: f.push_back(std::to_string(r.config)); break;
        case Kind::Repeat: f.push_back(std::to_string(r.repeat)); break;
        case Kind::Target:
          f.push_back(c.unit == "deg" ? format_angle(r.target(c.index)) : format_double(r.target(c.index)));
          break;
        case Kind::Command: f.push_back(format_double(r.q(c.index))); break;
        case Kind::Point: {
          const double v = r.points(c.index % 3, c.index / 3);
          f.push_back(std::isnan(v) ? std::string() : format_double(v));  // empty: not observed
          break;
        }
      }
    }
    if (timed) f.push_back(r.time_s == MeasurementRow::kNoTime ? std::string() : format_double(r.time_s));
    if (approach)
      for (int a : r.approach) f.push_back(std::to_string(a));
    for (std::size_t k = 0; k < 12; ++k)
      if (k < 3 ? env : sig) {
        const double v = extra_value(r, k);
        f.push_back(std::isfinite(v) ? format_double(v) : std::string());
      }
    out += join(f, ",") + "\n";
  }
  return out;
}

void check_actuator_limits(const MeasurementTable& table, const std::array<double, 5>& lo,
                           const std::array<double, 5>& hi) {
  for (int j = 0; j < 5; ++j)
    if (!(lo[j] <= hi[j]))
      throw Error("actuator limits of g" + std::to_string(j + 1) + ": lower limit " + format_double(lo[j]) +
                  " mm is not below the upper limit " + format_double(hi[j]) + " mm");
  for (const auto& r : table.rows) {
    for (int j = 0; j < 5; ++j) {
      double g = r.q(j);
      if (g >= lo[j] && g <= hi[j]) continue;
      std::string act = "g" + std::to_string(j + 1);
      bool below = !(g >= lo[j]);
      throw Error(where(table.source, r.line) + "column " + act + "_mm: command " + format_double(g) + " mm is " +
                  (below ? "below the lower" : "above the upper") + " stroke limit " +
                  format_double(below ? lo[j] : hi[j]) + " mm of actuator " + act + " (stroke [" +
                  format_double(lo[j]) + ", " + format_double(hi[j]) + "] mm; " + r.set + " config " +
                  std::to_string(r.config) + ")");
    }
  }
}

// ---- tool pose from the reflectors (paper Eq. 38) ------------------------------

Eigen::Isometry3d triangle_frame(const Mat3& points) {
  if (!points.allFinite()) throw Error("reflector triangle: the points are not finite");
  const Vec3 m1 = points.col(0), m2 = points.col(1), m3 = points.col(2);
  const double scale = std::max({(m2 - m3).norm(), (m3 - m1).norm(), (m1 - m2).norm()});
  const double eps = 1e-9 * std::max(scale, 1e-300);
  Vec3 rx = m2 - m3;
  if (rx.norm() <= eps) throw Error("reflector triangle is degenerate: M2 and M3 coincide");
  rx.normalize();
  Vec3 ry = m1 - 0.5 * (m2 + m3);  // towards M1; orthogonalised below
  Vec3 rz = rx.cross(ry);
  if (rz.norm() <= eps) throw Error("reflector triangle is degenerate: M1, M2 and M3 are collinear");
  rz.normalize();
  ry = rz.cross(rx);  // exactly orthogonal, so R is a proper rotation even with noise
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear().col(0) = rx;
  T.linear().col(1) = ry;
  T.linear().col(2) = rz;
  T.translation() = (m1 + m2 + m3) / 3.0;
  return T;
}

Eigen::Isometry3d tool_pose_from_reflectors(const Mat3& measured_points, const Mat3& layout) {
  // The triangle frame seen in the tracker is T_tool * T_layout (T_layout: the same
  // frame in {O3}), so T_tool = T_meas * T_layout^-1.
  return triangle_frame(measured_points) * triangle_frame(layout).inverse();
}

Mat3 reference_reflector_layout() { return Nominal().reflectors; }

TriangleCheck check_triangle(const Mat3& measured, const Mat3& layout, double tolerance_mm) {
  TriangleCheck c;
  c.sides_measured = triangle_sides(measured);
  c.sides_nominal = triangle_sides(layout);
  c.max_deviation_mm = (c.sides_measured - c.sides_nominal).cwiseAbs().maxCoeff();
  if (!std::isfinite(c.max_deviation_mm)) c.max_deviation_mm = HUGE_VAL;
  c.ok = c.max_deviation_mm <= tolerance_mm;
  return c;
}

// ---- averaging repeats ----------------------------------------------------------

std::vector<ConfigMeasurement> average_repeats(const MeasurementTable& table, const Mat3& layout,
                                               double triangle_tolerance_mm, bool drop_bad_triangles) {
  if (!(triangle_tolerance_mm >= 0))
    throw Error("triangle tolerance must be a non-negative number of mm, got " + format_double(triangle_tolerance_mm));
  triangle_frame(layout);  // throws on a degenerate layout

  // (set order, config) -> rows, in order.
  std::map<std::pair<int, int>, std::vector<const MeasurementRow*>> groups;
  for (const auto& r : table.rows) {
    int so = set_order(r.set);
    if (so == 2) continue;  // the drift set is the tracker's reference, not a configuration (calib/drift.cpp)
    if (so < 0)
      throw Error(where(table.source, r.line) + "column set: '" + r.set + "' is not a set, expected identify or verify");
    groups[{so, r.config}].push_back(&r);
  }

  std::vector<ConfigMeasurement> out;
  out.reserve(groups.size());
  for (auto& [key, rows] : groups) {
    std::stable_sort(rows.begin(), rows.end(),
                     [](const MeasurementRow* a, const MeasurementRow* b) { return a->repeat < b->repeat; });
    const MeasurementRow& first = *rows.front();
    ConfigMeasurement cm;
    cm.set = first.set;
    cm.config = first.config;
    cm.target = first.target;
    cm.q = first.q;

    std::vector<const MeasurementRow*> used;
    for (const MeasurementRow* r : rows) {
      if (r != &first) check_same_configuration(first, *r, table.source);
      if (!r->points.allFinite()) {  // a reflector not observed: no triangle (the bundle uses its points)
        cm.lines.push_back(r->line);
        cm.checks.push_back(TriangleCheck());
        ++cm.n_incomplete;
        continue;
      }
      TriangleCheck chk = check_triangle(r->points, layout, triangle_tolerance_mm);
      cm.lines.push_back(r->line);
      cm.checks.push_back(chk);
      if (chk.ok) {
        used.push_back(r);
        continue;
      }
      if (!drop_bad_triangles)
        throw Error(where(table.source, r->line) + "reflector triangle of " + r->set + " config " +
                    std::to_string(r->config) + " repeat " + std::to_string(r->repeat) + " deviates " +
                    mm_str(chk.max_deviation_mm) + " mm from the layout (tolerance " + mm_str(triangle_tolerance_mm) +
                    " mm): sides |M2-M3|, |M3-M1|, |M1-M2| measured " + vec_str(chk.sides_measured) +
                    " mm, nominal " + vec_str(chk.sides_nominal) + " mm");
      ++cm.n_rejected;
    }
    if (used.empty() && cm.n_incomplete > 0) {  // no complete triangle: kept for the point-level methods
      cm.mean_points.setConstant(std::nan(""));
      out.push_back(std::move(cm));
      continue;
    }
    if (used.empty())
      throw Error(where(table.source, 0) + first.set + " config " + std::to_string(first.config) +
                  ": every repeat failed the reflector triangle check (tolerance " + mm_str(triangle_tolerance_mm) +
                  " mm), lines " + join_lines(cm.lines) + "; no measurement is left for this configuration");

    cm.n_repeats = static_cast<int>(used.size());
    for (const MeasurementRow* r : used) cm.mean_points += r->points;
    cm.mean_points /= static_cast<double>(used.size());
    for (const MeasurementRow* r : used)
      cm.spread_mm = std::max(cm.spread_mm, (r->points - cm.mean_points).colwise().norm().maxCoeff());
    cm.tool_pose_tracker = tool_pose_from_reflectors(cm.mean_points, layout);
    out.push_back(std::move(cm));
  }
  return out;
}

// ---- registration of the tracker frame to the base frame (Eqs. 39-44) --------

Registration register_points(const Eigen::Matrix3Xd& tracker_points, const Eigen::Matrix3Xd& base_points) {
  const Eigen::Index n = tracker_points.cols();
  if (base_points.cols() != n)
    throw Error("register_points: " + std::to_string(n) + " tracker points but " +
                std::to_string(base_points.cols()) + " base points");
  if (n < 3) throw Error("register_points: at least 3 non-collinear points are needed, got " + std::to_string(n));
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!tracker_points.col(i).allFinite())
      throw Error("register_points: tracker point " + std::to_string(i) + " is not finite");
    if (!base_points.col(i).allFinite())
      throw Error("register_points: base point " + std::to_string(i) + " is not finite");
  }

  // Centre both sets (Eqs. 40-41).
  const Vec3 mt = tracker_points.rowwise().mean();
  const Vec3 mb = base_points.rowwise().mean();
  const Eigen::Matrix3Xd ct = tracker_points.colwise() - mt;
  const Eigen::Matrix3Xd cb = base_points.colwise() - mb;

  // Each set must span at least a plane, or the rotation about its line is free.
  // Collinear: every centred point lies (to rounding) on the line through the
  // centroid and the farthest point. Returns the extent (largest centred distance).
  auto check_spread = [](const Eigen::Matrix3Xd& c, const char* which) {
    Eigen::Index far = 0;
    const double extent = c.colwise().norm().maxCoeff(&far);
    if (!(extent > 0)) throw Error(std::string("register_points: rank-deficient: the ") + which + " points coincide");
    const Vec3 e = c.col(far) / extent;
    const double off_line = (c - e * (e.transpose() * c)).colwise().norm().maxCoeff();
    if (off_line <= 1e-9 * extent)
      throw Error(std::string("register_points: rank-deficient: the ") + which +
                  " points are collinear, a rotation about their line is undetermined");
    return extent;
  };
  const double st = check_spread(ct, "tracker");
  const double sb = check_spread(cb, "base");

  // z = sum b_i t_i^T = U S V^T maximises trace(R z^T) with R = U D V^T (Eqs. 43-44, with
  // the sign fix); D = diag(1, 1, det(U V^T)) keeps det(R) = +1.
  const Mat3 z = cb * ct.transpose();
  Eigen::JacobiSVD<Mat3> svd(z, Eigen::ComputeFullU | Eigen::ComputeFullV);
  if (svd.singularValues()(1) <= 1e-12 * st * sb * static_cast<double>(n))
    throw Error("register_points: rank-deficient: the point correspondences do not determine a rotation");
  const Mat3 U = svd.matrixU(), V = svd.matrixV();
  Vec3 d(1, 1, (U * V.transpose()).determinant() < 0 ? -1.0 : 1.0);
  const Mat3 R = U * d.asDiagonal() * V.transpose();

  Registration reg;
  reg.T = Eigen::Isometry3d::Identity();
  reg.T.linear() = R;
  reg.T.translation() = mb - R * mt;  // Eq. 41
  reg.residuals_mm.resize(n);
  double ss = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double r = (reg.T * Vec3(tracker_points.col(i)) - base_points.col(i)).norm();
    reg.residuals_mm(i) = r;
    ss += r * r;
  }
  reg.rms_mm = std::sqrt(ss / static_cast<double>(n));
  reg.max_mm = reg.residuals_mm.maxCoeff();
  return reg;
}

Eigen::Isometry3d pose_from_xyzabc(const Vec6& v) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = rot_xyz(v[3], v[4], v[5]);
  T.translation() = v.head<3>();
  return T;
}

Eigen::Isometry3d default_tracker_pose() {
  Vec6 v;
  v << 2500, -1800, 900, 0.3, -0.2, 2.4;
  return pose_from_xyzabc(v);
}

}  // namespace pdcal
