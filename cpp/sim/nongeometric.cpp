// Non-geometric errors of the virtual prototype: the file, the presets and the model
// (nongeometric.hpp; docs/nongeometric.md).
#include "pdcal/nongeometric.hpp"

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>

#include "core/json.hpp"

namespace pdcal {

using json = nlohmann::ordered_json;

namespace {

// The preset resembling the paper's experiment (docs/nongeometric.md says how it was tuned);
// data/nongeometric/paper-experiment.json is the same text (a test checks it).
const char* kPaperExperiment = R"json({
 "format": "pdcal-nongeometric",
 "version": 1,
 "description": "resembling the paper's experiment (docs/nongeometric.md): 2.8 mm / 1.1 deg before calibration, 0.28 mm / 0.17 deg after the geometric one (20 seeds, pdcal study --second-stage)",
 "geometric_error_scale": 4.6,
 "minutes_per_configuration": 1.5,
 "gravity": {"mass_kg": 60, "com_mm": [0, 0, 80], "compliance_mm_per_N": [1.2e-4, 0.9e-4, 0.9e-4, 1.5e-4, 1.5e-4]},
 "lead_screw": {"pitch_error_mm_per_m": [0.24, -0.20, 0.16, -0.30, 0.28],
                "periodic_amplitude_mm": [0.006, 0.005, 0.006, 0.004, 0.005], "period_mm": 5,
                "phase_deg": [0, 40, 80, 120, 160]},
 "backlash": {"lost_motion_mm": [0.03, 0.035, 0.03, 0.21, 0.23]},
 "thermal": {"expansion_per_K": 1.15e-5, "rise_K": 3.0, "time_constant_min": 90},
 "quantisation": {"resolution_mm": 0.001}
}
)json";

struct Reader : JsonReader {
  using JsonReader::num;
  double num(const json& o, const std::string& name, const std::string& key, double lo, double hi, double dflt) const {
    return o.contains(name) ? num(o[name], child(key, name), lo, hi) : dflt;
  }
  // A number (for every actuator) or an array of 5 numbers.
  std::array<double, 5> per_actuator(const json& o, const std::string& name, const std::string& key, double lo,
                                     double hi, const std::array<double, 5>& dflt, double scale = 1) const {
    if (!o.contains(name)) return dflt;
    const json& j = o[name];
    const std::string k = child(key, name);
    std::array<double, 5> v{};
    if (j.is_number()) {
      v.fill(num(j, k, lo, hi) * scale);
      return v;
    }
    if (!j.is_array() || j.size() != 5) fail(k, "expected a number or an array of 5 numbers (g1..g5)");
    for (std::size_t i = 0; i < 5; ++i) v[i] = num(j[i], item(k, i), lo, hi) * scale;
    return v;
  }
  Vec3 vec3(const json& o, const std::string& name, const std::string& key, const Vec3& dflt) const {
    if (!o.contains(name)) return dflt;
    const json& j = o[name];
    const std::string k = child(key, name);
    if (!j.is_array() || j.size() != 3) fail(k, "expected an array of 3 numbers");
    Vec3 v;
    for (std::size_t i = 0; i < 3; ++i) v[static_cast<Eigen::Index>(i)] = num(j[i], item(k, i), -1e6, 1e6);
    return v;
  }
};

json arr5(const std::array<double, 5>& a, double scale = 1) {
  json j = json::array();
  for (double v : a) j.push_back(v * scale);
  return j;
}

}  // namespace

