// The calibration file (JSON, format "pdcal-calibration", version 1), the pose-error metric
// and its statistics.
#include "pdcal/calibration.hpp"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "core/json.hpp"

namespace pdcal {

using json = nlohmann::ordered_json;

std::vector<std::string> Calibration::identified_names() const {
  std::vector<std::string> v;
  for (int i = 0; i < kNumErrors; ++i)
    if (identified[i]) v.push_back(error_table()[i].name);
  return v;
}
const std::vector<std::string>& fixed_source_names() {
  static const std::vector<std::string> names{"registration", "linear", "nominal"};
  return names;
}

std::vector<std::string> Calibration::fixed_names() const {
  std::vector<std::string> v;
  for (int i = 0; i < kNumErrors; ++i)
    if (!identified[i]) v.push_back(error_table()[i].name);
  return v;
}

// ---- statistics -----------------------------------------------------------------------------
void tool_pose_error(const Vec6& reached, const Vec6& target, double* dp_mm, double* dom_deg, double* dab_deg) {
  *dp_mm = (reached.head<3>() - target.head<3>()).norm();
  Vec3 d;
  for (int k = 0; k < 3; ++k) d[k] = std::remainder(reached[3 + k] - target[3 + k], 2 * kPi);
  *dom_deg = d.norm() / kDeg;
  *dab_deg = d.head<2>().norm() / kDeg;
}

ErrorStats error_stats(const PoseErrors& e, const std::string& set) {
  ErrorStats s;
  int n = 0;
  for (std::size_t i = 0; i < e.set.size(); ++i) {
    if (!set.empty() && e.set[i] != set) continue;
    const Eigen::Index k = static_cast<Eigen::Index>(i);
    ++n;
    s.mean_position_mm += e.position_mm[k];
    s.mean_orientation_deg += e.orientation_deg[k];
    s.mean_alpha_beta_deg += e.alpha_beta_deg[k];
    s.max_position_mm = std::max(s.max_position_mm, e.position_mm[k]);
    s.max_orientation_deg = std::max(s.max_orientation_deg, e.orientation_deg[k]);
    s.max_alpha_beta_deg = std::max(s.max_alpha_beta_deg, e.alpha_beta_deg[k]);
  }
  if (n > 0) {
    s.mean_position_mm /= n;
    s.mean_orientation_deg /= n;
    s.mean_alpha_beta_deg /= n;
  }
  return s;
}

// ---- the calibration file ------------------------------------------------------------------------
namespace {
double file_scale(int i) { return error_table()[i].angle ? 1.0 / kDeg : 1.0; }

json stats_json(const ErrorStats& s) {
  return json{{"mean_position_mm", s.mean_position_mm},     {"max_position_mm", s.max_position_mm},
              {"mean_orientation_deg", s.mean_orientation_deg}, {"max_orientation_deg", s.max_orientation_deg},
              {"mean_alpha_beta_deg", s.mean_alpha_beta_deg},   {"max_alpha_beta_deg", s.max_alpha_beta_deg}};
}
json pose_errors_json(const PoseErrors& e) {
  json j;
  j["set"] = e.set;
  j["config"] = e.config;
  j["position_mm"] = std::vector<double>(e.position_mm.data(), e.position_mm.data() + e.position_mm.size());
  j["orientation_deg"] =
      std::vector<double>(e.orientation_deg.data(), e.orientation_deg.data() + e.orientation_deg.size());
  j["alpha_beta_deg"] = std::vector<double>(e.alpha_beta_deg.data(), e.alpha_beta_deg.data() + e.alpha_beta_deg.size());
  j["identify"] = stats_json(error_stats(e, "identify"));
  j["verify"] = stats_json(error_stats(e, "verify"));
  return j;
}
// The drift section (issue 11b): rates in rad/h and mm/h, the reference per time.
json drift_json(const DriftEstimate& d) {
  auto v3 = [](const Vec3& v) { return std::vector<double>{v.x(), v.y(), v.z()}; };
  json j;
  j["time_basis"] = d.time_basis;
  j["rotation_rad_per_h"] = v3(d.rotation_rad_per_h);
  j["translation_mm_per_h"] = v3(d.translation_mm_per_h);
  j["centre_mm"] = v3(d.centre_mm);
  j["max_displacement_mm"] = d.max_displacement_mm;
  j["reference"] = {{"time_s", d.time_s}, {"displacement_mm", d.displacement_mm}, {"residual_mm", d.residual_mm}};
  j["warning_mm"] = d.warning_mm;
  j["warning"] = d.warning;
  return j;
}
// The keys of the prior, the combinations, the predicted accuracy and the tolerance check.
void write_accuracy_keys(const Calibration& c, json* j) {
  if (!c.prior_source.empty()) {
    json tol, mean;
    for (int i = 0; i < kNumErrors; ++i)
      if (c.prior_sigma[i] > 0) {
        tol[error_key(i)] = c.prior_sigma[i] * file_scale(i);
        mean[error_key(i)] = c.prior_mean[i] * file_scale(i);
      }
    (*j)["prior"] = {{"source", c.prior_source}, {"tolerances", tol}, {"mean", mean}, {"scaled_rank", c.scaled_rank}};
  }
  json comb = json::array();
  for (const auto& e : c.combinations) {
    json terms = json::array();
    for (const auto& [name, coef] : e.terms) terms.push_back({name, coef});
    comb.push_back({{"sigma_tolerances", e.sigma}, {"text", e.text}, {"terms", terms}});
  }
  (*j)["combinations"] = comb;
  if (c.predicted_mean.position_mm.size() > 0) (*j)["predicted_accuracy"] = pose_errors_json(c.predicted_mean);
  json tc = json::array();
  for (const auto& f : c.tolerance_check)
    tc.push_back({{"error", error_key(f.index)}, {"value", f.value * file_scale(f.index)},
                  {"stddev", f.stddev * file_scale(f.index)}, {"tolerance", f.tolerance * file_scale(f.index)}});
  (*j)["tolerance_check"] = tc;
}

}  // namespace

// Partial observations, gross outliers and the noise model (optional keys).
static void observations_to_json(const Calibration& c, json* j) {
  const Observations& o = c.observations;
  (*j)["observations"] = {{"rows", o.rows},
                          {"rows_incomplete", o.rows_incomplete},
                          {"points_expected", o.points_expected},
                          {"points_observed", o.points_observed},
                          {"configs_without_triangle", o.configs_without_triangle},
                          {"notes", o.notes}};
  json out = json::array();
  for (const OutlierPoint& p : c.outliers)
    out.push_back({{"set", p.set}, {"config", p.config}, {"repeat", p.repeat}, {"reflector", p.reflector},
                   {"line", p.line}, {"residual_sigmas", p.sigmas}});
  (*j)["outliers"] = {{"threshold_sigmas", c.outlier_threshold_sigmas}, {"points", out}};
  if (!c.noise_model_json.empty()) (*j)["noise_model"] = json::parse(c.noise_model_json);
  if (!c.noise.available) return;
  const NoiseEstimate& n = c.noise;
  json e;
  e["estimated"] = n.estimated;
  e["datasheet"] = json::parse(n.datasheet_json);
  e["per_metre"] = n.per_metre;
  e["iterations"] = n.iterations;
  e["distance_mm"] = {n.min_distance_mm, n.mean_distance_mm, n.max_distance_mm};
  e["radial_mm"] = n.radial_mm;
  e["transverse_mm"] = n.transverse_mm;
  e["datasheet_radial_mm"] = n.datasheet_radial_mm;
  e["datasheet_transverse_mm"] = n.datasheet_transverse_mm;
  e["redundancy_radial"] = n.redundancy_radial;
  e["redundancy_transverse"] = n.redundancy_transverse;
  e["repeatability"] = {{"radial_mm", n.repeat_radial_mm}, {"transverse_mm", n.repeat_transverse_mm}, {"dof", n.repeat_dof}};
  e["datasheet_off"] = n.datasheet_off;
  (*j)["noise_estimation"] = e;
  (*j)["global_test"] = {{"omega", n.omega},
                         {"redundancy", n.redundancy},
                         {"variance_factor", n.variance_factor},
                         {"chi2_95", {n.chi2_lower, n.chi2_upper}},
                         {"passed", n.global_test_passed},
                         {"datasheet_variance_factor", n.datasheet_variance_factor},
                         {"datasheet_passed", n.datasheet_test_passed}};
}

std::string calibration_to_json(const Calibration& c) {
  json j;
  j["format"] = "pdcal-calibration";
  j["version"] = c.second_stage.empty() ? 1 : 2;
  j["structural_model"] = to_string(c.model);
  j["method"] = c.method;
  json errs, ident, sd;
  for (int i = 0; i < kNumErrors; ++i) {
    errs[error_key(i)] = c.errors[i] * file_scale(i);
    ident[error_key(i)] = c.identified[i];
    if (std::isfinite(c.stddev[i]))
      sd[error_key(i)] = c.stddev[i] * file_scale(i);
    else
      sd[error_key(i)] = nullptr;  // no covariance
  }
  j["errors"] = errs;
  j["identified"] = ident;
  json fixed = json::object();
  for (int i = 0; i < kNumErrors; ++i)
    if (!c.identified[i] && !c.fixed_source[i].empty()) fixed[error_key(i)] = c.fixed_source[i];
  j["fixed"] = fixed;
  j["stddev"] = sd;
  std::vector<std::string> keys;
  Eigen::MatrixXd covf = c.covariance;
  for (std::size_t a = 0; a < c.identified_indices.size(); ++a) {
    keys.push_back(error_key(c.identified_indices[a]));
    for (std::size_t b = 0; b < c.identified_indices.size(); ++b)
      if (static_cast<Eigen::Index>(a) < covf.rows() && static_cast<Eigen::Index>(b) < covf.cols())
        covf(static_cast<Eigen::Index>(a), static_cast<Eigen::Index>(b)) *=
            file_scale(c.identified_indices[a]) * file_scale(c.identified_indices[b]);
  }
  if (c.covariance_available)
    j["covariance"] = {{"keys", keys}, {"matrix", matrix_json(covf)}, {"correlation", matrix_json(c.correlation)}};
  else
    j["covariance"] = nullptr;
  j["warnings"] = c.warnings;
  j["tracker_to_base"] = matrix_json(c.tracker_to_base.matrix());
  json res;
  res["rank"] = c.rank;
  res["registration_rms_mm"] = c.registration_rms_mm;
  res["rms_point_residual_mm"] = c.rms_point_residual_mm;
  res["n_rejected_repeats"] = c.n_rejected;
  res["point_residuals_mm"] = matrix_json(c.point_residuals_mm);
  res["repeat_spread_mm"] =
      std::vector<double>(c.repeat_spread_mm.data(), c.repeat_spread_mm.data() + c.repeat_spread_mm.size());
  res["before"] = pose_errors_json(c.before);
  res["after"] = pose_errors_json(c.after);
  if (c.covariance_available) res["predicted_sd"] = pose_errors_json(c.predicted_sd);
  j["residuals"] = res;
  j["solver"] = {{"method", c.summary.method},         {"iterations", c.summary.iterations},
                 {"initial_cost", c.summary.initial_cost}, {"final_cost", c.summary.final_cost},
                 {"termination", c.summary.termination},   {"converged", c.summary.converged},
                 {"time_s", c.summary.time_s}};
  json prov;
  prov["input_sha256"] = c.input_sha256;
  prov["pdcal_version"] = PDCAL_VERSION;
  prov["options"] = c.options_json.empty() ? json::object() : json::parse(c.options_json);
  j["provenance"] = prov;
  write_accuracy_keys(c, &j);
  j["mechanism"] = c.mechanism_json.empty() ? json::object() : json::parse(c.mechanism_json);
  observations_to_json(c, &j);
  if (c.drift.estimated) j["drift"] = drift_json(c.drift);
  if (!c.second_stage.empty()) j["second_stage"] = json::parse(second_stage_to_json(c.second_stage));
  return j.dump(1) + "\n";
}

namespace {
struct Reader : JsonReader {
  PoseErrors pose_errors(const json& j, const std::string& key) const {
    PoseErrors e;
    const json& s = at(j, "set", key);
    const json& c = at(j, "config", key);
    if (!s.is_array()) fail(key + ".set", "expected an array of set names");
    if (!c.is_array()) fail(key + ".config", "expected an array of integers");
    for (const auto& x : s) {
      if (!x.is_string()) fail(key + ".set", "expected set names");
      e.set.push_back(x.get<std::string>());
    }
    for (const auto& x : c) {
      if (!x.is_number_integer()) fail(key + ".config", "expected integers");
      e.config.push_back(x.get<int>());
    }
    e.position_mm = vec(at(j, "position_mm", key), key + ".position_mm");
    e.orientation_deg = vec(at(j, "orientation_deg", key), key + ".orientation_deg");
    e.alpha_beta_deg = vec(at(j, "alpha_beta_deg", key), key + ".alpha_beta_deg");
    const std::size_t n = e.set.size();
    if (e.config.size() != n || static_cast<std::size_t>(e.position_mm.size()) != n ||
        static_cast<std::size_t>(e.orientation_deg.size()) != n || static_cast<std::size_t>(e.alpha_beta_deg.size()) != n)
      fail(key, "arrays of different lengths");
    return e;
  }
};
}  // namespace

namespace {

// format, version, structural_model, method.
void read_head(const Reader& rd, const json& j, Calibration* c) {
  const json& fmtj = rd.at(j, "format", "");
  if (!fmtj.is_string() || fmtj.get<std::string>() != "pdcal-calibration")
    rd.fail("format", "expected \"pdcal-calibration\"");
  const json& ver = rd.at(j, "version", "");
  if (!ver.is_number_integer() || (ver.get<int>() != 1 && ver.get<int>() != 2))
    rd.fail("version", "expected 1 or 2 (the versions this pdcal reads)");
  const json& model = rd.at(j, "structural_model", "");
  if (!model.is_string()) rd.fail("structural_model", "expected a string");
  try {
    c->model = structural_model_from_string(model.get<std::string>());
  } catch (const Error& ex) {
    rd.fail("structural_model", ex.what());
  }
  const json& meth = rd.at(j, "method", "");
  if (!meth.is_string()) rd.fail("method", "expected a string");
  c->method = meth.get<std::string>();
}

// The optional key fixed: per fixed error, where its value comes from (fixed_source_names).
void read_fixed(const Reader& rd, const json& fj, Calibration* c) {
  if (!fj.is_object()) rd.fail("fixed", "expected an object keyed by error (b3x_mm, ...)");
  const std::vector<std::string>& allowed = fixed_source_names();
  for (auto it = fj.begin(); it != fj.end(); ++it) {
    int idx = -1;
    for (int i = 0; i < kNumErrors; ++i)
      if (error_key(i) == it.key()) idx = i;
    if (idx < 0) rd.fail("fixed." + it.key(), "not one of the 44 errors");
    if (c->identified[idx]) rd.fail("fixed." + it.key(), "the error is identified, not fixed");
    if (!it.value().is_string() ||
        std::find(allowed.begin(), allowed.end(), it.value().get<std::string>()) == allowed.end())
      rd.fail("fixed." + it.key(), "expected registration, linear or nominal");
    c->fixed_source[idx] = it.value().get<std::string>();
  }
}

// errors, identified, stddev: objects keyed by the 44 error keys.
void read_errors(const Reader& rd, const json& j, Calibration* c) {
  const json& errs = rd.at(j, "errors", "");
  const json& ident = rd.at(j, "identified", "");
  const json& sd = rd.at(j, "stddev", "");
  for (const json* o : {&errs, &ident, &sd}) {
    const std::string nm = o == &errs ? "errors" : o == &ident ? "identified" : "stddev";
    if (!o->is_object()) rd.fail(nm, "expected an object keyed by error (g1_mm, ...)");
    for (auto it = o->begin(); it != o->end(); ++it) {
      bool known = false;
      for (int i = 0; i < kNumErrors; ++i) known = known || error_key(i) == it.key();
      if (!known) rd.fail(nm + "." + it.key(), "not one of the 44 errors");
    }
  }
  for (int i = 0; i < kNumErrors; ++i) {
    const std::string k = error_key(i);
    c->errors[i] = rd.num(rd.at(errs, k, "errors"), "errors." + k) / file_scale(i);
    const json& f = rd.at(ident, k, "identified");
    if (!f.is_boolean()) rd.fail("identified." + k, "expected true or false");
    c->identified[i] = f.get<bool>();
    const json& s = rd.at(sd, k, "stddev");
    if (s.is_null() && !c->covariance_available && f.get<bool>()) {
      c->stddev[i] = std::nan("");  // covariance null: no standard deviation
    } else {
      c->stddev[i] = rd.num(s, "stddev." + k) / file_scale(i);
      if (c->stddev[i] < 0) rd.fail("stddev." + k, "must not be negative");
    }
    if (c->identified[i]) c->identified_indices.push_back(i);
  }
  if (j.contains("fixed")) read_fixed(rd, j["fixed"], c);
}

void read_tracker_to_base(const Reader& rd, const json& j, Calibration* c) {
  c->tracker_to_base = rd.rigid_transform(rd.at(j, "tracker_to_base", ""), "tracker_to_base");
}

void read_covariance(const Reader& rd, const json& cj, Calibration* c) {
  const std::size_t k = c->identified_indices.size();
  const json& keys = rd.at(cj, "keys", "covariance");
  if (!keys.is_array() || keys.size() != k) rd.fail("covariance.keys", "expected the keys of the identified errors");
  for (std::size_t a = 0; a < k; ++a)
    if (!keys[a].is_string() || keys[a].get<std::string>() != error_key(c->identified_indices[a]))
      rd.fail("covariance.keys", "expected the identified errors in index order");
  const Eigen::Index kk = static_cast<Eigen::Index>(k);
  c->covariance = rd.matrix(rd.at(cj, "matrix", "covariance"), "covariance.matrix", kk, kk);
  for (Eigen::Index a = 0; a < kk; ++a)
    for (Eigen::Index b = 0; b < kk; ++b)
      c->covariance(a, b) /= file_scale(c->identified_indices[a]) * file_scale(c->identified_indices[b]);
  c->correlation = rd.matrix(rd.at(cj, "correlation", "covariance"), "covariance.correlation", kk, kk);
}

// An optional integer r[name] into *v.
void read_int(const Reader& rd, const json& r, const std::string& name, const std::string& key, int* v) {
  if (!r.contains(name)) return;
  if (!r[name].is_number_integer()) rd.fail(key, "expected an integer");
  *v = r[name].get<int>();
}

void read_residuals(const Reader& rd, const json& r, Calibration* c) {
  read_int(rd, r, "rank", "residuals.rank", &c->rank);
  if (r.contains("registration_rms_mm")) c->registration_rms_mm = rd.num(r["registration_rms_mm"], "residuals.registration_rms_mm");
  if (r.contains("rms_point_residual_mm"))
    c->rms_point_residual_mm = rd.num(r["rms_point_residual_mm"], "residuals.rms_point_residual_mm");
  read_int(rd, r, "n_rejected_repeats", "residuals.n_rejected_repeats", &c->n_rejected);
  if (r.contains("point_residuals_mm")) {
    const json& pr = r["point_residuals_mm"];
    c->point_residuals_mm = pr.is_array() && pr.empty() ? Eigen::MatrixXd(0, 3)
                                                       : rd.matrix(pr, "residuals.point_residuals_mm", -1, 3);
  }
  if (r.contains("repeat_spread_mm")) c->repeat_spread_mm = rd.vec(r["repeat_spread_mm"], "residuals.repeat_spread_mm");
  if (r.contains("before")) c->before = rd.pose_errors(r["before"], "residuals.before");
  if (r.contains("after")) c->after = rd.pose_errors(r["after"], "residuals.after");
  if (r.contains("predicted_sd")) c->predicted_sd = rd.pose_errors(r["predicted_sd"], "residuals.predicted_sd");
}

void read_solver(const Reader& rd, const json& s, Calibration* c) {
  if (!s.is_object()) rd.fail("solver", "expected an object");
  if (s.contains("method") && s["method"].is_string()) c->summary.method = s["method"].get<std::string>();
  read_int(rd, s, "iterations", "solver.iterations", &c->summary.iterations);
  if (s.contains("initial_cost")) c->summary.initial_cost = rd.num(s["initial_cost"], "solver.initial_cost");
  if (s.contains("final_cost")) c->summary.final_cost = rd.num(s["final_cost"], "solver.final_cost");
  if (s.contains("termination")) {
    if (!s["termination"].is_string()) rd.fail("solver.termination", "expected a string");
    c->summary.termination = s["termination"].get<std::string>();
  }
  if (s.contains("converged")) {
    if (!s["converged"].is_boolean()) rd.fail("solver.converged", "expected true or false");
    c->summary.converged = s["converged"].get<bool>();
  }
  if (s.contains("time_s")) c->summary.time_s = rd.num(s["time_s"], "solver.time_s");
}

void read_provenance(const Reader& rd, const json& p, Calibration* c) {
  if (p.contains("input_sha256")) {
    if (!p["input_sha256"].is_string()) rd.fail("provenance.input_sha256", "expected a string");
    c->input_sha256 = p["input_sha256"].get<std::string>();
  }
  if (p.contains("options")) c->options_json = p["options"].dump();
}

// The embedded mechanism, checked by parsing it.
void read_mechanism(const Reader& rd, const json& mj, Calibration* c) {
  if (!mj.is_object() || mj.empty()) return;
  c->mechanism_json = mj.dump(2) + "\n";
  try {
    Mechanism::from_json(c->mechanism_json, rd.source + " (key 'mechanism')");
  } catch (const Error& ex) {
    rd.fail("mechanism", ex.what());
  }
}

bool read_bool(const Reader& rd, const json& o, const std::string& name, const std::string& key) {
  const json& v = rd.at(o, name, key);
  if (!v.is_boolean()) rd.fail(JsonReader::child(key, name), "expected true or false");
  return v.get<bool>();
}

// The optional keys noise_estimation and global_test (written together).
void read_noise_estimate(const Reader& rd, const json& j, Calibration* c) {
  NoiseEstimate& n = c->noise;
  const json& e = j["noise_estimation"];
  const std::string k = "noise_estimation";
  n.available = true;
  n.estimated = read_bool(rd, e, "estimated", k);
  n.datasheet_json = rd.at(e, "datasheet", k).dump();
  n.per_metre = read_bool(rd, e, "per_metre", k);
  read_int(rd, e, "iterations", k + ".iterations", &n.iterations);
  const std::vector<double> d = rd.numbers(rd.at(e, "distance_mm", k), k + ".distance_mm");
  if (d.size() != 3) rd.fail(k + ".distance_mm", "expected 3 numbers (min, mean, max)");
  n.min_distance_mm = d[0];
  n.mean_distance_mm = d[1];
  n.max_distance_mm = d[2];
  const auto num = [&](const json& o, const std::string& key, const char* name) {
    return rd.num(rd.at(o, name, key), JsonReader::child(key, name));
  };
  n.radial_mm = num(e, k, "radial_mm");
  n.transverse_mm = num(e, k, "transverse_mm");
  n.datasheet_radial_mm = num(e, k, "datasheet_radial_mm");
  n.datasheet_transverse_mm = num(e, k, "datasheet_transverse_mm");
  n.redundancy_radial = num(e, k, "redundancy_radial");
  n.redundancy_transverse = num(e, k, "redundancy_transverse");
  const json& rp = rd.at(e, "repeatability", k);
  n.repeat_radial_mm = num(rp, k + ".repeatability", "radial_mm");
  n.repeat_transverse_mm = num(rp, k + ".repeatability", "transverse_mm");
  read_int(rd, rp, "dof", k + ".repeatability.dof", &n.repeat_dof);
  n.datasheet_off = read_bool(rd, e, "datasheet_off", k);
  const json& g = rd.at(j, "global_test", "");
  n.omega = num(g, "global_test", "omega");
  n.redundancy = num(g, "global_test", "redundancy");
  n.variance_factor = num(g, "global_test", "variance_factor");
  const std::vector<double> q = rd.numbers(rd.at(g, "chi2_95", "global_test"), "global_test.chi2_95");
  if (q.size() != 2) rd.fail("global_test.chi2_95", "expected 2 numbers (lower, upper)");
  n.chi2_lower = q[0];
  n.chi2_upper = q[1];
  n.global_test_passed = read_bool(rd, g, "passed", "global_test");
  n.datasheet_variance_factor = num(g, "global_test", "datasheet_variance_factor");
  n.datasheet_test_passed = read_bool(rd, g, "datasheet_passed", "global_test");
  const json& m = rd.at(j, "noise_model", "");
  const std::string model = "noise_model";
  if (m.contains("radial_a_mm")) {
    n.radial_a_mm = num(m, model, "radial_a_mm");
    n.radial_b_mm_per_m = num(m, model, "radial_b_mm_per_m");
    n.transverse_a_mm = num(m, model, "transverse_a_mm");
    n.transverse_b_mm_per_m = num(m, model, "transverse_b_mm_per_m");
  }
}

void read_observations(const Reader& rd, const json& j, Calibration* c) {
  if (j.contains("observations")) {
    const json& o = j["observations"];
    Observations& ob = c->observations;
    read_int(rd, o, "rows", "observations.rows", &ob.rows);
    read_int(rd, o, "rows_incomplete", "observations.rows_incomplete", &ob.rows_incomplete);
    read_int(rd, o, "points_expected", "observations.points_expected", &ob.points_expected);
    read_int(rd, o, "points_observed", "observations.points_observed", &ob.points_observed);
    read_int(rd, o, "configs_without_triangle", "observations.configs_without_triangle", &ob.configs_without_triangle);
    if (o.contains("notes") && o["notes"].is_array())
      for (const auto& n : o["notes"]) ob.notes.push_back(n.is_string() ? n.get<std::string>() : n.dump());
  }
  if (j.contains("outliers")) {
    const json& o = j["outliers"];
    if (o.contains("threshold_sigmas")) c->outlier_threshold_sigmas = rd.num(o["threshold_sigmas"], "outliers.threshold_sigmas");
    if (o.contains("points") && o["points"].is_array())
      for (const auto& p : o["points"]) {
        OutlierPoint op;
        if (p.contains("set") && p["set"].is_string()) op.set = p["set"].get<std::string>();
        read_int(rd, p, "config", "outliers.points.config", &op.config);
        read_int(rd, p, "repeat", "outliers.points.repeat", &op.repeat);
        read_int(rd, p, "reflector", "outliers.points.reflector", &op.reflector);
        read_int(rd, p, "line", "outliers.points.line", &op.line);
        op.sigmas = rd.num(rd.at(p, "residual_sigmas", "outliers.points"), "outliers.points.residual_sigmas");
        c->outliers.push_back(op);
      }
  }
  if (j.contains("noise_model")) c->noise_model_json = j["noise_model"].dump();
  if (j.contains("noise_estimation")) read_noise_estimate(rd, j, c);
}

// The optional drift section.
void read_drift(const Reader& rd, const json& dj, Calibration* c) {
  DriftEstimate& d = c->drift;
  auto v3 = [&](const std::string& name) {
    const Eigen::VectorXd v = rd.vec(rd.at(dj, name, "drift"), "drift." + name);
    if (v.size() != 3) rd.fail("drift." + name, "expected 3 numbers");
    return Vec3(v);
  };
  auto list = [&](const json& r, const std::string& name) {
    const Eigen::VectorXd v = rd.vec(rd.at(r, name, "drift.reference"), "drift.reference." + name);
    return std::vector<double>(v.data(), v.data() + v.size());
  };
  d.estimated = true;
  const json& tb = rd.at(dj, "time_basis", "drift");
  if (!tb.is_string()) rd.fail("drift.time_basis", "expected a string");
  d.time_basis = tb.get<std::string>();
  d.rotation_rad_per_h = v3("rotation_rad_per_h");
  d.translation_mm_per_h = v3("translation_mm_per_h");
  d.centre_mm = v3("centre_mm");
  d.max_displacement_mm = rd.num(rd.at(dj, "max_displacement_mm", "drift"), "drift.max_displacement_mm");
  const json& r = rd.at(dj, "reference", "drift");
  d.time_s = list(r, "time_s");
  d.displacement_mm = list(r, "displacement_mm");
  d.residual_mm = list(r, "residual_mm");
  d.warning_mm = rd.num(rd.at(dj, "warning_mm", "drift"), "drift.warning_mm");
  const json& w = rd.at(dj, "warning", "drift");
  if (!w.is_boolean()) rd.fail("drift.warning", "expected true or false");
  d.warning = w.get<bool>();
}

// The optional keys prior, combinations, predicted_accuracy and tolerance_check.
void read_accuracy_keys(const Reader& rd, const json& j, Calibration* c) {
  if (j.contains("prior")) {
    const json& p = j["prior"];
    if (!p.is_object() || !p.contains("source") || !p["source"].is_string()) rd.fail("prior.source", "expected a string");
    c->prior_source = p["source"].get<std::string>();
    for (const char* sec : {"tolerances", "mean"}) {
      const json& o = rd.at(p, sec, "prior");
      if (!o.is_object()) rd.fail(std::string("prior.") + sec, "expected an object keyed by error");
      for (int i = 0; i < kNumErrors; ++i) {
        if (!o.contains(error_key(i))) continue;
        const double v = rd.num(o[error_key(i)], std::string("prior.") + sec + "." + error_key(i)) / file_scale(i);
        (std::string(sec) == "mean" ? c->prior_mean : c->prior_sigma)[i] = v;
      }
    }
    read_int(rd, p, "scaled_rank", "prior.scaled_rank", &c->scaled_rank);
  }
  if (j.contains("combinations")) {
    if (!j["combinations"].is_array()) rd.fail("combinations", "expected an array");
    for (const json& e : j["combinations"]) {
      ErrorCombination ec;
      ec.sigma = rd.num(rd.at(e, "sigma_tolerances", "combinations"), "combinations.sigma_tolerances");
      const json& t = rd.at(e, "text", "combinations");
      if (!t.is_string()) rd.fail("combinations.text", "expected a string");
      ec.text = t.get<std::string>();
      for (const json& term : rd.at(e, "terms", "combinations")) {
        if (!term.is_array() || term.size() != 2 || !term[0].is_string())
          rd.fail("combinations.terms", "expected [name, coefficient] pairs");
        ec.terms.push_back({term[0].get<std::string>(), rd.num(term[1], "combinations.terms")});
      }
      c->combinations.push_back(ec);
    }
  }
  if (j.contains("predicted_accuracy")) c->predicted_mean = rd.pose_errors(j["predicted_accuracy"], "predicted_accuracy");
  if (j.contains("tolerance_check")) {
    if (!j["tolerance_check"].is_array()) rd.fail("tolerance_check", "expected an array");
    for (const json& f : j["tolerance_check"]) {
      const json& k = rd.at(f, "error", "tolerance_check");
      int idx = -1;
      for (int i = 0; i < kNumErrors; ++i)
        if (k.is_string() && error_key(i) == k.get<std::string>()) idx = i;
      if (idx < 0) rd.fail("tolerance_check.error", "not one of the 44 error keys");
      const double s = file_scale(idx);
      c->tolerance_check.push_back({idx, rd.num(rd.at(f, "value", "tolerance_check"), "tolerance_check.value") / s,
                                    rd.num(rd.at(f, "stddev", "tolerance_check"), "tolerance_check.stddev") / s,
                                    rd.num(rd.at(f, "tolerance", "tolerance_check"), "tolerance_check.tolerance") / s});
    }
  }
}

}  // namespace

Calibration calibration_from_json(const std::string& text, const std::string& source) {
  json j = parse_json(text, source);
  const Reader rd{{source}};
  if (!j.is_object()) throw Error(source + ": expected a JSON object (a pdcal calibration)");
  Calibration c;
  read_head(rd, j, &c);
  c.covariance_available = !(j.contains("covariance") && j["covariance"].is_null());
  read_errors(rd, j, &c);
  read_tracker_to_base(rd, j, &c);
  if (j.contains("covariance") && !j["covariance"].is_null()) read_covariance(rd, j["covariance"], &c);
  if (j.contains("warnings")) {
    if (!j["warnings"].is_array()) rd.fail("warnings", "expected an array of strings");
    for (const json& w : j["warnings"]) {
      if (!w.is_string()) rd.fail("warnings", "expected an array of strings");
      c.warnings.push_back(w.get<std::string>());
    }
  }
  if (j.contains("residuals")) read_residuals(rd, j["residuals"], &c);
  if (j.contains("solver")) read_solver(rd, j["solver"], &c);
  if (j.contains("provenance")) read_provenance(rd, j["provenance"], &c);
  if (j.contains("mechanism")) read_mechanism(rd, j["mechanism"], &c);
  read_observations(rd, j, &c);
  if (j.contains("drift")) read_drift(rd, j["drift"], &c);
  read_accuracy_keys(rd, j, &c);
  if (j.contains("second_stage")) {
    if (j["version"].get<int>() < 2) rd.fail("second_stage", "needs version 2");
    c.second_stage = second_stage_from_json(j["second_stage"].dump(), source);
  }
  return c;
}

Calibration read_calibration(const std::string& path) { return calibration_from_json(read_file(path), path); }

}  // namespace pdcal
