// The second compensation stage of a described mechanism: evaluation and its file object
// (pdcal/described_second_stage.hpp).
#include "pdcal/described_second_stage.hpp"

#include <cmath>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>

#include "core/json.hpp"
#include "pdcal/mechanism.hpp"

namespace pdcal {

using json = nlohmann::ordered_json;

bool DescribedSecondStage::has_tables() const {
  for (const auto& t : tables)
    if (!t.empty()) return true;
  return false;
}

std::vector<std::vector<int>> monomials_of(int n, int degree) {
  std::vector<std::vector<int>> out;
  if (n <= 0) return out;
  std::vector<int> e(static_cast<std::size_t>(n), 0);
  std::function<void(int, int)> rec = [&](int k, int left) {
    if (k == n - 1) {
      e[static_cast<std::size_t>(k)] = left;
      out.push_back(e);
      return;
    }
    for (int v = left; v >= 0; --v) {
      e[static_cast<std::size_t>(k)] = v;
      rec(k + 1, left - v);
    }
  };
  for (int d = 0; d <= degree; ++d) rec(0, d);
  return out;
}

double table_command(const ActuatorTable& t, double q, int dir) noexcept {
  double c = q;
  for (int it = 0; it < 10; ++it) {
    const double next = q - table_error(t, c, dir);
    const double step = std::abs(next - c);
    c = next;
    if (step < 1e-13) break;
  }
  return c;
}

void described_field_residual(const DescribedResidualField& f, const double* x, double* r) noexcept {
  const int n = static_cast<int>(f.center.size());
  for (int c = 0; c < n; ++c) r[c] = 0;
  if (f.empty()) return;
  // u on the fly: at most 6 commanded coordinates
  double u[6] = {0, 0, 0, 0, 0, 0};
  for (int k = 0; k < n && k < 6; ++k) u[k] = (x[k] - f.center[k]) / f.scale[k];
  int e[6] = {0, 0, 0, 0, 0, 0};
  for (Eigen::Index t = 0; t < f.exponents.rows(); ++t) {
    for (int k = 0; k < n && k < 6; ++k) e[k] = f.exponents(t, k);
    const double m = monomial_value(e, n < 6 ? n : 6, u);
    for (int c = 0; c < n; ++c) r[c] += m * f.coefficients(t, c);
  }
}

void described_approach_start(const Description& d, double* last, int* dir) noexcept {
  for (std::size_t i = 0; i < d.actuated.size(); ++i) {
    const auto& l = d.actuator_limits[i];
    last[i] = (l[0] != 0 || l[1] != 0) ? l[0] : -std::numeric_limits<double>::infinity();
    dir[i] = 1;
  }
}

void described_approach_move(int n, const double* a, double* last, int* dir) noexcept {
  for (int i = 0; i < n; ++i) {
    dir[i] = approach_direction(a[i], last[i], dir[i]);
    last[i] = a[i];
  }
}

void described_table_commands(const DescribedSecondStage& s, const double* a, const int* dir, double* out) noexcept {
  for (std::size_t i = 0; i < s.tables.size(); ++i) {
    const ActuatorTable& t = s.tables[i];
    out[i] = t.empty() ? a[i] : table_command(t, a[i], dir ? dir[i] : 0);
  }
}

// ---- the file object -------------------------------------------------------------------------
namespace {

// File units per engine unit of a column name (<name>_deg: degrees).
double unit_of(const std::string& column) {
  return column.size() > 4 && column.compare(column.size() - 4, 4, "_deg") == 0 ? 1.0 / kDeg : 1.0;
}

std::vector<double> scaled(const std::vector<double>& v, double f) {
  std::vector<double> o(v);
  for (double& x : o) x *= f;
  return o;
}

const std::string K = "second_stage";

void read_tables(const JsonReader& rd, const json& tabs, DescribedSecondStage& s) {
  if (!tabs.is_array()) rd.fail(K + ".tables", "expected an array of tables, one per actuated joint");
  for (std::size_t i = 0; i < tabs.size(); ++i) {
    const std::string k = JsonReader::item(K + ".tables", i);
    const json& t = tabs[i];
    rd.only(t, k, {"actuator", "position", "error", "backlash"});
    const json& a = rd.at(t, "actuator", k);
    if (!a.is_string() || a.get<std::string>().empty()) rd.fail(k + ".actuator", "expected an actuator column name (<joint>_mm or <joint>_deg)");
    s.actuators.push_back(a.get<std::string>());
    const double f = unit_of(s.actuators.back());
    ActuatorTable at;
    at.position_mm = scaled(rd.numbers(rd.at(t, "position", k), k + ".position"), 1 / f);
    at.error_mm = scaled(rd.numbers(rd.at(t, "error", k), k + ".error"), 1 / f);
    at.backlash_mm = t.contains("backlash") ? rd.num(t["backlash"], k + ".backlash") / f : 0.0;
    if (at.error_mm.size() != at.position_mm.size())
      rd.fail(k + ".error", "expected as many values as position (" + std::to_string(at.position_mm.size()) + ")");
    for (std::size_t n = 1; n < at.position_mm.size(); ++n)
      if (!(at.position_mm[n] > at.position_mm[n - 1]))
        rd.fail(k + ".position", "the nodes must be strictly increasing (node " + std::to_string(n) + ")");
    s.tables.push_back(at);
  }
}

void read_field(const JsonReader& rd, const json& f, DescribedSecondStage& s) {
  const std::string k = K + ".field";
  rd.only(f, k, {"degree", "coordinates", "center", "scale", "terms"});
  const json& d = rd.at(f, "degree", k);
  if (!d.is_number_integer() || d.get<int>() < -1 || d.get<int>() > 6) rd.fail(k + ".degree", "expected an integer in -1..6");
  s.field.degree = d.get<int>();
  if (s.field.degree < 0) return;
  const json& cs = rd.at(f, "coordinates", k);
  if (!cs.is_array() || cs.empty() || cs.size() > 6) rd.fail(k + ".coordinates", "expected 1..6 commanded coordinate names (x_mm ... gamma_deg)");
  for (std::size_t i = 0; i < cs.size(); ++i) {
    if (!cs[i].is_string()) rd.fail(JsonReader::item(k + ".coordinates", i), "expected a name");
    s.coordinates.push_back(cs[i].get<std::string>());
  }
  const auto n = static_cast<Eigen::Index>(cs.size());
  const std::vector<double> c = rd.numbers(rd.at(f, "center", k), k + ".center");
  const std::vector<double> sc = rd.numbers(rd.at(f, "scale", k), k + ".scale");
  if (static_cast<Eigen::Index>(c.size()) != n) rd.fail(k + ".center", "expected " + std::to_string(n) + " numbers (one per coordinate)");
  if (static_cast<Eigen::Index>(sc.size()) != n) rd.fail(k + ".scale", "expected " + std::to_string(n) + " numbers (one per coordinate)");
  s.field.center.resize(n);
  s.field.scale.resize(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double u = unit_of(s.coordinates[static_cast<std::size_t>(i)]);
    s.field.center[i] = c[static_cast<std::size_t>(i)] / u;
    s.field.scale[i] = sc[static_cast<std::size_t>(i)] / u;
    if (!(s.field.scale[i] > 0)) rd.fail(JsonReader::item(k + ".scale", static_cast<std::size_t>(i)), "must be > 0");
  }
  const json& terms = rd.at(f, "terms", k);
  if (!terms.is_array()) rd.fail(k + ".terms", "expected an array");
  s.field.exponents.resize(static_cast<Eigen::Index>(terms.size()), n);
  s.field.coefficients.resize(static_cast<Eigen::Index>(terms.size()), n);
  for (std::size_t t = 0; t < terms.size(); ++t) {
    const std::string kt = JsonReader::item(k + ".terms", t);
    rd.only(terms[t], kt, {"exponents", "coefficients"});
    const std::vector<double> ex = rd.numbers(rd.at(terms[t], "exponents", kt), kt + ".exponents");
    const std::vector<double> co = rd.numbers(rd.at(terms[t], "coefficients", kt), kt + ".coefficients");
    if (static_cast<Eigen::Index>(ex.size()) != n) rd.fail(kt + ".exponents", "expected " + std::to_string(n) + " integers");
    if (static_cast<Eigen::Index>(co.size()) != n) rd.fail(kt + ".coefficients", "expected " + std::to_string(n) + " numbers");
    int total = 0;
    for (Eigen::Index i = 0; i < n; ++i) {
      const double v = ex[static_cast<std::size_t>(i)];
      if (v < 0 || v > 6 || v != std::floor(v)) rd.fail(kt + ".exponents", "expected integers in 0..6");
      s.field.exponents(static_cast<Eigen::Index>(t), i) = static_cast<int>(v);
      total += static_cast<int>(v);
      s.field.coefficients(static_cast<Eigen::Index>(t), i) = co[static_cast<std::size_t>(i)] / unit_of(s.coordinates[static_cast<std::size_t>(i)]);
    }
    if (total > s.field.degree) rd.fail(kt + ".exponents", "total degree above the field's degree");
  }
}

}  // namespace

std::string described_second_stage_to_json(const DescribedSecondStage& s) {
  json j;
  json tabs = json::array();
  for (std::size_t i = 0; i < s.tables.size(); ++i) {
    const ActuatorTable& t = s.tables[i];
    const std::string name = i < s.actuators.size() ? s.actuators[i] : "a" + std::to_string(i + 1);
    const double f = unit_of(name);
    tabs.push_back({{"actuator", name}, {"position", scaled(t.position_mm, f)}, {"error", scaled(t.error_mm, f)},
                    {"backlash", t.backlash_mm * f}});
  }
  j["tables"] = tabs;
  json fj;
  fj["degree"] = s.field.empty() ? -1 : s.field.degree;
  if (!s.field.empty()) {
    fj["coordinates"] = s.coordinates;
    std::vector<double> c, sc;
    for (Eigen::Index i = 0; i < s.field.center.size(); ++i) {
      const double u = unit_of(s.coordinates[static_cast<std::size_t>(i)]);
      c.push_back(s.field.center[i] * u);
      sc.push_back(s.field.scale[i] * u);
    }
    fj["center"] = c;
    fj["scale"] = sc;
    json terms = json::array();
    for (Eigen::Index t = 0; t < s.field.exponents.rows(); ++t) {
      std::vector<int> e;
      std::vector<double> co;
      for (Eigen::Index i = 0; i < s.field.exponents.cols(); ++i) {
        e.push_back(s.field.exponents(t, i));
        co.push_back(s.field.coefficients(t, i) * unit_of(s.coordinates[static_cast<std::size_t>(i)]));
      }
      terms.push_back({{"exponents", e}, {"coefficients", co}});
    }
    fj["terms"] = terms;
  }
  j["field"] = fj;
  j["fit"] = s.fit_json.empty() ? json::object() : json::parse(s.fit_json);
  return j.dump();
}

DescribedSecondStage described_second_stage_from_json(const std::string& text, const std::string& source) {
  const json j = parse_json(text, source);
  const JsonReader rd{source};
  rd.only(j, K, {"tables", "field", "fit"});
  DescribedSecondStage s;
  if (j.contains("fit")) {
    if (!j["fit"].is_object()) rd.fail(K + ".fit", "expected an object");
    if (!j["fit"].empty()) s.fit_json = j["fit"].dump();
  }
  if (j.contains("tables")) read_tables(rd, j["tables"], s);
  if (j.contains("field")) read_field(rd, j["field"], s);
  return s;
}

}  // namespace pdcal