NonGeometric nongeometric_from_json(const std::string& text, const std::string& source) {
  const json j = parse_json(text, source);
  const Reader rd{{source}};
  if (!j.is_object()) throw Error(source + ": expected a JSON object (pdcal-nongeometric)");
  rd.only(j, "", {"format", "version", "description", "geometric_error_scale", "minutes_per_configuration", "gravity",
                  "lead_screw", "backlash", "thermal", "quantisation"});
  if (!j.contains("format") || !j["format"].is_string() || j["format"].get<std::string>() != "pdcal-nongeometric")
    rd.fail("format", "expected \"pdcal-nongeometric\"");
  if (!j.contains("version") || !j["version"].is_number_integer() || j["version"].get<int>() != 1)
    rd.fail("version", "expected 1 (the only version this pdcal reads)");
  if (j.contains("description") && !j["description"].is_string()) rd.fail("description", "expected a string");
  NonGeometric n;
  n.source = source;
  if (j.contains("geometric_error_scale")) n.geometric_error_scale = rd.num(j["geometric_error_scale"], "geometric_error_scale", 0, 1000);
  if (j.contains("minutes_per_configuration"))
    n.seconds_per_config = 60 * rd.num(j["minutes_per_configuration"], "minutes_per_configuration", 0, 1e4);
  if (j.contains("gravity")) {
    const json& g = j["gravity"];
    rd.only(g, "gravity", {"mass_kg", "com_mm", "gravity_m_per_s2", "compliance_mm_per_N"});
    if (!g.contains("mass_kg")) rd.fail("gravity.mass_kg", "missing");
    if (!g.contains("compliance_mm_per_N")) rd.fail("gravity.compliance_mm_per_N", "missing");
    n.gravity.on = true;
    n.gravity.mass_kg = rd.num(g["mass_kg"], "gravity.mass_kg", 0, 1e5);
    n.gravity.com_mm = rd.vec3(g, "com_mm", "gravity", Vec3::Zero());
    n.gravity.gravity_m_per_s2 = rd.vec3(g, "gravity_m_per_s2", "gravity", n.gravity.gravity_m_per_s2);
    n.gravity.compliance_mm_per_N = rd.per_actuator(g, "compliance_mm_per_N", "gravity", 0, 1, {});
  }
  if (j.contains("lead_screw")) {
    const json& l = j["lead_screw"];
    rd.only(l, "lead_screw", {"pitch_error_mm_per_m", "periodic_amplitude_mm", "period_mm", "phase_deg"});
    n.lead_screw.on = true;
    n.lead_screw.pitch_error_mm_per_m = rd.per_actuator(l, "pitch_error_mm_per_m", "lead_screw", -10, 10, {});
    n.lead_screw.periodic_amplitude_mm = rd.per_actuator(l, "periodic_amplitude_mm", "lead_screw", 0, 10, {});
    n.lead_screw.period_mm = rd.per_actuator(l, "period_mm", "lead_screw", 1e-3, 1e4, n.lead_screw.period_mm);
    n.lead_screw.phase_rad = rd.per_actuator(l, "phase_deg", "lead_screw", -360, 360, {}, kDeg);
  }
  if (j.contains("backlash")) {
    const json& b = j["backlash"];
    rd.only(b, "backlash", {"lost_motion_mm"});
    if (!b.contains("lost_motion_mm")) rd.fail("backlash.lost_motion_mm", "missing");
    n.backlash.on = true;
    n.backlash.lost_motion_mm = rd.per_actuator(b, "lost_motion_mm", "backlash", 0, 10, {});
  }
  if (j.contains("thermal")) {
    const json& t = j["thermal"];
    rd.only(t, "thermal", {"expansion_per_K", "rise_K", "time_constant_min", "minutes_per_configuration"});
    if (!t.contains("rise_K")) rd.fail("thermal.rise_K", "missing");
    n.thermal.on = true;
    n.thermal.expansion_per_K = rd.num(t, "expansion_per_K", "thermal", 0, 1e-3, n.thermal.expansion_per_K);
    n.thermal.rise_K = rd.num(t["rise_K"], "thermal.rise_K", -100, 100);
    n.thermal.time_constant_s = 60 * rd.num(t, "time_constant_min", "thermal", 1e-3, 1e6, n.thermal.time_constant_s / 60);
    // The thermal section's own time step (before the one campaign clock): read as the
    // campaign clock's default, the top-level minutes_per_configuration.
    if (t.contains("minutes_per_configuration")) {
      const double s = 60 * rd.num(t["minutes_per_configuration"], "thermal.minutes_per_configuration", 0, 1e4);
      if (n.seconds_per_config >= 0 && s != n.seconds_per_config)
        rd.fail("thermal.minutes_per_configuration",
                "differs from minutes_per_configuration (one campaign clock: give it once, at the top level)");
      n.seconds_per_config = s;
    }
  }
  if (j.contains("quantisation")) {
    const json& q = j["quantisation"];
    rd.only(q, "quantisation", {"resolution_mm"});
    if (!q.contains("resolution_mm")) rd.fail("quantisation.resolution_mm", "missing");
    n.quantisation.on = true;
    n.quantisation.resolution_mm = rd.per_actuator(q, "resolution_mm", "quantisation", 0, 10, {});
  }
  return n;
}

