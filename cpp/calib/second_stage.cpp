// The second compensation stage: evaluation and its file object (second_stage.hpp).
#include "pdcal/second_stage.hpp"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <set>

#include "core/json.hpp"
#include "pdcal/described_second_stage.hpp"

namespace pdcal {

using json = nlohmann::ordered_json;

bool SecondStage::has_tables() const {
  for (const auto& t : tables)
    if (!t.empty()) return true;
  return false;
}

std::vector<std::array<int, 5>> monomials(int degree) {
  std::vector<std::array<int, 5>> out;
  for (const std::vector<int>& e : monomials_of(5, degree)) out.push_back({{e[0], e[1], e[2], e[3], e[4]}});
  return out;
}

double table_error(const ActuatorTable& t, double q, int dir) noexcept {
  double e = 0;
  const std::size_t n = t.position_mm.size();
  if (n == 1) {
    e = t.error_mm[0];
  } else if (n >= 2) {
    if (q <= t.position_mm[0]) {
      e = t.error_mm[0];
    } else if (q >= t.position_mm[n - 1]) {
      e = t.error_mm[n - 1];
    } else {
      const auto it = std::upper_bound(t.position_mm.begin(), t.position_mm.end(), q);
      const std::size_t k = static_cast<std::size_t>(it - t.position_mm.begin());  // 1..n-1
      const double a = t.position_mm[k - 1], b = t.position_mm[k];
      const double w = (q - a) / (b - a);
      e = (1 - w) * t.error_mm[k - 1] + w * t.error_mm[k];
    }
  }
  return e - dir * 0.5 * t.backlash_mm;
}

Vec5 field_residual(const ResidualField& f, const Vec5& tool) noexcept {
  Vec5 r = Vec5::Zero();
  if (f.empty()) return r;
  Vec5 u;
  for (int k = 0; k < 5; ++k) u[k] = (tool[k] - f.center[k]) / f.scale[k];
  for (std::size_t t = 0; t < f.exponents.size(); ++t) {
    const double m = monomial_value(f.exponents[t].data(), 5, u.data());
    for (int c = 0; c < 5; ++c) r[c] += m * f.coefficients(static_cast<Eigen::Index>(t), c);
  }
  return r;
}

Vec5 table_commands(const SecondStage& s, const Vec5& q, const int* dir) noexcept {
  Vec5 c = q;
  for (int i = 0; i < 5; ++i) {
    const ActuatorTable& t = s.tables[i];
    if (t.empty()) continue;
    c[i] = table_command(t, q[i], dir ? dir[i] : 0);
  }
  return c;
}

// ---- the file object -------------------------------------------------------------------------
std::string second_stage_to_json(const SecondStage& s) {
  json j;
  json tabs = json::array();
  for (int i = 0; i < 5; ++i) {
    const ActuatorTable& t = s.tables[i];
    tabs.push_back({{"actuator", "g" + std::to_string(i + 1)},
                    {"position_mm", t.position_mm},
                    {"error_mm", t.error_mm},
                    {"backlash_mm", t.backlash_mm}});
  }
  j["tables"] = tabs;
  json f;
  f["degree"] = s.field.degree;
  if (!s.field.empty()) {
    f["center"] = {s.field.center[0], s.field.center[1], s.field.center[2], s.field.center[3] / kDeg,
                   s.field.center[4] / kDeg};
    f["scale"] = {s.field.scale[0], s.field.scale[1], s.field.scale[2], s.field.scale[3] / kDeg,
                  s.field.scale[4] / kDeg};
    f["units"] = "inputs and outputs x_mm y_mm z_mm alpha_deg beta_deg";
    json terms = json::array();
    for (std::size_t t = 0; t < s.field.exponents.size(); ++t) {
      json c = json::array();
      for (int k = 0; k < 5; ++k)
        c.push_back(s.field.coefficients(static_cast<Eigen::Index>(t), k) * (k < 3 ? 1.0 : 1.0 / kDeg));
      terms.push_back({{"exponents", s.field.exponents[t]}, {"coefficients", c}});
    }
    f["terms"] = terms;
  }
  j["field"] = f;
  j["fit"] = s.fit_json.empty() ? json::object() : json::parse(s.fit_json);
  return j.dump();
}

SecondStage second_stage_from_json(const std::string& text, const std::string& source) {
  const json j = parse_json(text, source);
  const JsonReader rd{source};
  const std::string K = "second_stage";
  rd.only(j, K, {"tables", "field", "fit"});
  SecondStage s;
  if (j.contains("fit")) {
    if (!j["fit"].is_object()) rd.fail(K + ".fit", "expected an object");
    if (!j["fit"].empty()) s.fit_json = j["fit"].dump();
  }
  if (j.contains("tables")) {
    const json& tabs = j["tables"];
    if (!tabs.is_array() || tabs.size() != 5) rd.fail(K + ".tables", "expected an array of 5 tables (g1..g5)");
    for (std::size_t i = 0; i < 5; ++i) {
      const std::string k = K + ".tables[" + std::to_string(i) + "]";
      const json& t = tabs[i];
      rd.only(t, k, {"actuator", "position_mm", "error_mm", "backlash_mm"});
      const json& a = rd.at(t, "actuator", k);
      if (!a.is_string() || a.get<std::string>() != "g" + std::to_string(i + 1))
        rd.fail(k + ".actuator", "expected \"g" + std::to_string(i + 1) + "\"");
      ActuatorTable& at = s.tables[i];
      at.position_mm = rd.numbers(rd.at(t, "position_mm", k), k + ".position_mm");
      at.error_mm = rd.numbers(rd.at(t, "error_mm", k), k + ".error_mm");
      at.backlash_mm = t.contains("backlash_mm") ? rd.num(t["backlash_mm"], k + ".backlash_mm") : 0.0;
      if (at.error_mm.size() != at.position_mm.size())
        rd.fail(k + ".error_mm", "expected as many values as position_mm (" + std::to_string(at.position_mm.size()) + ")");
      for (std::size_t n = 1; n < at.position_mm.size(); ++n)
        if (!(at.position_mm[n] > at.position_mm[n - 1]))
          rd.fail(k + ".position_mm", "the nodes must be strictly increasing (node " + std::to_string(n) + ")");
    }
  }
  if (j.contains("field")) {
    const json& f = j["field"];
    const std::string k = K + ".field";
    rd.only(f, k, {"degree", "center", "scale", "units", "terms"});
    const json& d = rd.at(f, "degree", k);
    if (!d.is_number_integer() || d.get<int>() < -1 || d.get<int>() > 6) rd.fail(k + ".degree", "expected an integer in -1..6");
    s.field.degree = d.get<int>();
    if (s.field.degree >= 0) {
      const std::vector<double> c = rd.numbers(rd.at(f, "center", k), k + ".center");
      const std::vector<double> sc = rd.numbers(rd.at(f, "scale", k), k + ".scale");
      if (c.size() != 5) rd.fail(k + ".center", "expected 5 numbers");
      if (sc.size() != 5) rd.fail(k + ".scale", "expected 5 numbers");
      for (int i = 0; i < 5; ++i) {
        const double u = i < 3 ? 1.0 : kDeg;
        s.field.center[i] = c[static_cast<std::size_t>(i)] * u;
        s.field.scale[i] = sc[static_cast<std::size_t>(i)] * u;
        if (!(s.field.scale[i] > 0)) rd.fail(k + ".scale[" + std::to_string(i) + "]", "must be > 0");
      }
      const json& terms = rd.at(f, "terms", k);
      if (!terms.is_array()) rd.fail(k + ".terms", "expected an array");
      s.field.coefficients.resize(static_cast<Eigen::Index>(terms.size()), 5);
      for (std::size_t t = 0; t < terms.size(); ++t) {
        const std::string kt = k + ".terms[" + std::to_string(t) + "]";
        rd.only(terms[t], kt, {"exponents", "coefficients"});
        const std::vector<double> ex = rd.numbers(rd.at(terms[t], "exponents", kt), kt + ".exponents");
        const std::vector<double> co = rd.numbers(rd.at(terms[t], "coefficients", kt), kt + ".coefficients");
        if (ex.size() != 5) rd.fail(kt + ".exponents", "expected 5 integers");
        if (co.size() != 5) rd.fail(kt + ".coefficients", "expected 5 numbers");
        std::array<int, 5> e{};
        int total = 0;
        for (int i = 0; i < 5; ++i) {
          const double v = ex[static_cast<std::size_t>(i)];
          if (v < 0 || v != std::floor(v)) rd.fail(kt + ".exponents", "expected non-negative integers");
          e[i] = static_cast<int>(v);
          total += e[i];
          s.field.coefficients(static_cast<Eigen::Index>(t), i) = co[static_cast<std::size_t>(i)] * (i < 3 ? 1.0 : kDeg);
        }
        if (total > s.field.degree) rd.fail(kt + ".exponents", "total degree above the field's degree");
        s.field.exponents.push_back(e);
      }
    }
  }
  return s;
}

}  // namespace pdcal
