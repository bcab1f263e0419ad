#include "pdcal/mechanism.hpp"

#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "core/random.hpp"
#include "core/json.hpp"
#include "pdcal/kinematics.hpp"

namespace pdcal {
using json = nlohmann::ordered_json;

const std::array<ErrorInfo, kNumErrors>& error_table() {
  static const std::array<ErrorInfo, kNumErrors> t{{
      {"g1", false},  {"c1x", false}, {"c1y", false}, {"c1z", false}, {"b1x", false}, {"b1y", false},
      {"b1z", false}, {"l1", false},  {"phi1", true}, {"g2", false},  {"c2x", false}, {"c2y", false},
      {"c2z", false}, {"b2x", false}, {"b2y", false}, {"b2z", false}, {"phi2", true}, {"l2", false},
      {"l3", false},  {"l4", false},  {"l5", false},  {"g4", false},  {"g3", false},  {"c3x", false},
      {"c3y", false}, {"c3z", false}, {"b3x", false}, {"b3y", false}, {"b3z", false}, {"phi3", true},
      {"l6", false},  {"l7", false},  {"l8", false},  {"l9", false},  {"g5", false},  {"tx", false},
      {"ty", false},  {"tz", false},  {"x0", false},  {"y0", false},  {"z0", false},  {"a0", true},
      {"b0", true},   {"c0", true},
  }};
  return t;
}

int error_index(const std::string& name) {
  const auto& t = error_table();
  for (int i = 0; i < kNumErrors; ++i)
    if (name == t[i].name) return i;
  throw Error("unknown geometric error '" + name + "'");
}

std::string error_key(int i) {
  const auto& t = error_table();
  return std::string(t[i].name) + (t[i].angle ? "_deg" : "_mm");
}

std::string to_string(StructuralModel m) { return m == StructuralModel::Paper ? "paper" : "joint-axes"; }
StructuralModel structural_model_from_string(const std::string& s) {
  if (s == "paper") return StructuralModel::Paper;
  if (s == "joint-axes") return StructuralModel::JointAxes;
  throw Error("unknown structural model '" + s + "' (expected paper or joint-axes)");
}

Nominal::Nominal() {
  const double r = 80.0, s = r * std::sqrt(3.0) / 2.0;
  reflectors.col(0) = Vec3(0, r, 0);
  reflectors.col(1) = Vec3(s, -r / 2, 0);
  reflectors.col(2) = Vec3(-s, -r / 2, 0);
}

Vec3 Nominal::c(int i) const {
  if (i == 0) return Vec3(0, 2 * d / 3, 0);
  if (i == 1) return Vec3(d, -d / 3, 0);
  return Vec3(-d, -d / 3, 0);
}

Geometry make_geometry(const Nominal& n, const ErrorVector& e) { return make_geometry_t<double>(n, e.data()); }

Mechanism::Mechanism() = default;

Vec5 Mechanism::home() const {
  Vec5 h;
  for (int k = 0; k < 5; ++k) h[k] = 0.5 * (nom_.grid[k].lo + nom_.grid[k].hi);
  return h;
}

// ---- JSON helpers that name the key ---------------------------------------------------
namespace {

struct Reader {
  std::string source;
  std::string where(const std::string& key) const { return source + ": key '" + key + "'"; }
  const json& member(const json& obj, const std::string& parent, const std::string& key) const {
    std::string full = parent.empty() ? key : parent + "." + key;
    if (!obj.is_object()) throw Error(where(parent) + ": expected an object");
    auto it = obj.find(key);
    if (it == obj.end()) throw Error(source + ": missing key '" + full + "'");
    return *it;
  }
  void only(const json& obj, const std::string& parent, const std::set<std::string>& allowed) const {
    if (!obj.is_object()) throw Error(where(parent) + ": expected an object");
    for (auto it = obj.begin(); it != obj.end(); ++it)
      if (!allowed.count(it.key()))
        throw Error(source + ": unknown key '" + (parent.empty() ? it.key() : parent + "." + it.key()) + "'");
  }
  double number(const json& v, const std::string& key) const {
    if (!v.is_number()) throw Error(where(key) + ": expected a number");
    double x = v.get<double>();
    if (!std::isfinite(x)) throw Error(where(key) + ": not a finite number");
    return x;
  }
  std::vector<double> numbers(const json& v, const std::string& key, size_t n) const {
    if (!v.is_array() || v.size() != n)
      throw Error(where(key) + ": expected an array of " + std::to_string(n) + " numbers");
    std::vector<double> out;
    for (size_t i = 0; i < n; ++i) out.push_back(number(v[i], key + "[" + std::to_string(i) + "]"));
    return out;
  }
};

const char* kAxisKeys[5] = {"x_mm", "y_mm", "z_mm", "alpha_deg", "beta_deg"};
// The largest workspace grid (its poses alone take 4 GB); its size is then an int.
constexpr double kMaxGridConfigurations = 1e8;

}  // namespace

Mechanism Mechanism::from_json(const std::string& text, const std::string& source) {
  Reader r{source};
  json j = parse_json(text, source);
  if (!j.is_object()) throw Error(source + ": expected a JSON object");
  r.only(j, "", {"format", "version", "name", "geometry", "tool", "actuator_limits_mm", "workspace"});
  const json& fmt = r.member(j, "", "format");
  if (!fmt.is_string() || fmt.get<std::string>() != "pdcal-mechanism")
    throw Error(r.where("format") + ": expected \"pdcal-mechanism\"");
  if (r.number(r.member(j, "", "version"), "version") != 1) throw Error(r.where("version") + ": only version 1 is known");
  Mechanism m;
  Nominal& n = m.nom_;
  if (j.contains("name")) {
    if (!j["name"].is_string()) throw Error(r.where("name") + ": expected a string");
    n.name = j["name"].get<std::string>();
  }
  const json& g = r.member(j, "", "geometry");
  std::set<std::string> gkeys{"d_mm", "h_mm", "phi1_deg", "phi2_deg", "phi3_deg"};
  for (int i = 1; i <= 9; ++i) gkeys.insert("l" + std::to_string(i) + "_mm");
  r.only(g, "geometry", gkeys);
  n.d = r.number(r.member(g, "geometry", "d_mm"), "geometry.d_mm");
  n.h = r.number(r.member(g, "geometry", "h_mm"), "geometry.h_mm");
  for (int i = 0; i < 3; ++i) {
    std::string k = "phi" + std::to_string(i + 1) + "_deg";
    n.phi[i] = r.number(r.member(g, "geometry", k), "geometry." + k) * kDeg;
  }
  for (int i = 1; i <= 9; ++i) {
    std::string k = "l" + std::to_string(i) + "_mm";
    n.l[i] = r.number(r.member(g, "geometry", k), "geometry." + k);
  }
  const json& t = r.member(j, "", "tool");
  r.only(t, "tool", {"t_mm", "reflectors_mm"});
  auto tv = r.numbers(r.member(t, "tool", "t_mm"), "tool.t_mm", 3);
  n.t = Vec3(tv[0], tv[1], tv[2]);
  const json& refl = r.member(t, "tool", "reflectors_mm");
  if (!refl.is_array() || refl.size() != 3) throw Error(r.where("tool.reflectors_mm") + ": expected 3 points");
  for (int i = 0; i < 3; ++i) {
    auto v = r.numbers(refl[i], "tool.reflectors_mm[" + std::to_string(i) + "]", 3);
    n.reflectors.col(i) = Vec3(v[0], v[1], v[2]);
  }
  const json& lim = r.member(j, "", "actuator_limits_mm");
  r.only(lim, "actuator_limits_mm", {"g1", "g2", "g3", "g4", "g5"});
  for (int i = 0; i < 5; ++i) {
    std::string k = "g" + std::to_string(i + 1);
    auto v = r.numbers(r.member(lim, "actuator_limits_mm", k), "actuator_limits_mm." + k, 2);
    n.q_lo[i] = v[0];
    n.q_hi[i] = v[1];
  }
  const json& ws = r.member(j, "", "workspace");
  double grid_size = 1;
  r.only(ws, "workspace", {kAxisKeys[0], kAxisKeys[1], kAxisKeys[2], kAxisKeys[3], kAxisKeys[4]});
  for (int k = 0; k < 5; ++k) {
    std::string key = std::string("workspace.") + kAxisKeys[k];
    auto v = r.numbers(r.member(ws, "workspace", kAxisKeys[k]), key, 3);
    double s = k >= 3 ? kDeg : 1.0;
    if (v[2] < 1 || v[2] != std::floor(v[2])) throw Error(r.where(key) + ": the count must be a whole number >= 1");
    if (v[2] > kMaxGridConfigurations)
      throw Error(r.where(key) + ": the count must not exceed " + format_double(kMaxGridConfigurations));
    n.grid[k] = GridAxis{v[0] * s, v[1] * s, static_cast<int>(v[2])};
    grid_size *= v[2];
  }
  if (grid_size > kMaxGridConfigurations)
    throw Error(r.where("workspace") + ": the grid has " + format_double(grid_size) + " configurations, more than " +
                format_double(kMaxGridConfigurations));
  m.validate(source);
  return m;
}

Mechanism Mechanism::from_file(const std::string& path) { return from_json(read_file(path), path); }

std::string Mechanism::to_json() const {
  const Nominal& n = nom_;
  json j;
  j["format"] = "pdcal-mechanism";
  j["version"] = 1;
  j["name"] = n.name;
  json g;
  g["d_mm"] = n.d;
  g["h_mm"] = n.h;
  for (int i = 0; i < 3; ++i) g["phi" + std::to_string(i + 1) + "_deg"] = n.phi[i] / kDeg;
  for (int i = 1; i <= 9; ++i) g["l" + std::to_string(i) + "_mm"] = n.l[i];
  j["geometry"] = g;
  json refl = json::array();
  for (int i = 0; i < 3; ++i) refl.push_back({n.reflectors(0, i), n.reflectors(1, i), n.reflectors(2, i)});
  j["tool"] = {{"t_mm", {n.t[0], n.t[1], n.t[2]}}, {"reflectors_mm", refl}};
  json lim;
  for (int i = 0; i < 5; ++i) lim["g" + std::to_string(i + 1)] = {n.q_lo[i], n.q_hi[i]};
  j["actuator_limits_mm"] = lim;
  json ws;
  for (int k = 0; k < 5; ++k) {
    double s = k >= 3 ? 1.0 / kDeg : 1.0;
    ws[kAxisKeys[k]] = {n.grid[k].lo * s, n.grid[k].hi * s, n.grid[k].count};
  }
  j["workspace"] = ws;
  return j.dump(2) + "\n";
}

void Mechanism::validate(const std::string& source) const {
  const Nominal& n = nom_;
  auto bad = [&](const std::string& key, const std::string& why) { throw Error(source + ": key '" + key + "': " + why); };
  if (!(n.d > 0)) bad("geometry.d_mm", "must be a positive length");
  if (!(n.h >= 0)) bad("geometry.h_mm", "must not be negative");
  for (int i = 1; i <= 9; ++i)
    if (!(n.l[i] > 0)) bad("geometry.l" + std::to_string(i) + "_mm", "must be a positive length");
  for (int i = 0; i < 5; ++i)
    if (!(n.q_lo[i] < n.q_hi[i]))
      bad("actuator_limits_mm.g" + std::to_string(i + 1), "the lower limit must be below the upper one");
  for (int k = 0; k < 5; ++k)
    if (!(n.grid[k].lo <= n.grid[k].hi)) bad(std::string("workspace.") + kAxisKeys[k], "min must not exceed max");
  // The reflectors must be distinct and span a triangle.
  for (int i = 0; i < 3; ++i)
    if ((n.reflectors.col(i) - n.reflectors.col((i + 1) % 3)).norm() < 1e-6)
      bad("tool.reflectors_mm", "reflectors " + std::to_string(i + 1) + " and " + std::to_string((i + 1) % 3 + 1) +
                                    " coincide");
  Vec3 a = n.reflectors.col(1) - n.reflectors.col(0), b = n.reflectors.col(2) - n.reflectors.col(0);
  if (a.cross(b).norm() < 1e-6 * std::max(1.0, a.squaredNorm())) bad("tool.reflectors_mm", "the three reflectors are collinear");
  // Each sub-loop must be able to close for some actuator length within its stroke.
  for (int limb = 0; limb < 2; ++limb) {
    double lc = n.l[4 + 4 * limb], ld = n.l[5 + 4 * limb];
    int act = 3 + limb;
    double lo = std::max(n.q_lo[act], std::fabs(lc - ld)), hi = std::min(n.q_hi[act], lc + ld);
    if (!(lo < hi))
      bad("actuator_limits_mm.g" + std::to_string(act + 1),
          "the sub-loop cannot close: no length in the stroke lies between |l" + std::to_string(4 + 4 * limb) +
              " - l" + std::to_string(5 + 4 * limb) + "| and their sum");
  }
  // The home pose (the workspace's centre) must be reachable within the strokes.
  Geometry g = make_geometry(n, ErrorVector::Zero());
  IkSolution s;
  KinStatus st = ik_solve(g, home(), StructuralModel::Paper, &s, &n.q_lo, &n.q_hi);
  if (!st.ok()) bad("workspace", "the home pose (the workspace's centre) cannot be reached: " + st.message());
}

// ---- errors files ---------------------------------------------------------------------
ErrorVector errors_from_json(const std::string& text, const std::string& source) {
  json j = parse_json(text, source);
  if (!j.is_object() || !j.contains("errors")) throw Error(source + ": missing key 'errors'");
  const json& e = j["errors"];
  if (!e.is_object()) throw Error(source + ": key 'errors': expected an object");
  ErrorVector w = ErrorVector::Zero();
  for (auto it = e.begin(); it != e.end(); ++it) {
    const std::string key = it.key();
    auto us = key.rfind('_');
    if (us == std::string::npos) throw Error(source + ": key 'errors." + key + "': a unit suffix (_mm or _deg) is required");
    std::string name = key.substr(0, us), unit = key.substr(us + 1);
    int idx;
    try {
      idx = error_index(name);
    } catch (const Error&) {
      throw Error(source + ": key 'errors." + key + "': unknown geometric error '" + name + "'");
    }
    bool angle = error_table()[idx].angle;
    if ((angle && unit != "deg") || (!angle && unit != "mm"))
      throw Error(source + ": key 'errors." + key + "': " + name + " is " + (angle ? "an angle: use " : "a length: use ") +
                  name + (angle ? "_deg" : "_mm"));
    if (!it.value().is_number() || !std::isfinite(it.value().get<double>()))
      throw Error(source + ": key 'errors." + key + "': expected a finite number");
    w[idx] = it.value().get<double>() * (angle ? kDeg : 1.0);
  }
  return w;
}

ErrorVector read_errors(const std::string& path) { return errors_from_json(read_file(path), path); }

std::string errors_to_json(const ErrorVector& e) {
  json j, errs;
  for (int i = 0; i < kNumErrors; ++i) errs[error_key(i)] = e[i] / (error_table()[i].angle ? kDeg : 1.0);
  j["errors"] = errs;
  return j.dump(2) + "\n";
}

ErrorVector random_errors(unsigned seed, double length_mm, double angle_deg) {
  Rng rng = Rng::unmixed(seed);
  ErrorVector e;
  for (int i = 0; i < kNumErrors; ++i) {
    const double u = rng.uniform();
    double r = error_table()[i].angle ? angle_deg * kDeg : length_mm;
    e[i] = (2 * u - 1) * r;
  }
  return e;
}

int approach_direction(double q, double last, int previous) noexcept {
  return q > last ? 1 : q < last ? -1 : previous;
}

}  // namespace pdcal