const std::vector<std::string>& nongeometric_presets() {
  static const std::vector<std::string> p{"paper-experiment"};
  return p;
}

std::string nongeometric_preset_json(const std::string& name) {
  if (name == "paper-experiment") return kPaperExperiment;
  throw Error("nongeometric: unknown preset '" + name + "' (the presets: paper-experiment)");
}

NonGeometric read_nongeometric(const std::string& path_or_preset) {
  for (const auto& p : nongeometric_presets())
    if (path_or_preset == p) return nongeometric_from_json(nongeometric_preset_json(p), "preset " + p);
  std::ifstream probe(path_or_preset);
  if (!probe)
    throw Error(path_or_preset + ": cannot open the non-geometric errors file (nor is it a preset: paper-experiment)");
  return nongeometric_from_json(read_file(path_or_preset), path_or_preset);
}

std::string nongeometric_to_json(const NonGeometric& n) {
  json j;
  j["format"] = "pdcal-nongeometric";
  j["version"] = 1;
  j["geometric_error_scale"] = n.geometric_error_scale;
  if (n.seconds_per_config >= 0) j["minutes_per_configuration"] = n.seconds_per_config / 60;
  if (n.gravity.on) {
    const auto& g = n.gravity;
    j["gravity"] = {{"mass_kg", g.mass_kg},
                    {"com_mm", {g.com_mm[0], g.com_mm[1], g.com_mm[2]}},
                    {"gravity_m_per_s2", {g.gravity_m_per_s2[0], g.gravity_m_per_s2[1], g.gravity_m_per_s2[2]}},
                    {"compliance_mm_per_N", arr5(g.compliance_mm_per_N)}};
  }
  if (n.lead_screw.on)
    j["lead_screw"] = {{"pitch_error_mm_per_m", arr5(n.lead_screw.pitch_error_mm_per_m)},
                       {"periodic_amplitude_mm", arr5(n.lead_screw.periodic_amplitude_mm)},
                       {"period_mm", arr5(n.lead_screw.period_mm)},
                       {"phase_deg", arr5(n.lead_screw.phase_rad, 1 / kDeg)}};
  if (n.backlash.on) j["backlash"] = {{"lost_motion_mm", arr5(n.backlash.lost_motion_mm)}};
  if (n.thermal.on)
    j["thermal"] = {{"expansion_per_K", n.thermal.expansion_per_K},
                    {"rise_K", n.thermal.rise_K},
                    {"time_constant_min", n.thermal.time_constant_s / 60}};
  if (n.quantisation.on) j["quantisation"] = {{"resolution_mm", arr5(n.quantisation.resolution_mm)}};
  return j.dump(1) + "\n";
}

ErrorVector scaled_random_errors(const NonGeometric& n, unsigned seed) {
  return random_errors(seed) * n.geometric_error_scale;
}

// ---- the model ---------------------------------------------------------------------------
double thermal_rise_K(const NonGeometric& n, double t_s) {
  if (!n.thermal.on) return 0;
  return n.thermal.rise_K * (1 - std::exp(-t_s / n.thermal.time_constant_s));
}

double lead_screw_error(double pitch_error_mm_per_m, double amplitude, double period, double phase_rad, double s,
                        double travel) {
  return pitch_error_mm_per_m * 1e-3 * travel + amplitude * std::sin(2 * kPi * s / period + phase_rad);
}

double actuator_error_mm(const NonGeometric& n, int i, double q, int dir, double t_s, double lo) {
  double s = q;  // the encoder's position
  if (n.quantisation.on && n.quantisation.resolution_mm[i] > 0) {
    const double r = n.quantisation.resolution_mm[i];
    s = r * std::round(q / r);
  }
  double e = s - q;
  const double travel = s - lo;
  if (n.lead_screw.on) {
    const auto& l = n.lead_screw;
    e += lead_screw_error(l.pitch_error_mm_per_m[i], l.periodic_amplitude_mm[i], l.period_mm[i], l.phase_rad[i], s, travel);
  }
  if (n.thermal.on) e += n.thermal.expansion_per_K * thermal_rise_K(n, t_s) * travel;
  if (n.backlash.on) e -= dir * 0.5 * n.backlash.lost_motion_mm[i];
  return e;
}

