// Tracker exports: the point list read with the engine's CSV rules (core/table.hpp), names
// mapped by a pattern, units checked against the reflector layout (pdcal/import_points.hpp).
#include "pdcal/import_points.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>
#include <regex>
#include <tuple>

#include "calib/tracker_exports.hpp"
#include "core/table.hpp"

namespace pdcal {

namespace {

using detail::export_number;
using detail::unit_scale;

struct PointColumns {
  int name = -1, x = -1, y = -1, z = -1, time = -1, sigma = -1;
  std::string unit;  // of x, y, z as the header says ("" when it does not)
};

// "x [m]", "x (m)", "x_m", "x" -> base "x", unit "m".
void split_name(const std::string& field, std::string* base, std::string* unit) {
  static const std::regex re(R"(^([A-Za-z]+)\s*(?:[\[(]\s*([A-Za-z]+)\s*[\])]|_([A-Za-z]+))?$)");
  std::smatch mt;
  std::string f = field;
  std::transform(f.begin(), f.end(), f.begin(), [](unsigned char c) { return std::tolower(c); });
  if (!std::regex_match(f, mt, re)) {
    *base = f;
    unit->clear();
    return;
  }
  *base = mt[1];
  *unit = mt[2].matched ? std::string(mt[2]) : mt[3].matched ? std::string(mt[3]) : std::string();
}

PointColumns point_columns(const CsvLine& h, const std::string& src) {
  PointColumns c;
  const std::string at = src + ":" + std::to_string(h.line) + ": ";
  for (std::size_t f = 0; f < h.fields.size(); ++f) {
    std::string base, unit;
    split_name(h.fields[f], &base, &unit);
    int* slot = base == "name" || base == "point" ? &c.name
                : base == "x"                     ? &c.x
                : base == "y"                     ? &c.y
                : base == "z"                     ? &c.z
                : base == "time"                  ? &c.time
                : base == "sigma" || base == "u"  ? &c.sigma
                                                  : nullptr;
    if (!slot) throw Error(at + "column " + h.fields[f] + ": unknown (expected name, x, y, z, time [s], sigma)");
    if (*slot >= 0) throw Error(at + "column " + h.fields[f] + ": appears twice");
    *slot = static_cast<int>(f);
    if (slot == &c.x || slot == &c.y || slot == &c.z) {
      if (!unit.empty()) unit_scale(unit, at + "column " + h.fields[f] + ": ");
      if (!c.unit.empty() && !unit.empty() && unit != c.unit)
        throw Error(at + "column " + h.fields[f] + ": unit " + unit + " differs from " + c.unit);
      if (!unit.empty()) c.unit = unit;
    }
    if (slot == &c.time && !unit.empty() && unit != "s")
      throw Error(at + "column " + h.fields[f] + ": time must be in seconds (time [s])");
  }
  for (auto [v, n] : {std::pair<int, const char*>{c.name, "name"}, {c.x, "x"}, {c.y, "y"}, {c.z, "z"}})
    if (v < 0) throw Error(at + "header: missing column " + n);
  return c;
}

// The pattern as a regex with groups config, repeat, reflector (in *order).
std::regex pattern_regex(const std::string& p, std::vector<int>* order) {
  static const char* keys[3] = {"{config}", "{repeat}", "{reflector}"};
  std::string re;
  for (std::size_t i = 0; i < p.size();) {
    int k = -1;
    for (int j = 0; j < 3; ++j)
      if (p.compare(i, std::string(keys[j]).size(), keys[j]) == 0) k = j;
    if (k >= 0) {
      if (std::find(order->begin(), order->end(), k) != order->end())
        throw Error("--pattern '" + p + "': " + keys[k] + " appears twice");
      order->push_back(k);
      re += "(\\d+)";
      i += std::string(keys[k]).size();
      continue;
    }
    if (std::isalnum(static_cast<unsigned char>(p[i])) == 0) re += '\\';
    re += p[i++];
  }
  if (order->size() != 3) throw Error("--pattern '" + p + "': needs {config}, {repeat} and {reflector}");
  return std::regex(re);
}

// The plan's rows: set, config, target (rad) and commands.
struct PlanRows {
  std::vector<MeasurementRow> rows;
};
PlanRows plan_rows(const std::string& text, const std::string& src) {
  const Table t = parse_table(text, src);
  const MatrixXdR pose = table_columns(t, pose5_columns());
  const MatrixXdR q = table_columns(t, q_columns());
  const int dc = t.column("drift_check");
  PlanRows p;
  int n_id = 0, n_dr = 0;
  for (Eigen::Index i = 0; i < t.data.rows(); ++i) {
    MeasurementRow r;
    const bool drift = dc >= 0 && t.data(i, dc) != 0;
    r.set = drift ? "drift" : "identify";
    r.config = drift ? n_dr++ : n_id++;
    r.target = pose.row(i).transpose();
    r.q = q.row(i).transpose();
    p.rows.push_back(r);
  }
  if (p.rows.empty()) throw Error(src + ": no data rows");
  return p;
}

// A point of the list.
struct Point {
  int line;
  Vec3 x;
  double time;
  Vec3 environment;
  Vec3 sigma;  // per axis, mm (NaN: none)
};
using Key = std::tuple<int, int, int>;  // plan row, repeat, reflector 0..2

// The engine's own point list (name, x, y, z, time, sigma) as export points.
detail::ExportPoints read_pdcal_points(const std::vector<CsvLine>& lines, const std::string& src,
                                       const ImportPointsOptions& o) {
  const PointColumns c = point_columns(lines[0], src);
  if (!o.units.empty() && !c.unit.empty() && o.units != c.unit)
    throw Error(src + ":" + std::to_string(lines[0].line) + ": the header says " + c.unit + ", --units says " + o.units);
  detail::ExportPoints ex;
  ex.format = "pdcal";
  ex.named = true;
  ex.unit = !o.units.empty() ? o.units : !c.unit.empty() ? c.unit : "mm";
  const double scale = unit_scale(ex.unit, "--units: ");
  for (std::size_t i = 1; i < lines.size(); ++i) {
    const CsvLine& l = lines[i];
    const std::string at = src + ":" + std::to_string(l.line) + ": ";
    if (l.fields.size() != lines[0].fields.size())
      throw Error(at + "expected " + std::to_string(lines[0].fields.size()) + " fields, found " +
                  std::to_string(l.fields.size()));
    detail::ExportPoint p;
    p.line = l.line;
    p.name = l.fields[static_cast<std::size_t>(c.name)];
    const int xyz[3] = {c.x, c.y, c.z};
    for (int k = 0; k < 3; ++k) p.x[k] = export_number(l.fields[static_cast<std::size_t>(xyz[k])], at + "column " + lines[0].fields[static_cast<std::size_t>(xyz[k])] + ": ") * scale;
    if (c.time >= 0) p.time = export_number(l.fields[static_cast<std::size_t>(c.time)], at + "column time: ");
    if (c.sigma >= 0) {
      const double s = export_number(l.fields[static_cast<std::size_t>(c.sigma)], at + "column sigma: ");
      if (!(s > 0)) throw Error(at + "column sigma: must be positive");
      p.sigma = Vec3::Constant(s * scale);
    }
    ex.points.push_back(p);
  }
  if (ex.points.empty()) throw Error(src + ": no points after the header");
  return ex;
}

// The points keyed by their names through the pattern.
std::map<Key, Point> by_names(const detail::ExportPoints& ex, const std::string& src, const ImportPointsOptions& o,
                              std::size_t n_plan) {
  std::vector<int> order;
  const std::regex re = pattern_regex(o.pattern, &order);
  std::map<Key, Point> pts;
  for (const detail::ExportPoint& ep : ex.points) {
    const std::string at = src + ":" + std::to_string(ep.line) + ": ";
    const std::string& name = ep.name;
    std::smatch mt;
    if (!std::regex_match(name, mt, re))
      throw Error(at + "point '" + name + "' does not match the naming pattern " + o.pattern +
                  " (--order plan maps the rows in measurement order instead)");
    int v[3];
    static const char* const kField[3] = {"configuration", "repeat", "reflector"};
    for (int k = 0; k < 3; ++k) {
      const int f = order[static_cast<std::size_t>(k)];
      const std::string digits = mt[k + 1];
      if (digits.size() > 7)  // more than any plan or campaign has (and than an int holds, for long ones)
        throw Error(at + "point '" + name + "' names " + kField[f] + " " + digits + ": too large");
      v[f] = std::stoi(digits);
    }
    if (v[0] >= static_cast<int>(n_plan))
      throw Error(at + "point '" + name + "' names configuration " + std::to_string(v[0]) + ", the plan has rows 0.." +
                  std::to_string(n_plan - 1));
    if (v[2] < 1 || v[2] > 3) throw Error(at + "point '" + name + "' names reflector " + std::to_string(v[2]) + ", expected 1..3");
    auto [it, fresh] = pts.emplace(Key{v[0], v[1], v[2] - 1}, Point{ep.line, ep.x, ep.time, ep.environment, ep.sigma});
    if (!fresh) throw Error(at + "point '" + name + "' duplicates line " + std::to_string(it->second.line));
  }
  return pts;
}

// The points in measurement order: plan row, then repeat, then reflector 1..3.
std::map<Key, Point> by_order(const detail::ExportPoints& ex, const std::string& src, const ImportPointsOptions& o,
                              std::size_t n_plan) {
  const std::size_t n = ex.points.size(), per_repeat = 3 * n_plan;
  std::size_t repeats = static_cast<std::size_t>(std::max(0, o.repeats));
  if (repeats == 0) {
    if (n % per_repeat != 0)
      throw Error(src + ": " + std::to_string(n) + " points in measurement order do not fill the plan's " +
                  std::to_string(n_plan) + " rows x 3 reflectors a whole number of times (give --repeats, or name " +
                  "the points and use --pattern)");
    repeats = n / per_repeat;
  }
  if (n > repeats * per_repeat || (n < repeats * per_repeat && !o.allow_missing))
    throw Error(src + ": " + std::to_string(n) + " points in measurement order, the plan's " + std::to_string(n_plan) +
                " rows x " + std::to_string(repeats) + " repeats x 3 reflectors are " +
                std::to_string(repeats * per_repeat) + (n < repeats * per_repeat ? " (--allow-missing leaves the last ones empty)" : ""));
  std::map<Key, Point> pts;
  for (std::size_t i = 0; i < n; ++i) {
    const detail::ExportPoint& ep = ex.points[i];
    const int row = static_cast<int>(i / (3 * repeats)), rep = static_cast<int>(i / 3 % repeats), k = static_cast<int>(i % 3);
    pts.emplace(Key{row, rep, k}, Point{ep.line, ep.x, ep.time, ep.environment, ep.sigma});
  }
  return pts;
}

std::map<Key, Point> read_points(const std::string& text, const std::string& src, const ImportPointsOptions& o,
                                 std::size_t n_plan, std::string* unit, std::vector<std::string>* notes) {
  const std::vector<CsvLine> lines = csv_lines(text);
  if (lines.empty()) throw Error(src + ": empty file, expected a header (name, x, y, z)");
  if (o.order != "auto" && o.order != "names" && o.order != "plan")
    throw Error("--order '" + o.order + "': expected auto, names or plan");
  const std::string format = detail::export_format(lines[0]);
  const detail::ExportPoints ex =
      format == "pdcal" ? read_pdcal_points(lines, src, o) : detail::read_export(lines, format, src, o.units);
  *unit = ex.unit;
  *notes = ex.notes;
  if (o.order == "names" && !ex.named)
    throw Error(src + ": the " + format + " export has no point names: --order plan maps its rows in measurement order");
  const bool names = ex.named && o.order != "plan";
  return names ? by_names(ex, src, o, n_plan) : by_order(ex, src, o, n_plan);
}

// Wrong units: the mean side of the complete triangles against the layout's.
void check_scale(const MeasurementTable& t, const std::string& src, const std::string& unit, const Mat3& layout) {
  double meas = 0, nom = 0;
  for (const auto& r : t.rows) {
    if (!r.points.allFinite()) continue;
    const TriangleCheck c = check_triangle(r.points, layout, 0);
    meas += c.sides_measured.sum();
    nom += c.sides_nominal.sum();
  }
  if (nom == 0) return;
  const double ratio = meas / nom;
  if (std::abs(ratio - 1) <= 0.05) return;
  throw Error(src + ": the reflector triangles are " + format_double(ratio) + " times the layout's size read as " +
              unit + ": the point list is in other units (give --units mm, m or in, or a header such as x [m])");
}

}  // namespace

MeasurementTable import_points(const std::string& points, const std::string& points_source, const std::string& plan,
                               const std::string& plan_source, const ImportPointsOptions& o) {
  const PlanRows pr = plan_rows(plan, plan_source);
  std::string unit;
  std::vector<std::string> notes;
  const std::map<Key, Point> pts = read_points(points, points_source, o, pr.rows.size(), &unit, &notes);
  int max_repeat = 0;
  for (const auto& [k, p] : pts) max_repeat = std::max(max_repeat, std::get<1>(k));
  MeasurementTable t;
  t.source = points_source;
  t.notes = notes;
  for (std::size_t i = 0; i < pr.rows.size(); ++i)
    for (int rep = 0; rep <= max_repeat; ++rep) {
      MeasurementRow r = pr.rows[i];
      r.repeat = rep;
      int found = 0;
      Vec3 env = Vec3::Zero();
      Eigen::Vector3i n_env = Eigen::Vector3i::Zero();
      for (int k = 0; k < 3; ++k) {
        auto it = pts.find(Key{static_cast<int>(i), rep, k});
        // A point not measured (X, Y, Z empty in the export) still gives the row its time.
        const bool listed = it != pts.end();
        if (listed && it->second.time != MeasurementRow::kNoTime)
          r.time_s = r.time_s == MeasurementRow::kNoTime ? it->second.time : std::min(r.time_s, it->second.time);
        if (!listed || !it->second.x.allFinite()) {
          if (!o.allow_missing)
            throw Error(points_source + ": missing point of plan row " + std::to_string(i) + " (" + r.set + " config " +
                        std::to_string(r.config) + ") repeat " + std::to_string(rep) + " reflector " +
                        std::to_string(k + 1) + " (--allow-missing leaves it empty)");
          r.points.col(k).setConstant(std::nan(""));
          continue;
        }
        ++found;
        r.points.col(k) = it->second.x;
        r.sigma.col(k) = it->second.sigma;
        r.line = r.line ? r.line : it->second.line;
        for (int e = 0; e < 3; ++e)
          if (std::isfinite(it->second.environment[e])) {
            env[e] += it->second.environment[e];
            ++n_env[e];
          }
      }
      for (int e = 0; e < 3; ++e)
        if (n_env[e] > 0) r.environment[e] = env[e] / n_env[e];  // the row's mean
      if (found > 0) t.rows.push_back(r);
    }
  check_scale(t, points_source, unit, o.layout);
  return t;
}

MeasurementTable read_import_points(const std::string& points_path, const std::string& plan_path,
                                    const ImportPointsOptions& o) {
  return import_points(read_file(points_path), points_path, read_file(plan_path), plan_path, o);
}

}  // namespace pdcal