NonGeometricMachine::NonGeometricMachine(const Mechanism& m, const ErrorVector& e, StructuralModel model,
                                         const NonGeometric& n)
    : n_(n), kin_(m, e, [model] {
        KinematicsOptions ko;
        ko.model = model;
        ko.check_limits = false;
        return ko;
      }()),
      nom_(m.nominal()), model_(model) {
  for (int i = 0; i < 5; ++i) last_[i] = nom_.q_lo[i];  // the machine starts at the strokes' lower ends
}

Vec5 NonGeometricMachine::gravity_deflection(const Vec6& X) const {
  Vec5 dq = Vec5::Zero();
  if (!n_.gravity.on) return dq;
  const Geometry& g = kin_.geometry();
  // q(X') and the centre of mass P(X') = p + R(alpha, beta, gamma(X')) com of the machine.
  auto eval = [&](const Vec5& X5, Vec5* q, Vec3* P) {
    IkSolution s;
    KinStatus st = ik_solve(g, X5, model_, &s, nullptr, nullptr);
    if (!st.ok()) return false;
    *q = s.q;
    *P = X5.head<3>() + rot_xyz(X5[3], X5[4], s.gamma) * n_.gravity.com_mm;
    return true;
  };
  const Vec5 X5 = X.head<5>();
  Eigen::Matrix<double, 5, 5> Jq;
  Eigen::Matrix<double, 3, 5> Jc;
  for (int k = 0; k < 5; ++k) {
    const double h = k < 3 ? 1e-4 : 1e-6;
    Vec5 a = X5, b = X5, qa, qb;
    Vec3 Pa, Pb;
    a[k] += h;
    b[k] -= h;
    if (!eval(a, &qa, &Pa) || !eval(b, &qb, &Pb)) return dq;  // at the workspace's edge: no deflection model
    Jq.col(k) = (qa - qb) / (2 * h);
    Jc.col(k) = (Pa - Pb) / (2 * h);
  }
  const Vec3 F = n_.gravity.mass_kg * n_.gravity.gravity_m_per_s2;  // N
  const Vec5 Q = Jc.transpose() * F;                                // generalized force on X' (N, N mm)
  const Vec5 f = Jq.transpose().partialPivLu().solve(Q);           // actuator forces: Q = Jq^T f
  for (int i = 0; i < 5; ++i) dq[i] = n_.gravity.compliance_mm_per_N[i] * f[i];
  return dq;
}

NonGeometricMachine::Move NonGeometricMachine::move(const Vec5& q, const std::array<int, 5>* approach,
                                                    const std::string& what, const Vec6* start) {
  Move mv;
  mv.time_s = clock_s_;
  for (int i = 0; i < 5; ++i) {
    int d;
    if (approach) {
      d = (*approach)[i];
      if (d != 1 && d != -1) throw Error(what + ": approach of g" + std::to_string(i + 1) + " must be +1 or -1");
    } else {
      d = approach_direction(q[i], last_[i], dir_[i]);
    }
    mv.approach[i] = d;
    mv.actuators[i] = q[i] + actuator_error_mm(n_, i, q[i], d, clock_s_, nom_.q_lo[i]);
  }
  Kinematics::FkResult fr;
  KinStatus st = kin_.fk_solve(mv.actuators, start, &fr);
  if (!st.ok()) throw Error(what + ": forward kinematics of the machine with errors: " + st.message());
  if (n_.gravity.on) {
    mv.actuators += gravity_deflection(fr.X);
    const Vec6 X0 = fr.X;
    st = kin_.fk_solve(mv.actuators, &X0, &fr);
    if (!st.ok()) throw Error(what + ": forward kinematics of the machine under gravity: " + st.message());
  }
  mv.X = fr.X;
  last_ = q;
  dir_ = mv.approach;
  return mv;
}

}  // namespace pdcal
